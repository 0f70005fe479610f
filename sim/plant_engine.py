"""The plant's "c" engine: the joint servo as MuJoCo actuators, a tick's substeps without Python.

``PlantConfig.engine = "python"`` runs, for every physics step, the scene hook, the computed-
torque servo (``mj_fullM``, ``M @ acc + bias``), ``mj_step``, the guard and the F/T filter in
Python (``sim.plant``). This engine moves everything per substep into MuJoCo and sets it once
per tick (``Ts``):

- each arm actuator becomes a ``general`` actuator with an integrator state (``act``) and an
  affine bias, ``force = gain act + b0 + b1 q + b2 qd`` at every physics step:
  position mode ``gain = kp M_ii``, ``b = (kv M_ii qd_ref + c_i, -kp M_ii, -kv M_ii + B_i)``,
  ``act`` starts at ``q_ref`` and integrates ``ctrl = qd_ff`` (the feed-forward ramp of the
  python servo, the same Euler ramp); velocity mode ``gain = 0``,
  ``b = (kv M_ii qd_cmd + c_i, 0, -kv M_ii + B_i)``.
  ``M_ii`` is the mass matrix diagonal and ``c_i`` the Coriolis torque, both at the tick start;
  ``B_i`` is the joint's viscous damping, compensated as the python servo does;
- the joints' inertial coupling (the off-diagonal part of ``M acc``, with ``M`` at the tick
  start) is a second actuator per joint whose force is its own filter state: the acceleration
  is what the servo's linear error model predicts from the tick start, exactly
  ``kv e'(0) exp(-kv t)`` in velocity mode (a ``filterexact`` state with time constant
  ``1 / kv``), its mean over the tick's substeps in position mode (held). Without it the light
  wrist joints of the Sawyer tracked a velocity sine 7x worse (docs/performance.md);
- gravity is compensated by MuJoCo at every step: ``gravcomp = 1`` on every arm body with the
  arm joints' ``actgravcomp`` (the force goes through the actuators, as a robot's servo);
- the substeps run as ``mj_step`` calls that only copy the sensor data out (one C call,
  ``mj_step(nstep=...)``, when the F/T filter is off), and the 73 Hz first-order filter is
  applied to them in one vectorised pass, exact over the substeps (the same discrete filter).
  ``mujoco.rollout`` does the copying in C but cost more per tick here (288 us against 245 us
  for this loop on 20 polishing steps, docs/performance.md);
- scene hooks run once per tick: a scene's ``before_tick(model, data, times)`` may return
  per-substep writes (mocap poses, driven joints: a scripted moving workpiece stays exact,
  see ``SubstepRunner.run``); a scene without it
  has its ``before_substep`` called once, held for the tick (zero-order hold at ``Ts``).
"""

from __future__ import annotations

import copy
import functools
import time

import mujoco
import numpy as np
import scipy.linalg

from sim.ft_kernel import filtered_wrench
from sim.model import ArmSpec
from sim.servo_kernel import POSITION, VELOCITY, set_gains_into


def prepare_spec(arm: ArmSpec) -> None:
    """Turn the arm's torque motors into servo actuators and let MuJoCo compensate gravity."""
    add_frame_sensors(arm)
    spec, joints = arm.spec, set(arm.joints)
    for name in arm.actuators:
        act = spec.actuator(name)
        act.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR  # act' = ctrl: the reference ramp
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = 0.0
        act.actlimited = False
    for i, name in enumerate(arm.joints):
        spec.joint(name).actgravcomp = True
        # the joints' inertial coupling, a force decaying as the velocity servo's error does
        spec.add_actuator(
            name=f"coupling{i + 1}",
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            dyntype=mujoco.mjtDyn.mjDYN_FILTEREXACT,
            dynprm=[1.0] + [0.0] * 9,
        )
    for body in spec.bodies:  # every body carried by an arm joint, the tool included
        b = body
        while b is not None and b.name != "world":
            if any(j.name in joints for j in b.joints):
                body.gravcomp = 1.0
                break
            b = b.parent


@functools.lru_cache(maxsize=8)
def filter_weights(n: int, alpha: float) -> tuple[float, np.ndarray]:
    """``w_n = a0 w_0 + weights @ raw`` for ``w_{k+1} = w_k + alpha (raw_k - w_k)``, k < n.

    Cached (the same ``n`` and ``alpha`` every tick of a run), so the weights are read-only."""
    if alpha == 1.0:  # filter off: the last raw value
        weights = np.zeros(n)
        weights[-1] = 1.0
        keep = 0.0
    else:
        keep = 1.0 - alpha
        weights, keep = alpha * keep ** np.arange(n - 1, -1, -1), keep**n
    weights.setflags(write=False)
    return keep, weights


@functools.lru_cache(maxsize=8)
def _mean_acceleration_map(kp: float, kv: float, dt: float, nstep: int) -> np.ndarray:
    """Row ``r`` with ``mean_k qdd(k dt) = r @ (e, e')(0)``, k < nstep, for the servo's error
    ``e = q_ref - q`` under ``e'' = -kv e' - kp e`` (``qdd = kp e + kv e'`` on a ramp): the
    acceleration the python servo would demand at the substeps' starts, averaged."""
    step = scipy.linalg.expm(np.array([[0.0, 1.0], [-kp, -kv]]) * dt)
    flow, total = np.eye(2), np.zeros((2, 2))
    for _ in range(nstep):
        total += flow
        flow = step @ flow
    return np.array([kp, kv]) @ total / nstep


class ActuatorServo:
    """The servo of the module docstring on a model prepared by :func:`prepare_spec`."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, arm: ArmSpec, n: int):
        self.model, self.data, self.n = model, data, n
        obj = mujoco.mjtObj.mjOBJ_ACTUATOR
        self._act = np.array([mujoco.mj_name2id(model, obj, a) for a in arm.actuators])
        if np.any(self._act != np.arange(n)):
            raise RuntimeError("the arm's actuators must be the model's first n actuators")
        self.actadr = model.actuator_actadr[:n].copy()
        self._cpl = np.array([mujoco.mj_name2id(model, obj, f"coupling{i + 1}") for i in range(n)])
        self._cpl_adr = model.actuator_actadr[self._cpl].copy()
        self._M = np.zeros((model.nv, model.nv))
        self.coupling = True  # off only to measure what it buys (docs/performance.md)
        # views of MuJoCo's arrays for the gains kernel, fetched once (the buffers never move)
        self._views = (
            data.qpos[:n], data.qvel[:n], data.qfrc_bias[:n], data.qfrc_gravcomp[:n],
            model.dof_damping[:n], data.act, data.ctrl, self._cpl.astype(np.int64),
            self._cpl_adr.astype(np.int64), model.actuator_dynprm, model.actuator_gainprm,
            model.actuator_biasprm,
        )  # fmt: skip

    def set_reference(self, q_ref: np.ndarray, qd_ref: np.ndarray, mode: str) -> None:
        """A new command: the ramp restarts at ``q_ref`` (position) and runs along ``qd_ref``."""
        d = self.data
        d.act[self.actadr] = q_ref if mode == "position" else 0.0
        d.ctrl[: self.n] = qd_ref if mode == "position" else 0.0

    def set_gains(self, mode: str, kp: float, kv: float, q_ref, qd_ref, Ts: float) -> None:
        """Gains and constant bias for the coming tick, from the present state."""
        m, d, n = self.model, self.data, self.n
        mujoco.mj_fullM(m, d, self._M)
        M = self._M[:n, :n]
        # the joints' coupling through M (the off-diagonal part of M acc): the acceleration the
        # servo's own linear error model (e'' = -kv e' - kp e) predicts from the tick start;
        # velocity mode: acc = kv e'(0) exp(-kv t), exact in the coupling actuators' filter
        # state; position mode: held at the tick's mean acceleration (sim.servo_kernel); the
        # gains from the mass matrix diagonal, Coriolis in the bias (gravity is MuJoCo's, live)
        nstep = round(Ts / m.opt.timestep)
        if nstep == 1:  # one step a tick: the python servo's torque itself, held for the step
            ed0 = qd_ref - d.qvel[:n]
            e0 = q_ref - d.qpos[:n] if mode == "position" else 0.0
            self._explicit(M, coriolis(d, n), kp * e0 + kv * ed0)
            return
        r = _mean_acceleration_map(kp, kv, m.opt.timestep, nstep) if mode == "position" else (0, 0)
        v = self._views
        set_gains_into(
            POSITION if mode == "position" else VELOCITY, kp, kv, self._M, *v[:4],
            q_ref, qd_ref, float(r[0]), float(r[1]), self.coupling, *v[4:],
        )  # fmt: skip

    def _explicit(self, M: np.ndarray, coriolis: np.ndarray, acc: np.ndarray) -> None:
        """A constant torque ``M acc + c + B qd``: with MuJoCo's implicit actuator damping a
        single-step tick started feed motions with a 12 % normal-force dip on 001's belt."""
        m, d, n = self.model, self.data, self.n
        d.act[self._cpl_adr] = d.ctrl[self._cpl] = 0.0
        m.actuator_gainprm[:n, 0] = m.actuator_biasprm[:n, 1] = m.actuator_biasprm[:n, 2] = 0.0
        m.actuator_biasprm[:n, 0] = M @ acc + coriolis + m.dof_damping[:n] * d.qvel[:n]


def coriolis(d: mujoco.MjData, n: int) -> np.ndarray:
    """The bias without gravity (MuJoCo compensates gravity itself, at every step)."""
    return d.qfrc_bias[:n] - d.qfrc_gravcomp[:n]


_FRAME_SENSORS = ("ft_xaxis", "ft_yaxis", "ft_zaxis", "tool_com")


def add_frame_sensors(arm: ArmSpec) -> None:
    """The F/T site's axes (world) and the tool COM in the site frame, for the weight tare."""
    obj, sens = mujoco.mjtObj, mujoco.mjtSensor
    axes = (sens.mjSENS_FRAMEXAXIS, sens.mjSENS_FRAMEYAXIS, sens.mjSENS_FRAMEZAXIS)
    for name, kind in zip(_FRAME_SENSORS, axes, strict=False):
        arm.spec.add_sensor(name=name, type=kind, objtype=obj.mjOBJ_SITE, objname=arm.ft_site)
    arm.spec.add_sensor(
        name="tool_com",
        type=sens.mjSENS_FRAMEPOS,
        objtype=obj.mjOBJ_BODY,  # the body's inertial frame: its COM
        objname=arm.tool_body,
        reftype=obj.mjOBJ_SITE,
        refname=arm.ft_site,
    )


class SubstepRunner:
    """``nstep`` physics steps with every step's sensor data copied out (one copy a step)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, nstep: int, last_only: bool):
        self.model, self.data, self.nstep = model, data, nstep
        self.last_only = last_only  # no F/T filter: only the last step is read
        self.sensordata = np.zeros((nstep, model.nsensordata))
        adr = {
            name: int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])
            for name in ("ft_force", "ft_torque", *_FRAME_SENSORS)
        }
        axes = adr["ft_xaxis"]  # x, y, z axes follow each other: R's columns, 9 values
        if [adr[a] - axes for a in _FRAME_SENSORS[:3]] != [0, 3, 6]:
            raise RuntimeError("the F/T site's axis sensors must be consecutive")
        self._adr = np.array([adr["ft_force"], adr["ft_torque"], axes, adr["tool_com"]], np.int64)
        self._sd = data.sensordata  # a view: MjData never reallocates its buffer
        self.replay: PhysicsReplay | None = None  # stc bench: the ticks' bare physics, timed

    def run(self, writes: list | None) -> None:
        """The steps; ``writes`` ``[(array, index, values), ...]`` put ``values[k]`` into
        ``array[index]`` before step ``k`` (a scene's scripted motion)."""
        if self.replay is None:
            self._run(writes)
            return
        self.replay.before(writes)
        self._run(writes)
        self.replay.after()

    def _run(self, writes: list | None) -> None:
        m, d, buf, sd, step = self.model, self.data, self.sensordata, self._sd, mujoco.mj_step
        if writes is None and self.last_only:
            step(m, d, nstep=self.nstep)  # one C call
            buf[-1] = sd
            return
        if writes is None:
            for k in range(self.nstep):
                step(m, d)
                buf[k] = sd  # a view of MjData's own buffer, fetched once (0.25 us a step)
            return
        for k in range(self.nstep):
            for array, index, values in writes:
                array[index] = values[k]
            step(m, d)
            buf[k] = sd

    def filtered_wrench(
        self, w0: np.ndarray, mass: float, gravity: np.ndarray, keep: float, weights: np.ndarray
    ) -> np.ndarray:
        """``Plant._raw_wrench`` of every step, filtered from ``w0`` (sim.ft_kernel)."""
        out = np.empty(6)
        filtered_wrench(self.sensordata, self._adr, mass, gravity, w0, keep, weights, out)
        return out


def scene_tick(scene, model, data, nstep: int):
    """Run the scene's hook for a tick; the per-substep writes if it gives them."""
    hook = getattr(scene, "before_tick", None)
    if hook is None:
        scene.before_substep(model, data)  # held for the tick
        return None
    times = data.time + model.opt.timestep * np.arange(nstep)
    return hook(model, data, times)


def physics_only_factor(model: mujoco.MjModel, data: mujoco.MjData, seconds: float) -> float:
    """Simulated seconds per wall second of bare ``mj_step`` from ``data``'s state (on a copy,
    actuator commands and gains held): the limit of any plant loop on this scene."""
    d = copy.copy(data)
    nstep = max(1, round(seconds / model.opt.timestep))
    t0 = time.perf_counter()
    mujoco.mj_step(model, d, nstep=nstep)
    return nstep * model.opt.timestep / (time.perf_counter() - t0)


class PhysicsReplay:
    """The bare physics of a run's own ticks: at every tick's start (the scene's and the servo's
    writes made), the state is copied and, once the tick has run, its substeps are run again on
    the copy in one ``mj_step(nstep=...)`` call, timed. ``factor`` is the real-time factor of
    those calls alone: the limit of a plant loop on this run's states (a state at rest, as
    :func:`physics_only_factor` takes, steps faster than a tool sliding on a sheet). Ticks with
    per-substep writes (a scripted moving workpiece) are not replayed; ``skipped`` counts them.
    Attach with ``SubstepRunner.replay = PhysicsReplay(runner)``: a timed loop subtracts
    ``overhead_s`` (copies and replays), so that the loop and its bare physics are measured on
    the same ticks, interleaved. The copy runs the same steps, so its state stays the run's
    (checked in tests/test_plant_engine)."""

    def __init__(self, runner: SubstepRunner):
        self.runner, self.copy = runner, mujoco.MjData(runner.model)
        self.seconds, self.steps, self.skipped = 0.0, 0, 0
        self.overhead_s = 0.0  # all the time spent here, copies included: a loop subtracts it
        self._pending = False

    def before(self, writes) -> None:
        """At a tick's start (the scene's and the servo's writes made): copy the state."""
        t0 = time.perf_counter()
        self._pending = writes is None
        if writes is not None:
            self.skipped += 1
            return
        mujoco.mj_copyData(self.copy, self.runner.model, self.runner.data)
        self.overhead_s += time.perf_counter() - t0

    def after(self) -> None:
        """Once the tick has run: its substeps again on the copy, timed (the model's
        parameters are still the tick's)."""
        if not self._pending:
            return
        self._pending = False
        r = self.runner
        t0 = time.perf_counter()
        mujoco.mj_step(r.model, self.copy, nstep=r.nstep)
        dt = time.perf_counter() - t0
        self.seconds += dt
        self.steps += r.nstep
        self.overhead_s += dt

    @property
    def factor(self) -> float:
        return self.steps * self.runner.model.opt.timestep / self.seconds if self.seconds else 0.0
