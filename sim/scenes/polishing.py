"""Paper 000's workcell: a Sawyer pressing a tool on a flexible polycarbonate sheet.

The sheet is a rigid plate on a slide joint along its normal whose spring (``jnt_stiffness``,
N/m) and rest position (``qpos_spring``, m) stand for the sheet's local support under the tool.
Both form a field of time and of the tool position on the plate: with ``corner_lift`` one corner
of the sheet is held above the table (000 section 8, Fig. 7), so over part of the circle the
sheet is unsupported, softer and higher. The spring is the material model; the tool-plate
contact is a stiff explicit ``<pair>`` with an elliptic cone (mujoco-notes: the pyramidal cone
loses a sliding contact), so that almost all of the compliance is the plate's.

The plate's slide joint hangs from a mocap base whose pose follows a configurable trajectory
(000's "dynamic" run). A mocap body with a jointed child compiles and moves the child rigidly
in MuJoCo 4.0.1; MuJoCo gives mocap bodies zero velocity, so the contact sees the base motion
as a sequence of poses (penetration changes) and not as a surface velocity under friction.

``robot_options = {"tool_length": ...}`` (the Sawyer's DH ends at the flange). ``extras``, each
a float array: ``plate_stiffness`` (1, N/m, now), ``unloaded_height`` (1, m, spring rest along
the normal), ``plate_deflection`` (1, m, rest minus position: ``F = k x``), ``lift`` (1, 0..1),
``surface_height`` (1, world z of the loaded top plane under the tip), ``plate_pos`` (3, loaded
top-surface centre), ``plate_quat`` (4, w x y z), ``plate_normal`` (3), ``tip_on_plate`` (3, the
tip in the plate base frame), ``contact`` (1, 1.0 if the tip touches), ``normal_force`` and
``tangential_force`` (1 each, N, MuJoCo's contact force on the tool).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.model import ArmSpec
from sim.scenes import register_scene
from sim.scenes.base import mocap_path
from sim.scenes.compliant_plate import add_compliant_plate
from sim.scenes.moving_base import JointedBase
from stc.errors import ConfigError
from stc.validate import require


def smoothstep(x: float) -> float:
    """0 below 0, 1 above 1, a C1 cubic in between (the smooth transitions of the field)."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass
class PolishingConfig:
    """The sheet, its support field and its motion. SI units; angles in rad.

    Attributes:
        center: world position of the unloaded top surface's centre, placed 2.6 mm under the
            tool tip at the Sawyer's q0 (000 section 8.1) with ``tool_length``.
        size: sheet length, width, thickness (000: 400 x 400 x 3 mm polycarbonate).
        density: kg/m^3 (polycarbonate, 1200).
        stiffness: supported sheet stiffness, N/m (15 N deflects it 3 mm).
        damping: plate joint damping, N s/m (about critical for the 0.58 kg plate at 5000 N/m).
        friction: sliding friction of the tool on the sheet.
        solref, solimp: contact parameters; 2 ms (twice the step) makes the contact compliance
            small against the sheet's.
        solreffriction: friction-dimension solref of the pair (mujoco-notes).
        tool_length: flange-to-tip offset for the Sawyer, m (000's tool: Nano25 + 10 mm).
        stiffness_schedule: ``((t, k), ...)`` linear in time; empty means ``stiffness``.
        corner_lift: enable the lifted-corner phase.
        lift_start_s, lift_end_s, lift_ramp_s: when the corner is lifted, and how smoothly.
        soft_stiffness: stiffness where the sheet is unsupported, N/m.
        lift_height: rise of the unloaded surface where unsupported, m.
        lift_corner: signs of the lifted corner in plate coordinates, e.g. ``(1, 1)``.
        lift_boundary: distance from the centre towards the corner where support ends, m.
        lift_transition: width of the smooth transition beyond ``lift_boundary``, m.
        motion_amplitude: plate translation amplitude per world axis, m (static by default).
        motion_hz: frequency of the translation, Hz.
        tilt_amplitude: tilt amplitude about ``tilt_axis``, rad (at most 30 deg).
        tilt_axis: world axis of the tilt, through the plate centre.
        tilt_hz: frequency of the tilt, Hz.
        base: how a moving sheet is moved: ``"mocap"`` (teleported between steps: contact
            sees no surface velocity) or ``"joints"`` (driven joints, sim.scenes.moving_base).
    """

    center: tuple[float, ...] = (0.448, 0.161, -0.033)
    size: tuple[float, ...] = (0.4, 0.4, 0.003)
    density: float = 1200.0
    stiffness: float = 5000.0
    damping: float = 100.0
    friction: float = 0.3
    solref: tuple[float, ...] = (0.002, 1.0)
    solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    solreffriction: tuple[float, ...] = (0.05, 1.0)
    tool_length: float = 0.032
    stiffness_schedule: tuple[tuple[float, ...], ...] = ()
    corner_lift: bool = False
    lift_start_s: float = 0.0
    lift_end_s: float = math.inf
    lift_ramp_s: float = 0.5
    soft_stiffness: float = 1500.0
    lift_height: float = 0.004
    lift_corner: tuple[float, ...] = (1.0, 1.0)
    lift_boundary: float = 0.04
    lift_transition: float = 0.02
    motion_amplitude: tuple[float, ...] = (0.0, 0.0, 0.0)
    motion_hz: float = 0.1
    tilt_amplitude: float = 0.0
    tilt_axis: tuple[float, ...] = (1.0, 0.0, 0.0)
    tilt_hz: float = 0.1
    base: str = "mocap"

    def __post_init__(self):
        positive = ("density", "stiffness", "soft_stiffness", "lift_ramp_s", "lift_transition")
        require(self, "scene", (*positive, "motion_hz", "tilt_hz", "tool_length"), strict=True)
        require(self, "scene", ("damping", "friction"), strict=False)
        if len(self.size) != 3 or min(self.size) <= 0:
            raise ConfigError("scene.size", f"must be 3 lengths > 0, got {self.size!r}")
        if self.base not in ("mocap", "joints"):
            raise ConfigError("scene.base", f"must be 'mocap' or 'joints', got {self.base!r}")
        if not self.lift_end_s > self.lift_start_s:
            raise ConfigError(
                "scene.lift_end_s", f"must follow lift_start_s, got {self.lift_end_s}"
            )
        if not 0.0 <= abs(self.tilt_amplitude) <= math.radians(30.0) + 1e-12:
            raise ConfigError(
                "scene.tilt_amplitude", f"must be <= 30 deg, got {self.tilt_amplitude}"
            )
        if np.linalg.norm(self.tilt_axis) == 0 or np.linalg.norm(self.lift_corner) == 0:
            raise ConfigError("scene.tilt_axis", "tilt_axis and lift_corner must be non-zero")
        times = [t for t, _ in self.stiffness_schedule]
        if any(k <= 0 for _, k in self.stiffness_schedule) or times != sorted(times):
            raise ConfigError("scene.stiffness_schedule", "needs increasing times and k > 0")


@register_scene("polishing", config=PolishingConfig)
class PolishingScene:
    """000's flexible sheet under the Sawyer's tool (see the module docstring)."""

    name = "polishing"
    robot = "sawyer"

    def __init__(self, config: PolishingConfig | None = None):
        self.config = config or PolishingConfig()
        self.robot_options = {"tool_length": self.config.tool_length}
        self._k_override: float | None = None
        c = self.config
        self._moving = c.tilt_amplitude != 0 or any(a != 0 for a in c.motion_amplitude)
        self._jointed = JointedBase(c) if self._moving and c.base == "joints" else None
        # once, not per substep: the field's lift direction and its norm (the same arithmetic)
        self._corner = np.asarray(c.lift_corner, float)
        self._corner_norm = float(np.linalg.norm(self._corner))

    # -- the field and the trajectory (pure functions of time and plate coordinates) ----------
    def base_stiffness(self, t: float) -> float:
        """Stiffness of the supported sheet at time ``t``, N/m."""
        if self._k_override is not None:
            return self._k_override
        sched = self.config.stiffness_schedule
        if not sched:
            return self.config.stiffness
        return float(np.interp(t, [p[0] for p in sched], [p[1] for p in sched]))

    def set_stiffness(self, k: float | None) -> None:
        """Override the supported stiffness from the next substep on (None: back to config).

        The override outlives ``Plant.reset``: it is the scene's state, not the plant's.
        """
        if k is not None and not (math.isfinite(k) and k > 0):
            raise ConfigError("scene.stiffness", f"must be > 0, got {k!r}")
        self._k_override = None if k is None else float(k)

    def field(self, t: float, u: float, v: float) -> tuple[float, float, float]:
        """``(stiffness N/m, unloaded height m, lift fraction)`` at plate coordinates (u, v).

        000 Fig. 7: past a line across the lifted corner the sheet leaves the table; the
        fraction blends the supported values into ``soft_stiffness`` and ``lift_height``.
        """
        c = self.config
        k0 = self.base_stiffness(t)
        if not c.corner_lift:
            return k0, 0.0, 0.0
        d = self._corner
        s = (d[0] * u + d[1] * v) / self._corner_norm
        envelope = smoothstep((t - c.lift_start_s) / c.lift_ramp_s) * (
            1.0 - smoothstep((t - c.lift_end_s) / c.lift_ramp_s)
        )
        b = envelope * smoothstep((s - c.lift_boundary) / c.lift_transition)
        return k0 + (c.soft_stiffness - k0) * b, c.lift_height * b, b

    def base_pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """World position and quaternion (w, x, y, z) of the unloaded surface centre at ``t``."""
        c = self.config
        pos = np.asarray(c.center, float) + np.asarray(c.motion_amplitude, float) * math.sin(
            2.0 * math.pi * c.motion_hz * t
        )
        quat = np.empty(4)
        axis = np.asarray(c.tilt_axis, float)
        angle = c.tilt_amplitude * math.sin(2.0 * math.pi * c.tilt_hz * t)
        mujoco.mju_axisAngle2Quat(quat, axis / np.linalg.norm(axis), angle)
        return pos, quat

    # -- Scene protocol ----------------------------------------------------------------------
    def build(self, arm: ArmSpec) -> None:
        c = self.config
        pos, quat = self.base_pose(0.0)
        if self._jointed is not None:
            base = self._jointed.build(arm.spec)
        else:
            base = arm.spec.worldbody.add_body(name="plate_base", mocap=True, pos=pos, quat=quat)
        add_compliant_plate(base, arm, c, "plate")
        self._tip_name = arm.tip_site

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        obj = mujoco.mjtObj
        self._joint = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, "plate_slide")
        self._qadr = model.jnt_qposadr[self._joint]
        self._base = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "plate_base")
        self._mocap = model.body_mocapid[self._base]
        if self._jointed is not None:
            self._jointed.bind(model)
        self._geom = mujoco.mj_name2id(model, obj.mjOBJ_GEOM, "plate")
        self._tip_site = mujoco.mj_name2id(model, obj.mjOBJ_SITE, self._tip_name)
        self._tip_geom = model.pair_geom1[mujoco.mj_name2id(model, obj.mjOBJ_PAIR, "tip_plate")]
        self.before_substep(model, data)

    def _base_pose_now(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        if self._jointed is not None:  # the kinematics of the step just taken
            return data.xpos[self._base], data.xquat[self._base]
        return data.mocap_pos[self._mocap], data.mocap_quat[self._mocap]

    def tip_on_plate(self, data: mujoco.MjData, pos, quat, R=None) -> np.ndarray:
        """The tool tip in the base frame (u, v along the plate, w along its normal), m.

        ``R``: the base's rotation matrix (3, 3) from ``quat``, when the caller has it."""
        if R is None:
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, quat)
            R = R.reshape(3, 3)
        return R.T @ (data.site_xpos[self._tip_site] - pos)

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        # a Python step costs ~4 physics steps: skip what a static, unlifted sheet never needs
        if self._jointed is not None:
            self._jointed.drive(data, data.time)
        elif self._moving:
            pos, quat = self.base_pose(data.time)
            data.mocap_pos[self._mocap], data.mocap_quat[self._mocap] = pos, quat
        u = v = 0.0
        if self.config.corner_lift:
            pos, quat = self._base_pose_now(data)
            u, v, _ = self.tip_on_plate(data, pos, quat)  # the last step's kinematics: 1 ms late
        k, h, _ = self.field(data.time, u, v)
        model.jnt_stiffness[self._joint] = k
        model.qpos_spring[self._qadr] = h

    def before_tick(self, model: mujoco.MjModel, data: mujoco.MjData, times: np.ndarray):
        """The "c" plant engine's hook (sim.plant_engine): the field is set at the tick start
        and held; a moving base follows its path at every substep (the poses returned)."""
        self.before_substep(model, data)
        if self._jointed is not None:
            return self._jointed.writes(data, times)
        if not self._moving:
            return None
        return mocap_path(data, self._mocap, [self.base_pose(t) for t in times])

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        # the base pose MuJoCo used in the step just taken (set one substep before data.time)
        pos, quat = self._base_pose_now(data)
        pos, quat = pos.copy(), quat.copy()
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, quat)
        R = R.reshape(3, 3)
        uvw = self.tip_on_plate(data, pos, quat, R)
        _, _, lift = self.field(data.time, uvw[0], uvw[1])
        normal = R[:, 2]
        q = data.qpos[self._qadr]
        top = pos + q * normal  # loaded top surface centre
        tip = data.site_xpos[self._tip_site]
        # height of the loaded top plane on the vertical through the tip
        z = top[2] - (normal[0] * (tip[0] - top[0]) + normal[1] * (tip[1] - top[1])) / normal[2]
        fn, ft, touching, buf = 0.0, 0.0, 0.0, np.zeros(6)
        tip, plate = self._tip_geom, self._geom
        for i in range(data.ncon):
            con = data.contact[i]
            g1, g2 = con.geom1, con.geom2
            if (g1 == tip and g2 == plate) or (g1 == plate and g2 == tip):
                mujoco.mj_contactForce(model, data, i, buf)
                touching, fn, ft = 1.0, fn + buf[0], ft + math.hypot(buf[1], buf[2])
        return {
            "plate_stiffness": np.array([model.jnt_stiffness[self._joint]]),
            "unloaded_height": np.array([model.qpos_spring[self._qadr]]),
            "plate_deflection": np.array([model.qpos_spring[self._qadr] - q]),
            "lift": np.array([lift]),
            "surface_height": np.array([z]),
            "plate_pos": top,
            "plate_quat": quat,
            "plate_normal": normal.copy(),
            "tip_on_plate": uvw,
            "contact": np.array([touching]),
            "normal_force": np.array([fn]),
            "tangential_force": np.array([ft]),
        }
