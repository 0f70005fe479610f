"""A compliant plate in front of any robot's tool: something for a force row to press on.

000's sheet idea (``sim.scenes.polishing``) without its field: a rigid plate on a slide joint
along its normal whose spring (``jnt_stiffness``, N/m) is the material model, gravity-compensated
so that the plate force is ``k x`` exactly; the tool-plate contact is a stiff explicit ``<pair>``
with an elliptic cone and ``solreffriction`` (mujoco-notes: the pyramidal cone loses a sliding
contact), so almost all of the compliance is the plate's.

Placement: from the robot's tool frame at its home posture (``robot.frame_pose(q_home,
"tool")``), which the plant's tool points along (+z of the tip frame, ``sim.arm.add_tool``):
the unloaded top surface is ``gap`` beyond the tip along that axis, its normal ``-z_tip`` faces
the tool, its in-plane axes are the tip's x and y. So a tool pressing along its own axis from
home meets the plate's centre, whatever the robot.

``robot`` is a built ``stc.robot.Robot`` or a name ``get_robot`` knows (``SurfaceConfig.robot``,
default the Panda; ``SurfaceScene(robot=my_robot)`` overrides it). ``extras``, each a float
array (logged with the loop's ``x_`` prefix): ``contact`` (1, 1.0 while the tip touches the
plate), ``normal_force`` and
``tangential_force`` (1 each, N, MuJoCo's contact force on the tool), ``plate_stiffness`` (1,
N/m), ``plate_deflection`` (1, m, along the normal into the plate: ``F = k x``), ``plate_pos`` (3,
loaded top-surface centre), ``plate_normal`` (3, world, facing the tool), ``tip_on_plate`` (3, the
tip in the plate frame: u, v in the plane, w along the normal, above the unloaded surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.arm import ArmSpec, pose
from sim.scenes import register_scene
from sim.scenes.compliant_plate import add_compliant_plate
from stc.errors import ConfigError, InputTypeError
from stc.robot import Robot
from stc.validate import require


@dataclass
class SurfaceConfig:
    """The plate and the robot in front of it. SI units.

    Attributes:
        robot: a name ``stc.robots.get_robot`` knows (the scene's ``robot=`` may instead be a
            built ``Robot``).
        tip: the frame to control, for a robot given as a ``.urdf`` / ``.xml`` path (``get_robot``'s
            ``tip=``); empty: the robot's default.
        gap: distance from the tip at home to the unloaded surface along the tool axis, m (> 0:
            the arm starts out of contact).
        size: plate length, width, thickness, m.
        density: kg/m^3 (the plate's mass only matters for its dynamics: it is gravity-free).
        stiffness: N/m of the plate's spring.
        damping: N s/m of the plate joint (about critical for a 0.9 kg plate at 5000 N/m).
        friction: sliding friction coefficient of the tool on the plate.
        solref, solimp, solreffriction: contact parameters of the tool-plate pair (as 000's).
    """

    robot: str = "panda"
    tip: str = ""
    gap: float = 0.005
    size: tuple[float, ...] = (0.3, 0.3, 0.01)
    density: float = 1000.0
    stiffness: float = 5000.0
    damping: float = 130.0
    friction: float = 0.3
    solref: tuple[float, ...] = (0.002, 1.0)
    solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    solreffriction: tuple[float, ...] = (0.05, 1.0)

    def __post_init__(self):
        require(self, "scene", ("gap", "density", "stiffness"), strict=True)
        require(self, "scene", ("damping", "friction"), strict=False)
        for key in ("robot", "tip"):
            if not isinstance(getattr(self, key), str):
                raise ConfigError(f"scene.{key}", f"must be a name, got {getattr(self, key)!r}")
        if len(self.size) != 3 or not all(math.isfinite(s) and s > 0 for s in self.size):
            raise ConfigError("scene.size", f"must be 3 lengths > 0, got {self.size!r}")


@register_scene("surface", config=SurfaceConfig)
class SurfaceScene:
    """A compliant plate facing the tool of any robot at home (the module docstring)."""

    name = "surface"

    def __init__(self, config: SurfaceConfig | None = None, robot: str | Robot | None = None):
        self.config = config or SurfaceConfig()
        if robot is not None and not isinstance(robot, (str, Robot)):
            raise InputTypeError(
                f"scene.robot: expected a Robot or a robot name, got {type(robot).__name__}"
            )
        self.robot = self.config.robot if robot is None else robot
        by_name = robot is None and self.config.tip
        self.robot_options: dict = {"tip": self.config.tip} if by_name else {}

    def plate_frame(self, robot: Robot) -> np.ndarray:
        """World pose (4x4) of the unloaded top surface's centre: z is the normal (module doc)."""
        T_tip = robot.frame_pose(robot.q_home, "tool")
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2] = T_tip[:3, 0], -T_tip[:3, 1], -T_tip[:3, 2]  # right-handed
        T[:3, 3] = T_tip[:3, 3] + self.config.gap * T_tip[:3, 2]
        return T

    def build(self, arm: ArmSpec) -> None:
        c = self.config
        pos, quat = pose(self.plate_frame(arm.robot))
        base = arm.spec.worldbody.add_body(name="surface_base", pos=pos, quat=quat)
        add_compliant_plate(base, arm, c, "surface")
        self._tip_name = arm.tip_site

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        obj = mujoco.mjtObj
        self._joint = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "surface_slide")
        self._qadr = model.jnt_qposadr[self._joint]
        self._base = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "surface_base")
        self._geom = mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "surface")
        self._tip_site = mujoco.mj_name2id(model, obj.mjOBJ_SITE, self._tip_name)
        self._tip_geom = model.pair_geom1[mujoco.mj_name2id(model, obj.mjOBJ_PAIR, "tip_surface")]

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        pass

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        R = data.xmat[self._base].reshape(3, 3)
        origin = data.xpos[self._base]
        normal = R[:, 2].copy()
        q = float(data.qpos[self._qadr])  # slide along the normal: negative when pressed
        fn, ft, touching, buf = 0.0, 0.0, 0.0, np.zeros(6)
        for i in range(data.ncon):
            con = data.contact[i]
            if {con.geom1, con.geom2} == {self._tip_geom, self._geom}:
                mujoco.mj_contactForce(model, data, i, buf)
                touching, fn, ft = 1.0, fn + buf[0], ft + math.hypot(buf[1], buf[2])
        return {
            "contact": np.array([touching]),
            "normal_force": np.array([fn]),
            "tangential_force": np.array([ft]),
            "plate_stiffness": np.array([model.jnt_stiffness[self._joint]]),
            "plate_deflection": np.array([-q]),
            "plate_pos": origin + q * normal,
            "plate_normal": normal,
            "tip_on_plate": R.T @ (data.site_xpos[self._tip_site] - origin),
        }
