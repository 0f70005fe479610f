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

The compilers of the posture, limit and force tasks are here, ``FrameTask``'s in
:mod:`stc.codegen.frame_rows`, the contact and workspace tasks' in
:mod:`stc.codegen.contact_rows` (both registered on import by ``stack_tick``). A task type
defined elsewhere (a paper's own rows, a user's) registers its compiler with
:func:`register_rows_compiler` in a module that the code asking for compiled rows imports first
(003: ``stc.papers.p003_tracking.compiled_rows``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from stc.errors import NotCompilable
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks import ForceTask, JointLimitTask, JointSpeedLimitTask, PostureTask
from stc.tasks.base import TaskBase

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


def refuse_options(task: TaskBase, given: dict, compiled: dict[str, tuple]) -> None:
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


def pos_sx(phi: ca.SX) -> ca.SX:
    return ca.if_else(phi > 0, 1.0, 0.0)  # 002 eq. (9)


def joint_limit_rows(task: JointLimitTask, kin: Kinematics) -> TaskRows:
    """003 eq. (25) on the limits: ``phi = [q - (q_max - margin) + K qd; (q_min + margin) - q -
    K qd]``, rows ``[K I; -K I] qdd = -u+`` while ``phi > 0`` (002 eq. (17)); in velocity form
    ``A qd <= -sigma``. ``p = [margin(n), K, u+]``; a joint without a limit has no active row."""
    refuse_options(task, {"switching": task.switching}, {"switching": ("paper",)})  # 002 (9)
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
        act = pos_sx(phi) if task.activation == "violated" else fin
    else:
        b, act = -gain * ca.DM.ones(2 * n), pos_sx(phi)  # 002 eq. (17)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, JointLimitTask)
        out[:n] = np.broadcast_to(t.margin, (n,))
        out[n], out[n + 1] = t.K, 0.0 if t.gain is None else t.gain

    return TaskRows(A, b, act, phi, p, pack, _store_phi)


def joint_speed_limit_rows(task: JointSpeedLimitTask, kin: Kinematics) -> TaskRows:
    """003 eq. (12) per joint: ``phi = |qd| - qd_max``, rows ``diag(sign qd) qdd = -u+`` while
    ``phi > 0`` (002 eq. (17)); velocity form ``[I; -I] qd <= [qd_max; qd_max]``.
    ``p = [qd_max(n), u+]``."""
    refuse_options(task, {"switching": task.switching}, {"switching": ("paper",)})  # 002 (9)
    n, qd = kin.robot.n, kin.qd
    p = ca.SX.sym(f"p_{task.name}", n + 1)
    lim, gain = p[:n], p[n]
    if task.form == "velocity":
        phi = ca.vertcat(qd - lim, -qd - lim)
        A = ca.vertcat(ca.SX.eye(n), -ca.SX.eye(n))
        b = ca.vertcat(lim, lim)
        act = pos_sx(phi) if task.activation == "violated" else ca.DM.ones(2 * n)
    else:
        phi = ca.fabs(qd) - lim  # 003 eq. (12)
        A, b, act = ca.diag(ca.sign(qd)), -gain * ca.DM.ones(n), pos_sx(phi)  # 002 eq. (17)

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
