"""The pinv answer of the 000 hierarchy in closed form, with a certificate of its rank decisions.

The recursive pseudoinverse (000 eq. (6)-(7)) decides ranks by comparing singular values with
``rtol * s_max``: data-dependent loops that a CasADi graph cannot express. For the 000 shape
they are known in advance. Level 1's rows are tool-frame rows of the geometric Jacobian,
``A1 = -Kc H Jn`` (000 eq. (27)), and every such row is a combination of the rows of the analytic
Jacobian ``J`` of Level 2: ``A1 = K J`` with the closed form (``R`` the tool rotation, ``M`` the
roll-pitch-yaw rate matrix, ``omega = M d(rpy)/dt``)::

    K = [[-Kc_z R[:, 2]^T,  0                          ],
         [ 0,              -diag(Kc_a, Kc_b) (R^T M)[:2]]]

So on an n-DOF arm (n >= 6) with ``J`` of full row rank the pinv takes ranks ``(3, 3, n - 6)``:
Level 2 keeps only the 3 task directions that Level 1 leaves free (its other 3 lie in Level 1's
row space: the ``J N_1`` singular values 4 to 6 are rounding noise), Level 3 gets the self-motion
``null(J)``. The lexicographic answer is then unique and is written in task space, ``y = J x``:

- Level 1 and 2: ``y* = b2 - K^+ (K b2 - b1)``, the point of ``{y : K y = b1}`` nearest ``b2``;
- Level 3: ``x = b3 + J^+ (y* - J b3)``, the point of ``{x : J x = y*}`` nearest ``b3``;

with ``J^+ = J^T S^-1``, ``S = J J^T = L L^T`` (Cholesky). This is the pinv's ``x`` exactly
(not an approximation) whenever the pinv takes those ranks, which :func:`certificate` proves.
"""

from __future__ import annotations

import casadi as ca

from stc.rank import NOISE_FLOOR  # the rank decision of the pinv (000 section 7)

#: the rank tests must pass by this relative margin: covers the rounding of the bounds (~1e-13)
MARGIN = 1e-3
#: J must be at least this well conditioned, lambda_min(J J^T) > S_FLOOR tr(J J^T): it proves the
#: premise "J has full row rank"; certified Levels 1 and 2 imply far more in practice
S_FLOOR = 1e-10


def _fro2(A: ca.SX) -> ca.SX:
    return ca.sumsqr(A)


def cholesky(S: ca.SX) -> ca.SX:
    """Lower ``L`` with ``S = L L^T``, unrolled (a pivot <= 0 gives NaN: the flag fails)."""
    n = S.shape[0]
    L = [[ca.SX(0) for _ in range(n)] for _ in range(n)]
    for j in range(n):
        d = S[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(d)
        for i in range(j + 1, n):
            s = S[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))
            L[i][j] = s / L[j][j]
    return ca.vertcat(*[ca.horzcat(*row) for row in L])


def lower_inverse(L: ca.SX) -> ca.SX:
    """``L^-1`` of a lower-triangular ``L`` by forward substitution, unrolled."""
    n = L.shape[0]
    X = [[ca.SX(0) for _ in range(n)] for _ in range(n)]
    for j in range(n):
        X[j][j] = 1 / L[j, j]
        for i in range(j + 1, n):
            s = sum((L[i, k] * X[k][j] for k in range(j, i)), ca.SX(0))
            X[i][j] = -s / L[i, i]
    return ca.vertcat(*[ca.horzcat(*row) for row in X])


def inverse3(G: ca.SX) -> ca.SX:
    """Inverse of a 3x3 matrix by its adjugate (cheap and exact to rounding at this size)."""
    c = [[G[(i + 1) % 3, (j + 1) % 3] * G[(i + 2) % 3, (j + 2) % 3]
          - G[(i + 1) % 3, (j + 2) % 3] * G[(i + 2) % 3, (j + 1) % 3] for j in range(3)]
         for i in range(3)]  # fmt: skip
    det = G[0, 0] * c[0][0] + G[0, 1] * c[0][1] + G[0, 2] * c[0][2]
    return ca.vertcat(*[ca.horzcat(*[c[j][i] / det for j in range(3)]) for i in range(3)])


def ratio_bound(G: ca.SX, Ginv: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Proven bounds of an SPD ``G``: ``(lambda_min lower bound, lambda_min / lambda_max lower
    bound)``, from ``lambda_max <= ||G||_F`` and ``1 / lambda_min <= ||G^-1||_F``."""
    inv_norm = ca.sqrt(_fro2(Ginv))
    return 1 / inv_norm, 1 / (ca.sqrt(_fro2(G)) * inv_norm)


def task_space_factors(R: ca.SX, rpy: ca.SX, Kc) -> tuple[ca.SX, ca.SX, ca.SX]:
    """``K`` (3x6) with ``A1 = K J``, ``K^+ = K^T (K K^T)^-1`` and ``Y`` (6x3), an orthonormal
    basis of ``null(K)``: the task directions Level 1 leaves to Level 2 (all closed form)."""
    cr, sr, cp, sp = ca.cos(rpy[0]), ca.sin(rpy[0]), ca.cos(rpy[1]), ca.sin(rpy[1])
    M = ca.vertcat(ca.horzcat(1, 0, sp), ca.horzcat(0, cr, -sr * cp), ca.horzcat(0, sr, cr * cp))
    B = ca.mtimes(R[:, :2].T, M)  # tool-frame x, y angular rates from the rpy rates
    k0 = -Kc[0] * R[:, 2].T  # tool-frame z velocity, 000 eq. (26) row z
    Ka = ca.vertcat(-Kc[1] * B[0, :], -Kc[2] * B[1, :])  # rows alpha, beta
    z3 = ca.SX.zeros(1, 3)
    K = ca.vertcat(ca.horzcat(k0, z3), ca.horzcat(ca.SX.zeros(2, 3), Ka))
    # K K^T is block diagonal (1 + 2x2), so K^+ is too
    Kp_lin = k0.T / ca.sumsqr(k0)
    Ga = ca.mtimes(Ka, Ka.T)
    det = Ga[0, 0] * Ga[1, 1] - Ga[0, 1] * Ga[1, 0]
    Ga_inv = ca.vertcat(ca.horzcat(Ga[1, 1], -Ga[0, 1]), ca.horzcat(-Ga[1, 0], Ga[0, 0])) / det
    Kp = ca.vertcat(
        ca.horzcat(Kp_lin, ca.SX.zeros(3, 2)),
        ca.horzcat(ca.SX.zeros(3, 1), ca.mtimes(Ka.T, Ga_inv)),
    )
    c = ca.cross(B[0, :].T, B[1, :].T)  # the one angular rate direction Level 1 leaves free
    Y = ca.vertcat(
        ca.horzcat(R[:, 0], R[:, 1], ca.SX.zeros(3, 1)),
        ca.horzcat(ca.SX.zeros(3, 2), c / ca.norm_2(c)),
    )
    return K, Kp, Y


def solve_000(A1, b1, J, b2, b3, K, Kp, Y, rtol: float) -> tuple[ca.SX, ca.SX]:
    """``(x, valid)``: the pinv answer (module docstring) and :func:`certificate`."""
    S = ca.mtimes(J, J.T)
    Linv = lower_inverse(cholesky(S))
    y = b2 - ca.mtimes(Kp, ca.mtimes(K, b2) - b1)  # Levels 1-2, 000 eq. (6) with N_1
    r = y - ca.mtimes(J, b3)
    x = b3 + ca.mtimes(J.T, ca.mtimes(Linv.T, ca.mtimes(Linv, r)))  # Level 3, 000 eq. (6)-(7)
    valid = certificate(A1, J, S, Linv, Y, rtol)
    valid = ca.logic_and(valid, ca.sum1(ca.fabs(x)) < ca.inf)  # NaN < inf is false
    return x, valid


def certificate(A1, J, S, Linv, Y, rtol: float) -> ca.SX:
    """1 only if the pinv with ``rtol`` (and the noise floor) takes ranks ``(3, 3, n - 6)``.

    - Level 1 keeps 3: ``s_3 / s_1 > rtol`` and ``s_3 > NOISE_FLOOR ||A1||_F``, from the Gram
      ``G1 = A1 A1^T``.
    - Level 2 keeps 3: the same for the non-zero singular values of ``J N_1``. They are those of
      ``J`` restricted to ``null(A1) ∩ null(J)^perp``, whose inverse is ``J^+`` restricted to
      ``null(K)``: ``G2^-1 = Y^T S^-1 Y = (L^-1 Y)^T (L^-1 Y)``. Its other singular values are
      rounding noise (``A1 = K J`` exactly), about 1e-16 ||J||, far under either threshold.
    - Level 3 keeps ``n - 6``: ``N_2`` is the projector on ``null(J)``, singular values 1 (kept:
      rtol < 1) and rounding noise.
    - ``J`` has full row rank (the premise of ``A1 = K J`` giving those ranks).
    Each eigenvalue test uses proven bounds (:func:`ratio_bound`), passed by :data:`MARGIN`.
    """
    tau2 = rtol * rtol * (1 + MARGIN)
    floor2 = NOISE_FLOOR * NOISE_FLOOR * (1 + MARGIN)
    G1 = ca.mtimes(A1, A1.T)
    lmin1, ratio1 = ratio_bound(G1, inverse3(G1))
    W = ca.mtimes(Linv, Y)
    G2inv = ca.mtimes(W.T, W)
    lmin2, ratio2 = ratio_bound(inverse3(G2inv), G2inv)
    tests = [
        ratio1 > tau2,  # 000 section 7: s_min > rtol s_max on Level 1
        lmin1 > floor2 * _fro2(A1),  # stc.rank.threshold: the noise floor
        ratio2 > tau2,  # the same on Level 2
        lmin2 > floor2 * _fro2(J),
        1 / _fro2(Linv) > S_FLOOR * ca.trace(S),  # lambda_min(S) >= 1 / tr(S^-1)
    ]
    valid = tests[0]
    for t in tests[1:]:
        valid = ca.logic_and(valid, t)
    return valid
