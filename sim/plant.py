"""The plant: a MuJoCo arm under its own joint servo, sampled and commanded every ``Ts``.

The servo plays the robot's own controller (the papers command joint velocities or positions;
000 estimates that bandwidth at ~30 Hz). It is a computed-torque loop with gravity and Coriolis
compensation, run at every physics step:

- position mode: ``tau = M (kv (qd_ref - qd) + kp (q_ref - q)) + bias`` with ``kp = w^2``,
  ``kv = 2 zeta w``, ``w = 2 pi bandwidth``; the reference ramps along the feed-forward ``qd_ff``
  so that it reaches ``q_cmd`` at the end of the period (a step without feed-forward);
- velocity mode: ``tau = M kv (qd_cmd - qd) + bias`` (003's ``qdd = 100 (qd_d - qd)``, kv = 100).

Commands are held for ``Ts`` (sample-and-hold) while physics runs ``Ts / timestep`` substeps. The
F/T reading is the contact wrench on the tool in the tool frame (what the environment exerts on
the tool, tool weight tared), through a first-order low-pass filter discretised at the physics
step (000: 73 Hz), optionally with seeded Gaussian noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim import plant_engine
from sim.model import ArmSpec, ToolGeometry, arm_spec
from sim.model_mjcf import mjcf_arm_spec
from sim.scenes.base import Scene
from stc.errors import ConfigError, InputTypeError, ShapeError, StcError
from stc.measurement import Command, Measurement
from stc.robot import Robot
from stc.robots import get_robot
from stc.validate import as_finite, require


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product; np.cross costs ~45 % of a polishing substep."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class SimulationDiverged(StcError, RuntimeError):
    """MuJoCo reported an unstable state; raised instead of MuJoCo's silent reset."""


@dataclass
class PlantConfig:
    """Timing, servo and sensor settings of the plant."""

    Ts: float = 0.02  # control period, s (000: 20 ms)
    timestep: float = 1e-3  # physics step, s; Ts must be a whole multiple
    servo: str = "position"  # "position" or "velocity"
    bandwidth_hz: float = 30.0  # position servo natural frequency (000: ~30 Hz)
    damping_ratio: float = 1.0
    velocity_gain: float = 100.0  # velocity servo gain, 1/s (003: 100)
    ft_filter_hz: float = 73.0  # 000 section 8.1; 0 disables the filter
    ft_noise_std: float = 0.0  # N (and N m) per axis
    seed: int = 0
    tool: ToolGeometry = field(default_factory=ToolGeometry)
    # "build": the MuJoCo arm from the robot's DH table or Pinocchio model (sim.model);
    # "mjcf": the robot's own MJCF file as MuJoCo reads it (sim.model_mjcf)
    arm: str = "build"
    # "python" (default): the computed-torque servo and hooks in Python at every substep, the
    # reference the papers' figures were made with; "c": the servo as MuJoCo actuators, a tick's
    # substeps without Python (sim.plant_engine), ~2.5x faster, opt-in until its servo matches
    # the reference on 002's cooperative run (docs/performance.md)
    engine: str = "python"

    def validate(self) -> PlantConfig:
        positive = ("Ts", "timestep", "bandwidth_hz", "damping_ratio", "velocity_gain")
        require(self, "plant", positive, strict=True)
        require(self, "plant", ("ft_filter_hz", "ft_noise_std"), strict=False)
        ratio = self.Ts / self.timestep
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError("plant.Ts", f"must be a whole multiple of timestep, got {self.Ts!r}")
        if self.arm not in ("build", "mjcf"):
            raise ConfigError("plant.arm", f"must be 'build' or 'mjcf', got {self.arm!r}")
        if self.engine not in ("c", "python"):
            raise ConfigError("plant.engine", f"must be 'c' or 'python', got {self.engine!r}")
        if self.servo not in ("position", "velocity"):
            raise ConfigError(
                "plant.servo", f"must be 'position' or 'velocity', got {self.servo!r}"
            )
        return self


_BAD_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


class Plant:
    """A scene's arm in closed loop: ``reset``, then ``read`` / ``apply`` / ``step`` each period."""

    def __init__(self, scene: Scene, config: PlantConfig | None = None, robot_options=None):
        self.config = (config or PlantConfig()).validate()
        self.scene = scene
        # a scene may say how its robot is built (tool length, base frame); explicit options win
        options = {**getattr(scene, "robot_options", {}), **(robot_options or {})}
        if isinstance(scene.robot, Robot):  # a built robot is used as it is
            if options:
                raise ConfigError(
                    "plant.robot_options",
                    f"the scene holds a built robot {scene.robot.name!r}; options "
                    f"{sorted(options)} apply only to a robot given by name",
                )
            self.robot = scene.robot
        else:
            self.robot = get_robot(scene.robot, **options)
        build = mjcf_arm_spec if self.config.arm == "mjcf" else arm_spec
        self.arm: ArmSpec = build(self.robot, self.config.tool, self.config.timestep)
        scene.build(self.arm)
        self._c = self.config.engine == "c"
        if self._c:
            plant_engine.prepare_spec(self.arm)
        self.model = self.arm.compile()
        self.data = mujoco.MjData(self.model)
        self.n = self.robot.n
        m = self.model
        self._ft_force = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")]
        self._ft_torque = m.sensor_adr[
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")
        ]
        self._ft_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self.arm.ft_site)
        self._tool_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, self.arm.tool_body)
        self.substeps = round(self.config.Ts / self.config.timestep)
        self._M = np.zeros((m.nv, m.nv))
        if self._c:
            self._servo_c = plant_engine.ActuatorServo(m, self.data, self.arm, self.n)
            self._runner = plant_engine.SubstepRunner(
                m, self.data, self.substeps, last_only=self.config.ft_filter_hz == 0
            )
        scene.bind(self.model, self.data)
        self.reset(self.robot.q_home)

    # -- state -------------------------------------------------------------------------------
    def reset(self, q0=None) -> Measurement:
        """Put the arm at rest at ``q0`` (default home), clear filters; returns the first sample."""
        q0 = self.robot.q_home if q0 is None else as_finite("plant.q0", q0, shape=(self.n,))
        bad = np.flatnonzero((q0 < self.robot.lower) | (q0 > self.robot.upper))
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                "plant.q0",
                f"{self.robot.joint_names[i]} = {float(q0[i])!r} is outside "
                f"[{float(self.robot.lower[i])!r}, {float(self.robot.upper[i])!r}]",
            )
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.n] = q0
        mujoco.mj_forward(self.model, self.data)  # positions and bias forces for the servo
        self.rng = np.random.default_rng(self.config.seed)
        self.t = 0.0
        self._q_ref = q0.copy()
        self._qd_ref = np.zeros(self.n)
        self._mode = self.config.servo
        if self._c:
            self._servo_c.set_reference(self._q_ref, self._qd_ref, self._mode)
            mujoco.mj_forward(self.model, self.data)  # M and Coriolis at q0 for the gains
            self._servo_c.set_gains(self._mode, 0.0, 0.0, self._q_ref, self._qd_ref, 1.0)
        else:
            self._servo(0.0, 0.0)  # hold still: the first F/T sample must not see a falling arm
        mujoco.mj_forward(self.model, self.data)  # without it the first F/T sample is 0
        self._wrench = self._raw_wrench()  # the filter starts at the present value
        return self.read()

    def read(self) -> Measurement:
        """The sample at the present time: joints, filtered F/T wrench, scene extras."""
        w = self._wrench
        if self.config.ft_noise_std:
            w = w + self.rng.normal(0.0, self.config.ft_noise_std, 6)
        return Measurement(
            t=self.t,
            q=self.data.qpos[: self.n].copy(),
            qd=self.data.qvel[: self.n].copy(),
            wrench=w,
            extras=self.scene.extras(self.model, self.data),
        )

    # -- commands ----------------------------------------------------------------------------
    def apply(self, command: Command) -> None:
        """Hold ``command`` for the next period. Refuses a malformed one before MuJoCo sees it."""
        if not isinstance(command, Command):
            raise InputTypeError(f"plant.apply: expected a Command, got {type(command).__name__}")
        if command.value.shape != (self.n,):
            raise ShapeError("command.value", f"({self.n},)", command.value.shape)
        self._mode = command.mode
        if command.mode == "velocity":
            self._qd_ref = command.value.copy()
        else:
            # q_cmd is where the joint should be at the end of the period; with a feed-forward
            # the reference runs into it along qd_ff (a consistent ramp, not a step)
            ff = np.zeros(self.n) if command.qd_ff is None else command.qd_ff
            self._qd_ref = ff.copy()
            self._q_ref = command.value - self.config.Ts * ff
        if self._c:
            self._servo_c.set_reference(self._q_ref, self._qd_ref, self._mode)

    def step(self) -> None:
        """Advance one control period (``substeps`` physics steps) under the held command."""
        cfg, m, d = self.config, self.model, self.data
        w = 2.0 * math.pi * cfg.bandwidth_hz
        kp, kv = w * w, 2.0 * cfg.damping_ratio * w
        alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.ft_filter_hz * cfg.timestep)
        if self._c:
            self._step_c(kp, kv, alpha if cfg.ft_filter_hz else 1.0)
            return
        for _ in range(self.substeps):
            self.scene.before_substep(m, d)
            self._servo(kp, kv)
            mujoco.mj_step(m, d)
            self._guard()
            if self._mode == "position":
                self._q_ref = self._q_ref + cfg.timestep * self._qd_ref  # feed-forward integrates
            raw = self._raw_wrench()
            self._wrench = (
                raw if cfg.ft_filter_hz == 0 else self._wrench + alpha * (raw - self._wrench)
            )
        self.t = round(self.t + cfg.Ts, 12)

    def _step_c(self, kp: float, kv: float, alpha: float) -> None:
        """The "c" engine's tick (sim.plant_engine): gains once, substeps, filter in one pass."""
        m, d, cfg = self.model, self.data, self.config
        mocap = plant_engine.scene_tick(self.scene, m, d, self.substeps)
        kv = cfg.velocity_gain if self._mode == "velocity" else kv
        self._servo_c.set_gains(self._mode, kp, kv, self._q_ref, self._qd_ref, cfg.Ts)
        self._runner.run(mocap)
        self._guard()
        if self._mode == "position":  # where the actuators' ramp (act) has run to
            self._q_ref = d.act[self._servo_c.actadr].copy()
        keep, weights = plant_engine.filter_weights(self.substeps, alpha)
        self._wrench = self._runner.filtered_wrench(
            self._wrench, m.body_subtreemass[self._tool_body], m.opt.gravity, keep, weights
        )
        self.t = round(self.t + cfg.Ts, 12)

    def _servo(self, kp: float, kv: float) -> None:
        """Computed-torque joint servo (the module docstring), from the present state."""
        d, n = self.data, self.n
        mujoco.mj_fullM(self.model, d, self._M)
        q, qd = d.qpos[:n], d.qvel[:n]
        if self._mode == "velocity":
            acc = self.config.velocity_gain * (self._qd_ref - qd)
        else:
            acc = kv * (self._qd_ref - qd) + kp * (self._q_ref - q)
        # bias: gravity and Coriolis; the joints' own viscous friction is compensated too, as a
        # robot's servo does (without it the velocity loop settles 2 % short on the PUMA-560)
        d.ctrl[:n] = self._M[:n, :n] @ acc + d.qfrc_bias[:n] + self.model.dof_damping[:n] * qd

    # -- sensors and guards ------------------------------------------------------------------
    def _raw_wrench(self) -> np.ndarray:
        """Contact wrench on the tool, tool frame, weight tared, from the F/T sensor at ``ft``.

        The sensor reads ``R^T (m (a - g) - F_ext)`` (what the flange exerts on the tool); the
        tare removes ``-m g`` (and its moment about the site), leaving ``-F_ext`` plus the tool's
        inertial term, so the contact wrench is the negated, tared reading.
        """
        d, m = self.data, self.model
        R = d.site_xmat[self._ft_site].reshape(3, 3)
        f = d.sensordata[self._ft_force : self._ft_force + 3]
        tau = d.sensordata[self._ft_torque : self._ft_torque + 3]
        g_site = R.T @ m.opt.gravity
        mass = m.body_subtreemass[self._tool_body]
        com = R.T @ (d.xipos[self._tool_body] - d.site_xpos[self._ft_site])
        f_weight = -mass * g_site  # reading of a tool at rest, no contact
        tau_weight = _cross(com, f_weight)
        return -np.concatenate([f - f_weight, tau - tau_weight])

    def _guard(self) -> None:
        """Raise on MuJoCo's divergence warnings (it would otherwise reset silently)."""
        for w in _BAD_WARNINGS:
            info = self.data.warning[int(w)]
            if info.number:
                name = mujoco.mjtWarning(w).name
                raise SimulationDiverged(
                    f"MuJoCo {name} at t = {self.data.time:.6f} s (dof/index {info.lastinfo}); "
                    "the state was not reset and is not logged"
                )

    def contact_wrench_true(self) -> np.ndarray:
        """MuJoCo's own contact forces on the tool, tool frame (for tests and metrics)."""
        m, d = self.model, self.data
        R = d.site_xmat[self._ft_site].reshape(3, 3)
        o = d.site_xpos[self._ft_site]
        F, T, buf = np.zeros(3), np.zeros(3), np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if self._tool_body not in (b1, b2):
                continue
            mujoco.mj_contactForce(m, d, i, buf)
            frame = c.frame.reshape(3, 3)  # rows: normal, tangents; force on geom2 from geom1
            f = frame.T @ buf[:3]
            if b1 == self._tool_body:
                f = -f
            F += f
            T += np.cross(c.pos - o, f)
        return np.concatenate([R.T @ F, R.T @ T])
