"""Paper 001's belt grinding cell: the KR6 holds a workpiece against a running belt wheel.

Model (001 section 2, Fig. 1-2):

- The workpiece is the robot's tool: a steel bar whose lower face carries the tool tip. The
  robot feeds it across the wheel (perpendicular to the wheel axis; 25 mm/s in 001).
- The wheel sits on a compliant mount, a slide joint along the contact normal with spring and
  damper: the process compliance of 001 eq. 7-14. In the wheel's plane the contact is a circle
  of ``wheel_radius`` on a line, so the collision geom is a sphere of that radius (one analytic
  contact) inside the visual cylinder: capsule-box resolves the line contact into two edge
  points and dropped one every ~80 ms (a 4 % force step) even at 0.1 mm penetration.
- Belt friction is Coulomb's law applied by the scene (``xfrc_applied`` on the tool at the
  contact point): the pair is frictionless (condim 1) and the scene pushes ``F_n / eta`` (001
  eq. 4, eta = 2.5) along the slip velocity, with the normal force of the previous physics step
  (1 ms late). MuJoCo's soft friction cannot carry an 8 m/s slip: a wheel spinning at the belt
  speed with a friction-0.4 elliptic-cone pair lost contact at 129-268 of 299 samples (8 m/s)
  and 209 of 299 (2 m/s, ``solreffriction`` 0.05 s); a softer friction solref turns it viscous
  at slow slip (F_t / F_n = 0.03 at 0.1 m/s with 0.5 s).
- ``workpiece="curved"``: the bar's face has a cubic-spline height ``h(s)`` along it, applied as
  an offset of the wheel's rest position (``qpos_spring``) at the bar coordinate ``s`` of the
  contact. The interference, hence the normal force, is that of the curved face; the tilt of
  the normal by ``atan(h'(s))`` (3.4 deg at most by default) is neglected, so theta of eq. 2
  changes only with the robot's orientation.
- The 1-D sensor (001 eq. 1-3) reads the tared F/T force along an axis fixed in the tool frame,
  at ``sensor_angle`` to the wheel normal at the home pose, turned away from the belt direction:
  ``F_x = F_n cos(theta) - F_t sin(theta)`` (eq. 1), ``F_n = F_x / (cos(theta) - sin(theta) /
  eta)`` (eq. 6).

``robot_options = {"d_tool": tool_length}``; ``tool`` is the ToolGeometry to give the plant.
``extras`` (float arrays; forces are the wheel's on the workpiece, N): ``force_1d``,
``force_normal``, ``force_tangential`` (signed, along the belt), ``force_axial``, ``force_true``
(3, world), ``sensor_axis`` (3, world), ``theta`` (rad), ``contact`` (1.0 or 0.0),
``wheel_deflection`` (m, ``F = k x``), ``wheel_stiffness``, ``profile_height``, ``contact_s``,
``workpiece_curved`` (1 or 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline

from sim.model import ArmSpec, ToolGeometry
from sim.scenes import register_scene
from stc.errors import ConfigError
from stc.validate import require

_AXIS = np.array([0.0, 1.0, 0.0])  # the wheel axis (world y): the belt runs along axis x normal


@dataclass
class BeltConfig:
    """The wheel, the belt, the workpiece and the sensor. SI units; angles in rad.

    Attributes:
        wheel_top: world position of the unloaded wheel's top (contact) point, 2 mm under the
            workpiece face at the KR6 home posture with ``tool_length``.
        wheel_radius, wheel_width: contact wheel, m (the belt is 50 mm wide in 001).
        wheel_mass: mass of the wheel and its mount, kg.
        mount_stiffness: spring of the compliant mount along the normal, N/m.
        mount_damping: its damper, N s/m (near critical for 3 kg at 2e4 N/m).
        belt_speed: belt surface speed, m/s, positive along +x at the contact (001: 8 m/s).
        eta: ``F_n / F_t`` of 001 eq. 4 (2.5 measured): the belt friction is ``1 / eta``.
        slip_epsilon: slip speed below which friction falls linearly to 0, m/s (a belt at rest
            then gives an almost frictionless contact).
        solref, solimp: contact parameters (stiff: the mount carries the compliance).
        workpiece: ``"plane"`` or ``"curved"``.
        bar_size: workpiece length (feed direction), width, thickness, m.
        profile: ``((s, h), ...)`` knots of the curved face height along the bar, m.
        tool_length: flange-to-face offset for the KR6 (``d_tool``), m.
        tool_mass: workpiece and fixture mass, kg (tared from the F/T reading).
        sensor_angle: theta of 001 eq. 1 at the home pose, rad.
        sensor_noise_std: Gaussian noise of the 1-D reading, N (001: +-0.2 N error).
        seed: noise seed.
    """

    wheel_top: tuple[float, ...] = (0.445, 0.0, 0.708)
    wheel_radius: float = 0.1
    wheel_width: float = 0.05
    wheel_mass: float = 3.0
    mount_stiffness: float = 2.0e4
    mount_damping: float = 400.0
    belt_speed: float = 8.0
    eta: float = 2.5
    slip_epsilon: float = 0.05
    solref: tuple[float, ...] = (0.002, 1.0)
    solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    workpiece: str = "plane"
    bar_size: tuple[float, ...] = (0.2, 0.03, 0.02)
    profile: tuple[tuple[float, ...], ...] = (
        (-0.1, 0.0),
        (-0.05, 0.002),
        (0.0, 0.0),
        (0.05, 0.0015),
        (0.1, 0.0),
    )
    tool_length: float = 0.1
    tool_mass: float = 1.0
    sensor_angle: float = 0.0
    sensor_noise_std: float = 0.0
    seed: int = 0

    def __post_init__(self):
        keys = (
            "wheel_radius",
            "wheel_width",
            "wheel_mass",
            "mount_stiffness",
            "eta",
            "slip_epsilon",
        )
        require(self, "scene", (*keys, "tool_length", "tool_mass"), strict=True)
        require(self, "scene", ("mount_damping", "sensor_noise_std"), strict=False)
        if not math.isfinite(self.belt_speed):
            raise ConfigError("scene.belt_speed", f"must be finite, got {self.belt_speed!r}")
        if self.workpiece not in ("plane", "curved"):
            raise ConfigError("scene.workpiece", f"'plane' or 'curved', got {self.workpiece!r}")
        if len(self.bar_size) != 3 or min(self.bar_size) <= 0:
            raise ConfigError("scene.bar_size", f"must be 3 lengths > 0, got {self.bar_size!r}")
        if self.bar_size[1] >= self.wheel_width:
            raise ConfigError("scene.bar_size", "the bar must be narrower than the wheel")
        if not abs(self.sensor_angle) < math.pi / 2:
            raise ConfigError(
                "scene.sensor_angle", f"must be in (-pi/2, pi/2), got {self.sensor_angle}"
            )
        s = [p[0] for p in self.profile]
        if len(s) < 2 or any(b <= a for a, b in zip(s, s[1:], strict=False)):
            raise ConfigError("scene.profile", "needs at least 2 knots with increasing s")


@register_scene("grinding", config=BeltConfig)
class BeltScene:
    """001's belt grinding wheel against the KR6's workpiece (see the module docstring)."""

    name = "belt"
    robot = "kr6"

    def __init__(self, config: BeltConfig | None = None):
        c = self.config = config or BeltConfig()
        self.robot_options = {"d_tool": c.tool_length}
        # tip sphere buried in the bar: the plant's tool carries the mass, the bar the contact
        self.tool = ToolGeometry(mass=c.tool_mass, radius=0.005, friction=0.0)
        knots = np.asarray(c.profile, float)
        self._spline = CubicSpline(knots[:, 0], knots[:, 1], bc_type="clamped")
        self.rng = np.random.default_rng(c.seed)

    def profile(self, s: float) -> float:
        """Height of the workpiece face at bar coordinate ``s`` (m, towards the wheel), m."""
        if self.config.workpiece == "plane":
            return 0.0
        lo, hi = self._spline.x[0], self._spline.x[-1]
        return float(self._spline(min(max(s, lo), hi)))

    # -- Scene protocol ----------------------------------------------------------------------
    def build(self, arm: ArmSpec) -> None:
        c, robot = self.config, arm.robot
        # the bar and the sensor axis are laid out in world axes at the home pose, then fixed
        # in the flange (F/T site) frame
        R = robot.fk(robot.q_home, "flange")[:3, :3]
        self._bar_axis = R.T @ np.array([1.0, 0.0, 0.0])
        th = c.sensor_angle
        self._sensor_axis = R.T @ np.array([-math.sin(th), 0.0, math.cos(th)])  # eq. 1
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R.T).ravel())
        lx, ly, lz = c.bar_size
        tool = arm.spec.body(arm.tool_body)
        tool.add_geom(
            name="workpiece",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[lx / 2, ly / 2, lz / 2],
            pos=[0.0, 0.0, c.tool_length - lz / 2],  # lower face on the tool tip
            quat=quat,
            contype=0,
            conaffinity=0,
            mass=0,
            rgba=[0.55, 0.55, 0.6, 1],
        )
        top = np.asarray(c.wheel_top, float)
        mount = arm.spec.worldbody.add_body(name="wheel_mount", pos=top - [0, 0, c.wheel_radius])
        slide = mount.add_body(name="wheel_slider", gravcomp=1.0)  # F = k x without sag
        joint = slide.add_joint(
            name="wheel_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1]
        )
        joint.stiffness[0], joint.damping[0] = c.mount_stiffness, c.mount_damping
        m, r, w = c.wheel_mass, c.wheel_radius, c.wheel_width
        slide.mass, slide.explicitinertial = m, True
        slide.inertia = [m * (3 * r * r + w * w) / 12, m * r * r / 2, m * (3 * r * r + w * w) / 12]
        axis = [0, -w / 2, 0, 0, w / 2, 0]
        slide.add_geom(
            name="wheel",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[r, 0, 0],
            contype=0,
            conaffinity=0,
            group=3,  # collision only; the cylinder below is what a viewer shows
            mass=0,
        )
        cylinder = dict(type=mujoco.mjtGeom.mjGEOM_CYLINDER, fromto=axis, size=[r, 0, 0])
        slide.add_geom(**cylinder, contype=0, conaffinity=0, mass=0, rgba=[0.2, 0.2, 0.2, 1])
        arm.spec.add_pair(
            name="belt",
            geomname1="wheel",
            geomname2="workpiece",
            condim=1,  # frictionless: before_substep applies the belt friction (on the tool only:
            # the mount moves along the normal alone, so the reaction would do nothing)
            solref=list(c.solref),
            solimp=list(c.solimp),
        )
        self._names = (arm.ft_site, arm.tool_body)

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        obj = mujoco.mjtObj
        self._slide = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "wheel_slide")
        self._slide_q = model.jnt_qposadr[self._slide]
        self._wheel = mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "wheel")
        self._workpiece = mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "workpiece")
        self._mount = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "wheel_mount")
        self._site = mujoco.mj_name2id(model, obj.mjOBJ_SITE, self._names[0])
        self._tool = mujoco.mj_name2id(model, obj.mjOBJ_BODY, self._names[1])
        self._force = model.sensor_adr[mujoco.mj_name2id(model, obj.mjOBJ_SENSOR, "ft_force")]

    def contact_coordinate(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Bar coordinate ``s`` of the wheel's top point, m (0 at the tool tip)."""
        top = model.body_pos[self._mount] + [0.0, 0.0, self.config.wheel_radius]
        R = data.site_xmat[self._site].reshape(3, 3)
        return float(self._bar_axis @ (R.T @ (top - data.site_xpos[self._site])))

    def _contact(self, model, data) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Contact force of the wheel on the workpiece (world), normal, point, touching."""
        F, point, buf = np.zeros(3), np.zeros(3), np.zeros(6)
        normal, touching = np.array([0.0, 0.0, 1.0]), 0.0
        for i in range(data.ncon):
            con = data.contact[i]
            if {con.geom1, con.geom2} != {self._wheel, self._workpiece}:
                continue
            mujoco.mj_contactForce(model, data, i, buf)
            sign = 1.0 if con.geom2 == self._workpiece else -1.0  # frame: geom1 -> geom2
            F += sign * buf[0] * con.frame[:3]
            point += buf[0] * con.pos
            normal, touching = sign * con.frame[:3], 1.0
        fn = float(F @ normal)
        return F, normal, (point / fn if fn > 0 else point), touching

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        c = self.config
        model.qpos_spring[self._slide_q] = self.profile(self.contact_coordinate(model, data))
        # Coulomb belt friction (module docstring), 001 eq. 4: |F_t| = F_n / eta along the slip
        F, normal, point, touching = self._contact(model, data)
        friction = np.zeros(3)
        if touching:
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, self._tool, vel, 0)
            v_work = vel[3:] + np.cross(vel[:3], point - data.xpos[self._tool])
            slip = c.belt_speed * np.cross(_AXIS, normal) - v_work
            slip -= (slip @ normal) * normal
            speed = float(np.linalg.norm(slip))
            friction = (F @ normal) / c.eta * slip / max(speed, c.slip_epsilon)
        torque = np.cross(point - data.xipos[self._tool], friction)  # xfrc acts at the COM
        data.xfrc_applied[self._tool] = np.concatenate([friction, torque])

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        R = data.site_xmat[self._site].reshape(3, 3)
        # tared F/T force on the tool (as Plant._raw_wrench), unfiltered: 001's sensor has a
        # 2500 Hz analogue filter, transparent at a 1 ms sample
        f = data.sensordata[self._force : self._force + 3]
        mass = model.body_subtreemass[self._tool]
        force_tool = -(f + mass * (R.T @ model.opt.gravity))
        f1d = float(self._sensor_axis @ force_tool)
        if self.config.sensor_noise_std:
            f1d += self.rng.normal(0.0, self.config.sensor_noise_std)
        F, normal, _, touching = self._contact(model, data)
        F = F + data.xfrc_applied[self._tool, :3]  # belt friction of the step just taken
        tangent = np.cross(_AXIS, normal)  # belt direction at the contact
        axis_w = R @ self._sensor_axis
        theta = math.atan2(-axis_w @ tangent, axis_w @ normal)  # eq. 1 angle, about the axis
        deflection = model.qpos_spring[self._slide_q] - data.qpos[self._slide_q]
        return {
            "force_1d": np.array([f1d]),
            "force_normal": np.array([F @ normal]),
            "force_tangential": np.array([F @ tangent]),
            "force_axial": np.array([F @ _AXIS]),
            "force_true": F,
            "sensor_axis": axis_w,
            "theta": np.array([theta]),
            "contact": np.array([touching]),
            "wheel_deflection": np.array([deflection]),
            "wheel_stiffness": np.array([model.jnt_stiffness[self._slide]]),
            "profile_height": np.array([model.qpos_spring[self._slide_q]]),
            "contact_s": np.array([self.contact_coordinate(model, data)]),
            # which workpiece is mounted, for a controller whose gains depend on it (001)
            "workpiece_curved": np.array([1.0 if self.config.workpiece == "curved" else 0.0]),
        }
