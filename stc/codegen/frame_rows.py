"""The compiled rows of :class:`stc.tasks.FrameTask` (:mod:`stc.codegen.stack_rows`), in every
reading the papers use: the log or roll-pitch-yaw orientation error, the exact, backward or
switching drift, given or backward target rates; registered on import (``stack_tick`` imports
this). The rotation helpers mirror :mod:`stc.rotations` and Pinocchio's ``log3`` on CasADi
symbols.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from stc.codegen.stack_rows import Kinematics, TaskRows, refuse_options, register_rows_compiler
from stc.errors import NotCompilable, StateError
from stc.measurement import Measurement
from stc.robot import Robot
from stc.rotations import GIMBAL
from stc.tasks import FrameTask
from stc.tasks.base import TaskBase
from stc.tasks.frame import SIGN_ZERO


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


@register_rows_compiler(FrameTask)
def frame_rows(task: FrameTask, kin: Kinematics) -> TaskRows:
    """:meth:`FrameTask.compute` (000 eq. (29)-(30)) and :meth:`FrameTask.velocity_rows` (003
    eq. (3), (18)); ``p = [T_ref(16, row-major), v_ref(6), a_ref(6), kp(6), kd(6)]``, and for
    the backward drift ``[J_prev(6 n, row-major), first, Ts]`` (the difference's own), which
    keeps ``J`` for the next tick, and for the switching drift ``[u+(6)]``. With
    ``orientation="rpy"`` the target is ``p[0:6]`` and the rows are of the analytic Jacobian
    (000 pseudo-code, Jacobian function), with the backward or switching drift. Backward target
    rates are the task's own update (:meth:`FrameTask.advance`, before the pack)."""
    refuse_options(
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
    target = slice(0, 6 if task.orientation == "rpy" else 16)  # [x y z r p y] or T row-major

    def pack_plain(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, FrameTask)
        if t.target is None:
            raise StateError(f"task {t.name!r}: no target; call set_target(pose) first")
        out[target] = t.target.reshape(-1)  # row-major, as the graph reads it
        out[16:22], out[22:28] = t.v_ref, t.a_ref
        out[28:34], out[34:40] = t.kp, t.kd  # a scalar gain broadcasts

    def pack_options(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        pack_plain(t, robot, m, out)
        assert isinstance(t, FrameTask)
        if backward:
            assert t.d_J is not None
            prev = t.d_J.prev
            out[40 : 40 + 6 * n] = 0.0 if prev is None else prev.reshape(6 * n)
            out[40 + 6 * n] = 1.0 if prev is None else 0.0
            out[41 + 6 * n] = t.d_J.Ts
        if switching:
            out[40:46] = t.u_plus  # a scalar broadcasts

    pack = pack_options if backward or switching else pack_plain  # no branch for a plain task
    if not backward:
        return TaskRows(A[rows, :], b[rows], None, None, p, pack)

    def store(t: TaskBase, values: np.ndarray) -> None:  # what d_J.update(J) keeps
        assert isinstance(t, FrameTask) and t.d_J is not None
        t.d_J.prev = values.reshape(6, n).copy()

    keep = ca.reshape(J.T, 6 * n, 1)  # J row-major (the analytic one with rpy)
    return TaskRows(A[rows, :], b[rows], None, None, p, pack, keep=keep, store=store)
