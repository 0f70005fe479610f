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
    """

    name: str
    robot: str | Robot  # a built Robot, or a name (or file path) for stc.robots.get_robot

    def build(self, arm: ArmSpec) -> None: ...

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]: ...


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
