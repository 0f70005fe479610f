"""Constraint functions and their gradients, for the sliding-mode rows of a hierarchy: the pure
maths of 002's Level 1 and of 003's canvas planes, used by the tasks of :mod:`stc.tasks` and by
the papers' controllers (moved here from ``stc.papers``, unchanged, so that both compute the same
numbers bit for bit).

Each function returns a :class:`ConstraintRow`: the value of the modified constraint ``phi``
(``phi <= 0`` is the allowed side), the row ``L_g phi`` that multiplies the commanded joint
acceleration (the state is ``x = [q; qd]`` and ``u = qdd_c``, 002 eq. (16), so ``L_g phi`` is
``d phi / d qd``), and the underlying signal and its rate for the log. The rows go to
:func:`stc.smc.inequality_smc_task`, which multiplies them by ``pos(phi)`` (002 eq. (9), (17)).

Both 002 constraints of Level 1 are here:

- the approach constraint (002 eq. (10)-(11)): ``phi_d = eps_d - d - K_d1 d_dot`` with
  ``d_dot = -n^T J_v qd``, so ``L_g phi_d = K_d1 n^T J_v`` (eq. (18));
- the superellipse boundary (002 eq. (12)-(15)): ``phi_b = sigma_b + K_b1 sigma_b_dot`` with
  ``sigma_b_dot = C^T R_w^T J_v qd``, so ``L_g phi_b = K_b1 C^T R_w^T J_v`` (eq. (18)).

and 003's four canvas planes (003 eq. (32)-(35)): :func:`pc_sigma` and their constant
gradients :data:`PC_GRAD`.

Both 002 constraints treat the workpiece as still over a tick (002 section 3.2: it moves much
more slowly than the robot), so its own velocity is not part of ``d_dot`` or ``sigma_b_dot``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stc.errors import InputValueError
from stc.validate import as_finite, plain


@dataclass(frozen=True)
class ConstraintRow:
    """One modified inequality constraint ``phi <= 0`` at the present state.

    Attributes:
        phi: the modified constraint function (units of ``value``).
        Lg_phi: ``(n,)`` row multiplying ``qdd_c`` (``d phi / d qd``).
        value: the plain constraint signal (``eps_d - d`` or ``sigma_b``).
        rate: its time derivative from the robot's velocity (``-d_dot`` or ``sigma_b_dot``).
    """

    phi: float
    Lg_phi: np.ndarray
    value: float
    rate: float


def approach_constraint(
    d: float, n: np.ndarray, Jv: np.ndarray, qd: np.ndarray, eps_d: float, K_d1: float
) -> ConstraintRow:
    """002 eq. (10)-(11), (18): limit the approach speed to the surface.

    Args:
        d: distance from the tool tip to the nearest workpiece point, m.
        n: unit vector from the tool tip towards that point, world frame.
        Jv: ``(3, n)`` linear Jacobian of the tool tip, world frame.
        qd: joint velocities.
        eps_d: security margin, m.
        K_d1: s; the allowed approach speed is ``(d - eps_d) / K_d1``.

    Returns:
        ``phi`` in m; ``value = eps_d - d``; ``rate = -d_dot``.
    """
    n = as_finite("approach.n", n, shape=(3,))
    nJ = n @ Jv
    d_dot = -float(nJ @ qd)  # 002 eq. (11)
    phi = eps_d - d - K_d1 * d_dot  # 002 eq. (10)
    return ConstraintRow(phi, K_d1 * nJ, eps_d - d, -d_dot)  # 002 eq. (18), first row


def superellipse(p_w: np.ndarray, center, axes, m: float) -> tuple[float, np.ndarray]:
    """002 eq. (13) and (15): ``sigma_b`` and its gradient ``C`` in the workpiece frame.

    Args:
        p_w: tool position in the workpiece frame, m.
        center: superellipse centre ``p_c`` in the workpiece frame, m.
        axes: ``(W, H, M)``, the semi-axes along workpiece x, y, z, m (``sigma_b = 0`` at
            ``x_w - x_c = W`` on the x axis).
        m: exponent (> 1; 002: 4), the rounding of the prism's corners.

    Returns:
        ``(sigma_b, C)``: negative inside the allowed region, 0 on its boundary.
    """
    r = (np.asarray(p_w, dtype=float) - np.asarray(center, dtype=float)) / np.asarray(axes)
    a = np.abs(r)
    sigma = -1.0 + float(np.sum(a**m))  # 002 eq. (13)
    C = m * np.sign(r) * a ** (m - 1.0) / np.asarray(axes)  # 002 eq. (15)
    return sigma, C


def boundary_constraint(
    p: np.ndarray,
    R_w: np.ndarray,
    o_w: np.ndarray,
    center,
    axes,
    m: float,
    Jv: np.ndarray,
    qd: np.ndarray,
    K_b1: float,
) -> ConstraintRow:
    """002 eq. (12)-(15), (18): keep the tool inside a superellipse fixed to the workpiece.

    Args:
        p: tool-tip position, world frame.
        R_w, o_w: workpiece orientation and origin in the world (the registered pose).
        center, axes, m: the superellipse (see :func:`superellipse`).
        Jv: ``(3, n)`` linear Jacobian of the tool tip, world frame.
        qd: joint velocities.
        K_b1: s; limits the approach speed to the boundary, like ``K_d1``.

    Returns:
        ``phi`` (dimensionless); ``value = sigma_b``; ``rate = sigma_b_dot``.
    """
    if not (m > 1.0 and math.isfinite(m)):
        raise InputValueError(f"boundary: exponent m must be a finite number > 1, got {plain(m)}")
    p_w = R_w.T @ (np.asarray(p, dtype=float) - o_w)
    sigma, C = superellipse(p_w, center, axes, m)
    row = C @ R_w.T @ Jv
    sigma_dot = float(row @ qd)  # 002 eq. (14)
    phi = sigma + K_b1 * sigma_dot  # 002 eq. (12)
    return ConstraintRow(phi, K_b1 * row, sigma, sigma_dot)  # 002 eq. (18), second row


def pc_sigma(p: np.ndarray, y_a: float, y_b: float, z_c: float, z_d: float) -> np.ndarray:
    """003 eq. (32)-(35) at the point ``p``."""
    return np.array([p[1] - y_a, -(p[1] - y_b), p[2] - z_c, -(p[2] - z_d)])


#: gradients of 003 eq. (32)-(35), rows a, b, c, d (constant: planes)
PC_GRAD = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])


def superellipse_hessian(p_w: np.ndarray, center, axes, m: float) -> np.ndarray:
    """The diagonal of the Hessian of 002 eq. (13) in the workpiece frame,
    ``m (m - 1) |r_i|^(m - 2) / a_i^2`` (``r = (p_w - p_c) / a``); finite for ``m >= 2``. The
    curvature term of ``sigma_b_ddot = v_w^T Hess v_w + C^T a_w`` (eq. (14) differentiated)."""
    r = (np.asarray(p_w, dtype=float) - np.asarray(center, dtype=float)) / np.asarray(axes)
    return m * (m - 1.0) * np.abs(r) ** (m - 2.0) / np.asarray(axes) ** 2
