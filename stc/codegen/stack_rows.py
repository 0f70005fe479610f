"""The rows of the tasks of :mod:`stc.tasks` as CasADi SX, one compiler per task type.

Each compiler mirrors its task's ``compute`` (and the same paper equations) on the symbols
``q``, ``qd`` and a parameter vector ``p`` of the task's own: its gains, targets and, for a
stateful task, the values its state update produced this tick. It returns a :class:`TaskRows`:

- ``A`` ``(m, n)``, ``b`` ``(m,)`` and ``act`` (``(m,)`` the switching activation, ``None`` for
  equality rows) as SX of ``q, qd, p``; ``phi`` the value a switching task keeps in ``task.phi``;
- ``pack(task, robot, m, out)``: writes the task's parameters of this tick into ``out``, the
  task's slice of ``p`` (targets change every tick, so they are inputs, not constants);
- ``unpack(task, phi)``: stores ``phi`` back in the task, as its ``compute`` would;
- ``keep`` and ``store(task, values)``: the memory a task carries to the next tick (the
  Jacobian of a backward-difference drift), an output of the graph that ``store`` writes back
  where the task's ``compute`` keeps it, only on a tick whose compiled rows answer.

What the graph takes as constants is what decides the rows' shape: the task type, its frame,
mask, reference, form and activation, and the robot's limits (which rows are finite). A task the
compiler does not know raises :class:`stc.errors.NotCompilable` naming it; the caller never gets
a row it cannot reproduce.

The compilers of :mod:`stc.tasks` are here; a task type defined elsewhere (a paper's own rows,
a user's) registers its compiler with :func:`register_rows_compiler` in a module that the code
asking for compiled rows imports first (003: ``stc.papers.p003_tracking.compiled_rows``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from stc.errors import NotCompilable, StateError
from stc.measurement import Measurement
from stc.robot import Robot
from stc.rotations import GIMBAL
from stc.tasks import ForceTask, FrameTask, JointLimitTask, JointSpeedLimitTask, PostureTask
from stc.tasks.base import TaskBase
from stc.tasks.frame import SIGN_ZERO

Pack = Callable[[TaskBase, Robot, Measurement, np.ndarray], None]


@dataclass
class TaskRows:
    """One task's rows as SX, and how its parameters go in and its ``phi`` comes out."""

    A: ca.SX
    b: ca.SX
    act: ca.SX | ca.DM | None
    phi: ca.SX | None
    p: ca.SX
    pack: Pack
    unpack: Callable[[TaskBase, np.ndarray], None] | None = None
    keep: ca.SX | None = None
    store: Callable[[TaskBase, np.ndarray], None] | None = None
    #: ``A`` has a column per driven joint of the stack already (as ``Stack._driven`` takes a
    #: task whose rows are over them), not one per joint of the robot
    driven: bool = False


class Kinematics:
    """Per frame, once per graph: the world pose, world-aligned and local Jacobians and the
    drift ``Jdot_w qd`` (Pinocchio's classical acceleration at ``qdd = 0``: ``d/dt (J_w qd)``
    along ``qd``, linear rows the origin's acceleration, angular rows ``d omega / dt``)."""

    def __init__(self, robot: Robot, q: ca.SX, qd: ca.SX):
        self.robot, self.q, self.qd = robot, q, qd
        self._cache: dict[str, tuple] = {}

    def frame(self, name: str) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
        """``(T, J_w, J_l, drift_w)`` of the frame ``name``."""
        if name not in self._cache:
            fns = self.robot.symbolic(name)  # raises the robot's RobotModelError if unknown
            T, Jw = fns.fk(self.q), fns.jacobian(self.q)
            R = T[:3, :3]
            Jl = ca.vertcat(ca.mtimes(R.T, Jw[:3, :]), ca.mtimes(R.T, Jw[3:, :]))
            drift = ca.jtimes(ca.mtimes(Jw, self.qd), self.q, self.qd)
            self._cache[name] = (T, Jw, Jl, drift)
        return self._cache[name]


def log3_sx(R: ca.SX) -> ca.SX:
    """The SO(3) log map as Pinocchio's ``log3`` computes it: ``theta = acos((tr - 1) / 2)``,
    ``w = theta / (2 sin theta) [R21 - R12, R02 - R20, R10 - R01]`` (a Taylor series below
    1e-4 rad) and, within 1e-2 of pi, the axis from the diagonal (the sign from the skew part)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    c = ca.fmin(ca.fmax((tr - 1) / 2, -1.0), 1.0)
    theta = ca.acos(c)
    v = ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    t = ca.if_else(theta < 1e-4, 1 + theta**2 / 6, theta / ca.sin(theta))
    regular = t / 2 * v
    cphi = -c  # cos(theta - pi)
    beta = theta**2 / (1 + cphi)
    diag = ca.vertcat(R[0, 0], R[1, 1], R[2, 2])
    mag = ca.sqrt(ca.fmax((diag + cphi) * beta, 0.0))
    sgn = ca.if_else(v > 0, 1.0, -1.0)
    near_pi = sgn * mag
    return ca.if_else(theta > np.pi - 1e-2, near_pi, regular)


def rpy_sx(R: ca.SX) -> ca.SX:
    """Roll-pitch-yaw of ``R = Rx Ry Rz`` as :func:`stc.rotations.rpy_from_quat_into` computes
    it from the quaternion of ``R`` (the same entries of the matrix; its gimbal-lock branch)."""
    m11, m12, m13 = R[0, 0], R[0, 1], R[0, 2]
    m21, m22, m23, m33 = R[1, 0], R[1, 1], R[1, 2], R[2, 2]
    roll = ca.atan2(-m23, m33)
    regular = ca.vertcat(
        roll, ca.atan2(m13, ca.cos(roll) * m33 - ca.sin(roll) * m23), ca.atan2(-m12, m11)
    )
    locked = ca.vertcat(0.0, ca.atan2(m13, m33), ca.atan2(m21, m22))
    gimbal = ca.logic_and(ca.fabs(m33) < GIMBAL, ca.fabs(m23) < GIMBAL)
    return ca.if_else(gimbal, locked, regular)


def rate_inverse_sx(roll: ca.SX, pitch: ca.SX) -> ca.SX:
    """``M^-1`` of ``omega = M d(rpy)/dt`` (:func:`stc.rotations.rate_inverse_into`)."""
    cr, sr, cp, sp = ca.cos(roll), ca.sin(roll), ca.cos(pitch), ca.sin(pitch)
    icp = 1.0 / cp
    return ca.vertcat(
        ca.horzcat(1.0, sr * sp * icp, -cr * sp * icp),
        ca.horzcat(0.0, cr, sr),
        ca.horzcat(0.0, -sr * icp, cr * icp),
    )


def wrap_angle_sx(a: ca.SX) -> ca.SX:
    """:func:`stc.rotations.wrap_angle`, ``(a + pi) mod 2 pi - pi``, with numpy's floored mod:
    C's ``fmod``, moved up by ``2 pi`` where it is negative."""
    r = ca.fmod(a + np.pi, 2.0 * np.pi)
    return ca.if_else(r < 0, r + 2.0 * np.pi, r) - np.pi


def _refuse_options(task: TaskBase, given: dict, compiled: dict[str, tuple]) -> None:
    """NotCompilable unless every option the compiler reads as fixed has a value it mirrors:
    a graph of other rows than the task's would answer on every tick between certificates."""
    for key, value in given.items():
        if value not in compiled[key]:
            took = " or ".join(repr(v) for v in compiled[key])
            raise NotCompilable(
                task.name,
                type(task).__name__,
                f"the compiled rows take {key}={took}, the task has {value!r}",
            )


def frame_rows(task: FrameTask, kin: Kinematics) -> TaskRows:
    """:meth:`FrameTask.compute` (000 eq. (29)-(30)) and :meth:`FrameTask.velocity_rows` (003
    eq. (3), (18)); ``p = [T_ref(16, row-major), v_ref(6), a_ref(6), kp(6), kd(6)]``, and for
    the backward drift ``[J_prev(6 n, row-major), first, Ts]`` (the difference's own), which
    keeps ``J`` for the next tick, and for the switching drift ``[u+(6)]``. With
    ``orientation="rpy"`` the target is ``p[0:6]`` and the rows are of the analytic Jacobian
    (000 pseudo-code, Jacobian function), with the backward or switching drift. Backward target
    rates are the task's own update (:meth:`FrameTask.advance`, before the pack)."""
    _refuse_options(
        task,
        {"orientation": task.orientation, "drift": task.drift_mode},
        {"orientation": ("log", "rpy"), "drift": ("exact", "backward", "switching")},
    )  # fmt: skip
    if task.orientation == "rpy" and task.drift_mode == "exact":  # rpy_drift: not mirrored
        raise NotCompilable(task.name, "FrameTask", "orientation='rpy' takes drift='backward' "
                            "or 'switching' in the compiled rows, not 'exact'")  # fmt: skip
    n = kin.robot.n
    backward, switching = task.drift_mode == "backward", task.drift_mode == "switching"
    p = ca.SX.sym(f"p_{task.name}", 40 + (6 * n + 2 if backward else 0) + (6 if switching else 0))
    T, Jw, Jl, drift = kin.frame(task.frame)
    R = T[:3, :3]
    v_ref, a_ref, kp, kd = p[16:22], p[22:28], p[28:34], p[34:40]
    if task.orientation == "rpy":  # the analytic Jacobian and the rpy pose (stc.rotations)
        rpy = rpy_sx(R)
        J = ca.vertcat(Jw[:3, :], ca.mtimes(rate_inverse_sx(rpy[0], rpy[1]), Jw[3:, :]))
        e = p[0:6] - ca.vertcat(T[:3, 3], rpy)
        e = ca.vertcat(e[:3], wrap_angle_sx(e[3:]))  # compare angles, not numbers
    else:
        J = Jw
        T_ref = ca.reshape(p[0:16], 4, 4).T
        e = ca.vertcat(T_ref[:3, 3] - T[:3, 3], log3_sx(ca.mtimes(T_ref[:3, :3], R.T)))
    if backward:  # 000 pseudo-code line 6: Jdot = (J - J_prev) / Ts, 0 at the first sample
        J_prev = ca.reshape(p[40 : 40 + 6 * n], n, 6).T  # stored row-major
        Jdot = ca.if_else(p[40 + 6 * n] > 0.5, ca.SX.zeros(6, n), (J - J_prev) / p[41 + 6 * n])
        drift = ca.mtimes(Jdot, kin.qd)
    if task.form == "velocity":
        r = v_ref + kp * e  # 003 eq. (18)
    else:
        e_dot = v_ref - ca.mtimes(J, kin.qd)
        a_c = a_ref + kd * e_dot + kp * e  # 000 eq. (30)
        if switching:  # 002 eq. (19), (23): the switching term stands in for - Jdot qd
            u_plus = p[40:46]
            s_ = e_dot + kp / kd * e
            r = a_c + ca.if_else(ca.fabs(s_) <= SIGN_ZERO, 0.0, ca.sign(s_)) * u_plus
        else:
            r = a_c - drift  # 000 eq. (29)
    if task.reference == "world":
        A, b = J, r
    else:  # the frame's axes: R^T per 3-block
        A, b = Jl, ca.vertcat(ca.mtimes(R.T, r[:3]), ca.mtimes(R.T, r[3:]))
    rows = [int(i) for i in task.rows]
    rpy_target = task.orientation == "rpy"

    def pack_plain(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, FrameTask)  # the hot path of a plain frame task: no branches
        if t.target is None:
            raise StateError(f"task {t.name!r}: no target; call set_target(pose) first")
        out[0:16] = t.target.reshape(16)  # row-major, as the graph reads it
        out[16:22], out[22:28] = t.v_ref, t.a_ref
        out[28:34], out[34:40] = t.kp, t.kd  # a scalar gain broadcasts

    def pack_options(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, FrameTask)
        if t.target is None:
            raise StateError(f"task {t.name!r}: no target; call set_target(pose) first")
        if rpy_target:
            out[0:6] = t.target  # [x y z roll pitch yaw]
        else:
            out[0:16] = t.target.reshape(16)  # row-major, as the graph reads it
        out[16:22], out[22:28] = t.v_ref, t.a_ref
        out[28:34], out[34:40] = t.kp, t.kd  # a scalar gain broadcasts
        if backward:
            assert t.d_J is not None
            prev = t.d_J.prev
            out[40 : 40 + 6 * n] = 0.0 if prev is None else prev.reshape(6 * n)
            out[40 + 6 * n] = 1.0 if prev is None else 0.0
            out[41 + 6 * n] = t.d_J.Ts
        if switching:
            out[40:46] = t.u_plus  # a scalar broadcasts

    pack = pack_options if rpy_target or backward or switching else pack_plain
    if not backward:
        return TaskRows(A[rows, :], b[rows], None, None, p, pack)

    def store(t: TaskBase, values: np.ndarray) -> None:  # what d_J.update(J) keeps
        assert isinstance(t, FrameTask) and t.d_J is not None
        t.d_J.prev = values.reshape(6, n).copy()

    keep = ca.reshape(J.T, 6 * n, 1)  # J row-major (the analytic one with rpy)
    return TaskRows(A[rows, :], b[rows], None, None, p, pack, keep=keep, store=store)


def posture_rows(task: PostureTask, kin: Kinematics) -> TaskRows:
    """000 eq. (31): ``I qdd = K_p (q_t - q) - K_d qd``; ``p = [q_t(n), kp(n), kd(n)]``."""
    n = kin.robot.n
    p = ca.SX.sym(f"p_{task.name}", 3 * n)
    b = p[n : 2 * n] * (p[:n] - kin.q) - p[2 * n :] * kin.qd  # 000 eq. (31)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, PostureTask)
        out[:n] = t._target(robot)  # its shape checks, as compute makes them
        out[n : 2 * n], out[2 * n :] = t.kp, t.kd

    return TaskRows(ca.SX.eye(n), b, None, None, p, pack)


def _store_phi(t: TaskBase, phi: np.ndarray) -> None:
    setattr(t, "phi", phi)  # noqa: B010 - every switching task of stc.tasks has one


def _pos(phi: ca.SX) -> ca.SX:
    return ca.if_else(phi > 0, 1.0, 0.0)  # 002 eq. (9)


def joint_limit_rows(task: JointLimitTask, kin: Kinematics) -> TaskRows:
    """003 eq. (25) on the limits: ``phi = [q - (q_max - margin) + K qd; (q_min + margin) - q -
    K qd]``, rows ``[K I; -K I] qdd = -u+`` while ``phi > 0`` (002 eq. (17)); in velocity form
    ``A qd <= -sigma``. ``p = [margin(n), K, u+]``; a joint without a limit has no active row."""
    _refuse_options(task, {"switching": task.switching}, {"switching": ("paper",)})  # 002 (9)
    robot, n, q, qd = kin.robot, kin.robot.n, kin.q, kin.qd
    p = ca.SX.sym(f"p_{task.name}", n + 2)
    margin, K, gain = p[:n], p[n], p[n + 1]
    finite = np.concatenate([np.isfinite(robot.upper), np.isfinite(robot.lower)])
    up = ca.DM(np.where(np.isfinite(robot.upper), robot.upper, 0.0))
    lo = ca.DM(np.where(np.isfinite(robot.lower), robot.lower, 0.0))
    sigma = ca.vertcat(q - (up - margin), (lo + margin) - q)
    phi_raw = ca.vertcat(q - (up - margin) + K * qd, (lo + margin) - q - K * qd)  # 003 eq. (25)
    fin = ca.DM(finite.astype(float))
    phi = ca.if_else(fin > 0, phi_raw, -np.inf)
    A = ca.vertcat(K * ca.SX.eye(n), -K * ca.SX.eye(n))
    if task.form == "velocity":
        A = ca.diag(fin) @ A
        b = ca.if_else(fin > 0, -sigma, 0.0)  # 003 eq. (25): phi <= 0
        act = _pos(phi) if task.activation == "violated" else fin
    else:
        b, act = -gain * ca.DM.ones(2 * n), _pos(phi)  # 002 eq. (17)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, JointLimitTask)
        out[:n] = np.broadcast_to(t.margin, (n,))
        out[n], out[n + 1] = t.K, 0.0 if t.gain is None else t.gain

    return TaskRows(A, b, act, phi, p, pack, _store_phi)


def joint_speed_limit_rows(task: JointSpeedLimitTask, kin: Kinematics) -> TaskRows:
    """003 eq. (12) per joint: ``phi = |qd| - qd_max``, rows ``diag(sign qd) qdd = -u+`` while
    ``phi > 0`` (002 eq. (17)); velocity form ``[I; -I] qd <= [qd_max; qd_max]``.
    ``p = [qd_max(n), u+]``."""
    _refuse_options(task, {"switching": task.switching}, {"switching": ("paper",)})  # 002 (9)
    n, qd = kin.robot.n, kin.qd
    p = ca.SX.sym(f"p_{task.name}", n + 1)
    lim, gain = p[:n], p[n]
    if task.form == "velocity":
        phi = ca.vertcat(qd - lim, -qd - lim)
        A = ca.vertcat(ca.SX.eye(n), -ca.SX.eye(n))
        b = ca.vertcat(lim, lim)
        act = _pos(phi) if task.activation == "violated" else ca.DM.ones(2 * n)
    else:
        phi = ca.fabs(qd) - lim  # 003 eq. (12)
        A, b, act = ca.diag(ca.sign(qd)), -gain * ca.DM.ones(n), _pos(phi)  # 002 eq. (17)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, JointSpeedLimitTask)
        out[:n] = t._limit(robot)
        out[n] = 0.0 if t.gain is None else t.gain

    return TaskRows(A, b, act, phi, p, pack, _store_phi)


def force_rows(task: ForceTask, kin: Kinematics) -> TaskRows:
    """000 eq. (27): ``-K_c H J_n qdd = -g o sign(phi)``. ``phi`` and ``g`` come from the task's
    own state update (:meth:`ForceTask.advance`, 000 eq. (13)-(25), run in Python by the caller
    before ``pack``); ``p = [phi(k), g(k), Kc(k)]``."""
    k = task.rows.size
    p = ca.SX.sym(f"p_{task.name}", 3 * k)
    phi, g, Kc = p[:k], p[k : 2 * k], p[2 * k :]
    Jl = kin.frame(task.frame)[2]
    rows = [int(i) for i in task.rows]
    A = -ca.diag(Kc) @ Jl[rows, :]  # 000 eq. (27), sign: stc.tasks.constraints
    b = -g * ca.sign(phi)  # 000 eq. (27)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, ForceTask)
        out[:k], out[k : 2 * k], out[2 * k :] = t.phi, t.gain, t.Kc

    return TaskRows(A, b, None, None, p, pack)


#: ``fn(task, kin)`` of one task type (its first argument typed as that type)
Compiler = Callable[[Any, Kinematics], TaskRows]

COMPILERS: dict[type, Compiler] = {
    FrameTask: frame_rows,
    PostureTask: posture_rows,
    JointLimitTask: joint_limit_rows,
    JointSpeedLimitTask: joint_speed_limit_rows,
    ForceTask: force_rows,
}


def register_rows_compiler(task_type: type) -> Callable[[Compiler], Compiler]:
    """Decorator: ``fn(task, kin) -> TaskRows`` compiles the rows of ``task_type`` (its exact
    type, as :func:`task_rows` looks it up); a type registered twice is a programming error."""

    def register(fn: Compiler) -> Compiler:
        if task_type in COMPILERS and COMPILERS[task_type] is not fn:
            raise ValueError(f"a rows compiler of {task_type.__name__} is registered already")
        COMPILERS[task_type] = fn
        return fn

    return register


def task_rows(task: TaskBase, kin: Kinematics) -> TaskRows:
    """The compiler of ``task``'s exact type; :class:`NotCompilable` naming it otherwise."""
    compiler = COMPILERS.get(type(task))
    if compiler is None:
        raise NotCompilable(
            task.name,
            type(task).__name__,
            f"the compiled stack tick takes {sorted(c.__name__ for c in COMPILERS)}",
        )
    return compiler(task, kin)
