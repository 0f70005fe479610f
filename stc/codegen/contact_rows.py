"""The compiled rows of the contact and workspace tasks of :mod:`stc.tasks` (002's Level 1 and
Level 3, 003's canvas): :class:`~stc.tasks.ApproachTask`, :class:`~stc.tasks.BoundaryTask`,
:class:`~stc.tasks.PlaneTask` and :class:`~stc.tasks.AdmittanceTask`, registered with
:func:`stc.codegen.stack_rows.register_rows_compiler` on import (``stack_tick`` imports this).

Each mirrors its task's ``compute`` on the same symbols as :mod:`stc.codegen.stack_rows`; what a
task reads from the measurement (the distance and normal of 002's vision, the workpiece pose,
the F/T wrench) is packed into its parameters with the task's own checks. The switching tasks
give back, through ``phi``, what their ``compute`` keeps for a log (``phi``, and the
``ConstraintRow`` or ``sigma``); the admittance its twist and ``s = C v - F`` through ``keep``.
The ``"discrete"`` switching (inequality rows posed for the next sample) is refused.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from stc.codegen.stack_rows import Kinematics, TaskRows, pos_sx, refuse_options
from stc.codegen.stack_rows import register_rows_compiler as register
from stc.errors import ShapeError
from stc.measurement import Measurement
from stc.robot import Robot
from stc.rotations import quat_matrix
from stc.tasks import AdmittanceTask, ApproachTask, BoundaryTask, PlaneTask
from stc.tasks.base import TaskBase
from stc.tasks.constraints import _extra
from stc.tasks.geometry import ConstraintRow
from stc.validate import as_finite

PAPER = {"switching": ("paper",)}  # 002 eq. (9): the switched row


def _keep_row(t: TaskBase, values: np.ndarray) -> None:
    """``phi`` and the :class:`ConstraintRow` a one-row task's ``compute`` keeps."""
    phi, value, rate = (float(v) for v in values[:3])
    t.phi = phi  # type: ignore[attr-defined]
    t._last = ConstraintRow(phi, values[3:].copy(), value, rate)  # type: ignore[attr-defined]


@register(ApproachTask)
def approach_rows(task: ApproachTask, kin: Kinematics) -> TaskRows:
    """002 eq. (10)-(11), (18): ``phi_d = eps_d - d - K_d1 d_dot``, ``d_dot = -n^T J_v qd``,
    the row ``K_d1 n^T J_v qdd = -u+`` while ``phi_d > 0``; ``p = [d, n(3), eps_d, K_d1, u+]``."""
    refuse_options(task, {"switching": task.switching}, PAPER)
    p = ca.SX.sym(f"p_{task.name}", 7)
    d, n, eps_d, K, u = p[0], p[1:4], p[4], p[5], p[6]
    nJ = ca.mtimes(n.T, kin.frame(task.frame)[1][:3, :])  # J_v: world and analytic alike
    d_dot = -ca.mtimes(nJ, kin.qd)  # 002 eq. (11)
    phi = eps_d - d - K * d_dot  # 002 eq. (10)
    Lg = K * nJ  # 002 eq. (18), first row

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, ApproachTask)
        out[0] = float(np.ravel(_extra(t.name, m, t.distance))[0])
        out[1:4] = as_finite("approach.n", _extra(t.name, m, t.normal), shape=(3,))
        out[4], out[5], out[6] = t.eps_d, t.K_d1, t.u_plus

    kept = ca.vertcat(phi, eps_d - d, -d_dot, Lg.T)  # phi, value, rate, Lg_phi
    return TaskRows(Lg, -u * ca.DM.ones(1), pos_sx(phi), kept, p, pack, _keep_row)


@register(BoundaryTask)
def boundary_rows(task: BoundaryTask, kin: Kinematics) -> TaskRows:
    """002 eq. (12)-(15), (18): ``phi_b = sigma_b + K_b1 C^T R_w^T J_v qd``, the row ``K_b1 C^T
    R_w^T J_v qdd = -u+`` while ``phi_b > 0``; ``p = [R_w(9, row-major), o_w(3), p_c(3),
    axes(3), m, K_b1, u+]``."""
    refuse_options(task, {"switching": task.switching}, PAPER)
    p = ca.SX.sym(f"p_{task.name}", 23)
    R_w, o_w = ca.reshape(p[0:9], 3, 3).T, p[9:12]
    center, axes, m, K, u = p[12:15], p[15:18], p[18], p[19], p[20]
    T, Jw = kin.frame(task.frame)[:2]
    p_w = ca.mtimes(R_w.T, T[:3, 3] - o_w)
    r = (p_w - center) / axes
    a = ca.fabs(r)
    sigma = -1.0 + ca.sum1(a**m)  # 002 eq. (13)
    C = m * ca.sign(r) * a ** (m - 1.0) / axes  # 002 eq. (15)
    row = ca.mtimes(ca.mtimes(C.T, R_w.T), Jw[:3, :])
    sigma_dot = ca.mtimes(row, kin.qd)  # 002 eq. (14)
    phi = sigma + K * sigma_dot  # 002 eq. (12)

    def pack(t: TaskBase, robot: Robot, m_: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, BoundaryTask)
        if t.R_w is not None and t.o_w is not None:
            Rw, ow = t.R_w, t.o_w
        else:
            pose = _extra(t.name, m_, t.workpiece)
            Rw, ow = quat_matrix(pose[3:]), pose[:3]
        out[0:9], out[9:12] = Rw.reshape(9), ow
        out[12:15], out[15:18] = t.center, t.axes
        out[18], out[19], out[20] = t.m, t.K_b1, t.u_plus

    kept = ca.vertcat(phi, sigma, sigma_dot, (K * row).T)  # phi, value, rate, Lg_phi
    return TaskRows(K * row, -u * ca.DM.ones(1), pos_sx(phi), kept, p, pack, _keep_row)


@register(PlaneTask)
def plane_rows(task: PlaneTask, kin: Kinematics) -> TaskRows:
    """003 eq. (25) on ``sigma = N p - c`` (003 eq. (32)-(35) for the canvas): ``phi = sigma +
    K N J_v qd``; rows ``K N J_v qdd = -u+`` while ``phi > 0`` (002 eq. (17)), or in velocity
    form ``K N J_v qd <= -sigma`` (003 eq. (17)); ``p = [N(3 k, row-major), c(k), K, u+]``."""
    refuse_options(task, {"switching": task.switching}, PAPER)
    k = task.offsets.size
    p = ca.SX.sym(f"p_{task.name}", 4 * k + 2)
    N, c, K, u = ca.reshape(p[: 3 * k], 3, k).T, p[3 * k : 4 * k], p[4 * k], p[4 * k + 1]
    T, Jw = kin.frame(task.frame)[:2]
    G = ca.mtimes(N, Jw[:3, :])
    sigma = ca.mtimes(N, T[:3, 3]) - c
    phi = sigma + K * ca.mtimes(G, kin.qd)  # 003 eq. (25)
    if task.form == "velocity":
        b = -sigma  # 003 eq. (17): phi <= 0 on the commanded qd
        act = pos_sx(phi) if task.activation == "violated" else ca.DM.ones(k)
    else:
        b, act = -u * ca.DM.ones(k), pos_sx(phi)  # 002 eq. (17)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, PlaneTask)
        if t.normals.shape != (k, 3) or t.offsets.shape != (k,):  # the graph's row count
            raise ShapeError(f"task {t.name!r} normals, offsets (compiled for {k} planes)",
                             f"({k}, 3), ({k},)", t.normals.shape + t.offsets.shape)  # fmt: skip
        out[: 3 * k], out[3 * k : 4 * k] = t.normals.reshape(3 * k), t.offsets
        out[4 * k], out[4 * k + 1] = t.K, 0.0 if t.u_plus is None else t.u_plus

    def unpack(t: TaskBase, values: np.ndarray) -> None:
        setattr(t, "phi", values[:k].copy())  # noqa: B010 - as compute keeps them
        setattr(t, "sigma", values[k:].copy())  # noqa: B010

    return TaskRows(K * G, b, act, ca.vertcat(phi, sigma), p, pack, unpack)


@register(AdmittanceTask)
def admittance_rows(task: AdmittanceTask, kin: Kinematics) -> TaskRows:
    """002 eq. (20)-(22): ``M J_n qdd = F - C J_n qd - sign(C J_n qd - F) u+`` (the switching
    drift) or ``- M Jdot_n qd`` (the exact one, ``d/dt (J_n qd) - J_n qdd``: the world drift
    turned into the frame, ``- omega x v``); ``p = [F(6), M(6), C(6), u+(6)]``. Keeps the twist
    ``v`` and ``s = C v - F``."""
    p = ca.SX.sym(f"p_{task.name}", 24)
    F, M, C, u = p[0:6], p[6:12], p[12:18], p[18:24]
    T, _, Jl, drift_w = kin.frame(task.frame)
    v = ca.mtimes(Jl, kin.qd)  # 002 eq. (20): v_n = J_n qd
    damping = C * v
    s = damping - F
    if task.drift_mode == "switching":
        b = F - damping - ca.sign(s) * u  # 002 eq. (22)
    else:  # 002 eq. (21), stc.tasks.base.velocity_drift_local
        R = T[:3, :3]
        lin = ca.mtimes(R.T, drift_w[:3]) - ca.cross(v[3:], v[:3])
        b = F - damping - M * ca.vertcat(lin, ca.mtimes(R.T, drift_w[3:]))
    A = ca.diag(M) @ Jl  # 002 eq. (21)-(22): A = M_3 J_n

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, AdmittanceTask)
        out[0:6] = t._wrench(m)
        out[6:12], out[12:18], out[18:24] = t.M, t.C, t.u_plus  # a scalar u+ broadcasts

    def store(t: TaskBase, values: np.ndarray) -> None:
        assert isinstance(t, AdmittanceTask)
        t.v, t.s = values[:6].copy(), values[6:].copy()

    return TaskRows(A, b, None, None, p, pack, keep=ca.vertcat(v, s), store=store)
