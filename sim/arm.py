"""What every MuJoCo arm of the plant has, whatever it is built from (DH table or model).

The ``MjSpec`` options the plant relies on (``new_arm_spec``), the ``ArmSpec`` with the names a
plant and a scene need, the physical tool (``ToolGeometry``) and its body at the flange
(``add_tool``): the F/T site ``ft`` at its origin (the sensor reads what the flange exerts on
the tool) and the site ``tip`` at the robot's tool transform. The builders are ``sim.model``
(DH tables) and ``sim.model_pinocchio`` (URDF / MJCF / Pinocchio models).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from stc.errors import RobotModelError
from stc.robot import Robot

#: MuJoCo rejects a moving body without mass; links the model gives none (PUMA-560 link 1 in the
#: Robotics Toolbox table) get this much, with the table's inertia.
MIN_LINK_MASS = 1e-3


@dataclass
class ToolGeometry:
    """The physical tool at the flange.

    Attributes:
        mass: kg (tared from the F/T reading).
        shape: ``"sphere"`` (a point-like tip) or ``"box"``: a flat face, like 000's tool (a
            43x43x10 mm block, Fig. 5), whose pressure distribution gives the contact torques
            that 000's orientation constraints regulate.
        radius: sphere radius, or half the box's height, m.
        half_width: box half side, m (000: 21.5 mm).
        friction: sliding friction coefficient of the tip.
        rgba: colour.
    """

    mass: float = 0.3
    shape: str = "sphere"
    radius: float = 0.01
    half_width: float = 0.0215
    friction: float = 0.3
    rgba: tuple = (0.8, 0.5, 0.2, 1.0)

    def __post_init__(self):
        if self.shape not in ("sphere", "box"):
            raise RobotModelError(f"tool.shape: must be 'sphere' or 'box', got {self.shape!r}")
        if not (self.mass > 0 and self.radius > 0 and self.half_width > 0 and self.friction >= 0):
            raise RobotModelError(
                f"tool: mass, radius, half_width must be > 0 and friction >= 0, got "
                f"mass={self.mass!r}, radius={self.radius!r}, half_width={self.half_width!r}, "
                f"friction={self.friction!r}"
            )


@dataclass
class ArmSpec:
    """An arm in an ``MjSpec`` with the names a plant and a scene need."""

    spec: mujoco.MjSpec
    robot: Robot
    tool: ToolGeometry
    joints: list[str] = field(default_factory=list)
    actuators: list[str] = field(default_factory=list)
    tool_body: str = "tool"
    tip_geom: str = "tip"
    ft_site: str = "ft"
    tip_site: str = "tip"
    notes: list[str] = field(default_factory=list)  # what the builder changed (floors)

    def compile(self) -> mujoco.MjModel:
        try:
            return self.spec.compile()
        except ValueError as exc:
            raise RobotModelError(
                f"robot {self.robot.name!r}: MuJoCo rejected the model: {exc}"
            ) from exc


def pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T[:3, :3]).ravel())
    return T[:3, 3].copy(), quat


def plant_options(spec: mujoco.MjSpec, timestep: float) -> None:
    """The simulation options every plant relies on (also imposed on a user's MJCF file)."""
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # mujoco-notes: pyramidal loses sliding contact
    # never reset silently on divergence: the plant's guard raises instead (mujoco-notes)
    opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)


def new_arm_spec(robot: Robot, tool: ToolGeometry, timestep: float) -> ArmSpec:
    """An empty ``MjSpec`` with the options every plant relies on, wrapped for ``robot``."""
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    plant_options(spec, timestep)
    spec.compiler.autolimits = True
    spec.compiler.degree = False  # joint ranges are in rad (MJCF defaults to degrees)
    return ArmSpec(spec, robot, tool)


def add_tool(arm: ArmSpec, last: mujoco.MjsBody, flange: np.ndarray) -> None:
    """Tool body at the flange: F/T site at its origin, spherical tip touching at ``tip``."""
    tool, T_tip = arm.tool, arm.robot.tool
    pos, quat = pose(flange)
    body = arm.spec.worldbody if last is None else last
    tb = body.add_body(name=arm.tool_body, pos=pos, quat=quat)
    tip = T_tip[:3, 3]
    centre = tip - tool.radius * T_tip[:3, 2]  # the geom's surface touches the tip point
    _, tquat = pose(T_tip)
    # the tool's mass sits at the sphere (what the F/T sensor tares)
    tb.mass, tb.ipos = tool.mass, centre
    tb.inertia = np.full(3, 0.4 * tool.mass * tool.radius**2)
    tb.explicitinertial = True
    tb.add_site(name=arm.ft_site, pos=[0, 0, 0])
    tb.add_site(name=arm.tip_site, pos=tip, quat=tquat, size=[0.004, 0, 0])
    if np.linalg.norm(centre) > tool.radius:
        tb.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, *centre],
            size=[0.6 * tool.radius, 0, 0],
            contype=0,
            conaffinity=0,
            mass=0,
        )
    if tool.shape == "sphere":
        kind, size = mujoco.mjtGeom.mjGEOM_SPHERE, [tool.radius, 0, 0]
    else:  # a flat face whose centre is the tip, aligned with the tip frame
        kind, size = mujoco.mjtGeom.mjGEOM_BOX, [tool.half_width, tool.half_width, tool.radius]
    tb.add_geom(
        name=arm.tip_geom,
        type=kind,
        pos=centre,
        quat=tquat,
        size=size,
        friction=[tool.friction, 0.005, 0.0001],
        rgba=list(tool.rgba),
        mass=0,
    )
    arm.spec.add_sensor(
        name="ft_force",
        type=mujoco.mjtSensor.mjSENS_FORCE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=arm.ft_site,
    )
    arm.spec.add_sensor(
        name="ft_torque",
        type=mujoco.mjtSensor.mjSENS_TORQUE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=arm.ft_site,
    )
