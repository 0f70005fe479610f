"""What a scene is: pieces added to an arm's MjSpec, and hooks the plant calls as time runs."""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from sim.model import ArmSpec
from sim.scenes import register_scene
from stc.errors import InputTypeError
from stc.robot import Robot


class Scene(Protocol):
    """A workcell around one of the papers' arms.

    The plant calls ``build`` once on the spec, ``bind`` once on the compiled model, then
    ``before_substep`` before every physics step (time-varying stiffness, moving workpieces, a
    simulated operator's wrench through ``xfrc_applied``) and ``extras`` at every control sample
    (scene readings such as a vision distance and normal, returned as float arrays).

    The "c" plant engine (``PlantConfig.engine``, sim.plant_engine) calls hooks once per tick:
    a scene's optional ``before_tick(model, data, times)`` (it may return per-substep writes,
    e.g. ``mocap_path``), else ``before_substep`` once, held for the tick.
    """

    name: str

    @property  # read-only, so that a scene whose robot is always a name (a str) fits as well
    def robot(self) -> str | Robot: ...  # a built Robot, or a name or path for get_robot

    def build(self, arm: ArmSpec) -> None: ...

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]: ...


def mocap_path(data: mujoco.MjData, index: int, poses) -> list:
    """Mocap ``index`` along ``poses`` [(pos, quat), ...], one a substep: the writes a scene's
    ``before_tick`` returns to the "c" plant engine (sim.plant_engine)."""
    pos = np.array([p for p, _ in poses])
    quat = np.array([q for _, q in poses])
    return [(data.mocap_pos, index, pos), (data.mocap_quat, index, quat)]


@register_scene("empty", config=None)
class EmptyScene:
    """The arm alone (for servo and kinematics tests): ``robot`` is a built ``Robot`` or any
    name ``stc.robots.get_robot`` knows (``robot_options`` then go to it, e.g. ``tip=``)."""

    name = "empty"

    def __init__(self, robot: str | Robot, robot_options: dict | None = None):
        if not isinstance(robot, (str, Robot)):
            raise InputTypeError(
                f"scene.robot: expected a Robot or a robot name, got {type(robot).__name__}"
            )
        self.robot = robot
        self.robot_options = dict(robot_options or {})

    def build(self, arm: ArmSpec) -> None:
        pass

    def bind(self, model, data) -> None:
        pass

    def before_substep(self, model, data) -> None:
        pass

    def extras(self, model, data) -> dict[str, np.ndarray]:
        return {}
