"""The plant's "c" engine: the joint servo as MuJoCo actuators, a tick's substeps without Python.

``PlantConfig.engine = "python"`` runs, for every physics step, the scene hook, the computed-
torque servo (``mj_fullM``, ``M @ acc + bias``), ``mj_step``, the guard and the F/T filter in
Python (``sim.plant``). This engine moves everything per substep into MuJoCo and sets it once
per tick (``Ts``):

- the computed-torque servo ``tau = M (kp e + kv e') + c + B qd`` (``e = q_ref - q``) is MuJoCo
  actuators with ``M`` and the Coriolis torque ``c`` held for the tick: ``M = V diag(lam) V^T``
  (``eigh`` at the tick start), one fixed tendon per eigenvector ``v_k`` (length ``v_k . q``,
  its coefficients rewritten each tick) and on it a ``general`` actuator with an integrator
  state and an affine bias, ``force_k = kp lam_k (act_k - v_k . q) + kv lam_k (v_k . qd_ref -
  v_k . qd)``: the tendons map it back to ``V diag(lam) V^T (kp e + kv e') = M (...)``, exactly.
  ``act_k`` starts at ``v_k . q_ref`` and integrates ``ctrl_k = v_k . qd_ff`` (the python
  servo's feed-forward ramp, the same Euler ramp); velocity mode has ``kp = 0``,
  ``kv = velocity_gain``. The joint motors carry ``c`` (constant) and ``B qd`` (the joints'
  viscous damping, compensated as the python servo does). ``diagonal_only`` (``M``'s diagonal,
  no modes) is kept to measure what the modes buy (docs/performance.md);
- a tick of one substep (001's belt) applies the python servo's torque as a constant instead:
  MuJoCo's implicit actuator damping (implicitfast) dipped the belt's normal force at a feed
  start;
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
import time

import mujoco
import numpy as np

from sim.model import ArmSpec


def prepare_spec(arm: ArmSpec) -> None:
    """Add the servo's modal actuators and let MuJoCo compensate gravity (module docstring)."""
    add_frame_sensors(arm)
    spec, joints = arm.spec, set(arm.joints)
    for name in arm.actuators:  # the joint motors carry Coriolis, damping and gravcomp
        act = spec.actuator(name)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.gainprm[0] = 0.0
    for k in range(len(arm.joints)):  # one fixed tendon per eigenvector of M, set per tick
        tendon = spec.add_tendon(name=f"servo_mode{k + 1}")
        for j, name in enumerate(arm.joints):
            tendon.wrap_joint(name, 1.0 if j == k else 0.0)
        spec.add_actuator(
            name=f"servo_mode{k + 1}",
            target=f"servo_mode{k + 1}",
            trntype=mujoco.mjtTrn.mjTRN_TENDON,
            dyntype=mujoco.mjtDyn.mjDYN_INTEGRATOR,  # act' = ctrl: the reference ramp
            gaintype=mujoco.mjtGain.mjGAIN_FIXED,
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            gainprm=[0.0] * 10,
        )
    for name in arm.joints:
        spec.joint(name).actgravcomp = True
    for body in spec.bodies:  # every body carried by an arm joint, the tool included
        b = body
        while b is not None and b.name != "world":
            if any(j.name in joints for j in b.joints):
                body.gravcomp = 1.0
                break
            b = b.parent


def filter_weights(n: int, alpha: float) -> tuple[float, np.ndarray]:
    """``w_n = a0 w_0 + weights @ raw`` for ``w_{k+1} = w_k + alpha (raw_k - w_k)``, k < n."""
    if alpha == 1.0:  # filter off: the last raw value
        weights = np.zeros(n)
        weights[-1] = 1.0
        return 0.0, weights
    keep = 1.0 - alpha
    return keep**n, alpha * keep ** np.arange(n - 1, -1, -1)


class ActuatorServo:
    """The servo of the module docstring on a model prepared by :func:`prepare_spec`."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, arm: ArmSpec, n: int):
        self.model, self.data, self.n = model, data, n
        obj = mujoco.mjtObj
        motors = [mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, a) for a in arm.actuators]
        if motors != list(range(n)):
            raise RuntimeError("the arm's actuators must be the model's first n actuators")
        names = [f"servo_mode{k + 1}" for k in range(n)]
        self._modes = np.array([mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, a) for a in names])
        self._act = model.actuator_actadr[self._modes].copy()
        tendons = [mujoco.mj_name2id(model, obj.mjOBJ_TENDON, a) for a in names]
        self._wrap = np.array([model.tendon_adr[t] + np.arange(n) for t in tendons])  # [k, j]
        joint_ids = [mujoco.mj_name2id(model, obj.mjOBJ_JOINT, j) for j in arm.joints]
        if np.any(model.wrap_objid[self._wrap] != np.array(joint_ids)):
            raise RuntimeError("the servo tendons must wrap the arm's joints in order")
        self._M = np.zeros((model.nv, model.nv))
        self._V = np.eye(n)  # the present modes (columns)
        self.diagonal_only = False  # M's diagonal alone: only to measure what M buys

    def q_ref(self) -> np.ndarray:
        """Where the position reference's ramp is now (the modes' integrator states)."""
        return self._V @ self.data.act[self._act]

    def set_gains(self, mode: str, kp: float, kv: float, q_ref, qd_ref, Ts: float) -> None:
        """Modes, gains and reference for the coming tick, from the present state."""
        m, d, n = self.model, self.data, self.n
        mujoco.mj_fullM(m, d, self._M)
        M = self._M[:n, :n]
        coriolis = d.qfrc_bias[:n] - d.qfrc_gravcomp[:n]  # gravity is MuJoCo's, live
        if round(Ts / m.opt.timestep) == 1:  # one step a tick: the python servo's torque
            e0 = q_ref - d.qpos[:n] if mode == "position" else 0.0
            self._explicit(M, coriolis, kp * e0 + kv * (qd_ref - d.qvel[:n]))
            return
        if self.diagonal_only:
            lam, V = np.diag(M).copy(), np.eye(n)
        else:
            lam, V = np.linalg.eigh(M)  # M = V diag(lam) V^T: the modes of the tick
        self._V = V
        m.wrap_prm[self._wrap] = V.T  # tendon k: length v_k . q
        position = mode == "position"
        modes = self._modes
        m.actuator_gainprm[modes, 0] = kp * lam if position else 0.0
        m.actuator_biasprm[modes, 0] = kv * lam * (V.T @ qd_ref)
        m.actuator_biasprm[modes, 1] = -kp * lam if position else 0.0
        m.actuator_biasprm[modes, 2] = -kv * lam
        d.act[self._act] = V.T @ q_ref if position else 0.0
        d.ctrl[modes] = V.T @ qd_ref if position else 0.0
        m.actuator_biasprm[:n, 0] = coriolis
        m.actuator_biasprm[:n, 2] = m.dof_damping[:n]

    def _explicit(self, M: np.ndarray, coriolis: np.ndarray, acc: np.ndarray) -> None:
        """A constant torque ``M acc + c + B qd``: with MuJoCo's implicit actuator damping a
        single-step tick started feed motions with a 12 % normal-force dip on 001's belt."""
        m, d, n, modes = self.model, self.data, self.n, self._modes
        m.actuator_gainprm[modes, 0] = 0.0
        m.actuator_biasprm[modes, :3] = 0.0
        d.act[self._act] = d.ctrl[modes] = 0.0
        m.actuator_biasprm[:n, 2] = 0.0
        m.actuator_biasprm[:n, 0] = M @ acc + coriolis + m.dof_damping[:n] * d.qvel[:n]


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
        self._f, self._t, self._com = adr["ft_force"], adr["ft_torque"], adr["tool_com"]
        self._axes = adr["ft_xaxis"]  # x, y, z axes follow each other: R's columns, 9 values
        if [adr[a] - self._axes for a in _FRAME_SENSORS[:3]] != [0, 3, 6]:
            raise RuntimeError("the F/T site's axis sensors must be consecutive")

    def run(self, writes: list | None) -> None:
        """The steps; ``writes`` ``[(array, index, values), ...]`` put ``values[k]`` into
        ``array[index]`` before step ``k`` (a scene's scripted motion)."""
        m, d, buf = self.model, self.data, self.sensordata
        if writes is None and self.last_only:
            mujoco.mj_step(m, d, nstep=self.nstep)  # one C call
            buf[-1] = d.sensordata
            return
        if writes is None:
            for k in range(self.nstep):
                mujoco.mj_step(m, d)
                buf[k] = d.sensordata
            return
        for k in range(self.nstep):
            for array, index, values in writes:
                array[index] = values[k]
            mujoco.mj_step(m, d)
            buf[k] = d.sensordata

    def raw_wrenches(self, mass: float, gravity: np.ndarray) -> np.ndarray:
        """``Plant._raw_wrench`` of every step at once, ``(nstep, 6)``."""
        s = self.sensordata
        g_site = s[:, self._axes : self._axes + 9].reshape(-1, 3, 3) @ gravity  # R^T g
        f_weight = -mass * g_site
        c = s[:, self._com : self._com + 3]
        tau_weight = (
            c[:, [1, 2, 0]] * f_weight[:, [2, 0, 1]] - c[:, [2, 0, 1]] * f_weight[:, [1, 2, 0]]
        )
        f, tau = s[:, self._f : self._f + 3], s[:, self._t : self._t + 3]
        return -np.concatenate([f - f_weight, tau - tau_weight], axis=1)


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
