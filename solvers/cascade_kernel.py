"""The cascade's per-level data, compiled: the rank decision and the level's equality QP.

For level ``i`` with rows ``A_i, b_i`` and the projector ``N_{i-1}`` onto the space the levels
above leave free (000 eq. (7)), :func:`_level` forms ``M = A_i N_{i-1}`` and rotates its rows by
the one-sided Jacobi of :mod:`solvers.pinv_kernel` (``R M = W``, rows of ``W`` orthogonal;
``s`` = row norms, ``V^T`` = normalised rows, ``U = R^T``). It keeps the directions with
``s > max(rtol s_max, NOISE_FLOOR ||A_i||)``, the rule of :func:`stc.rank.threshold`, on
the very matrices the compiled pinv recursion builds (it calls pinv's own
:func:`solvers.pinv_kernel._decompose`), so that both resolvers take the same rank decisions (one
exception: when a single free direction is left, pinv takes its one singular value
``||A_i z||`` without rotations, :func:`solvers.pinv_kernel._one_direction`; the decision -- keep
it above the noise floor -- can then differ only within rounding of that floor). The level's
QP data is then

    C = U_r^T A_i N_{i-1} = W_r,      d = U_r^T (b_i - A_i x_{i-1}) = R_r e

and ``N_i = N_{i-1} (I - v v^T)`` for each kept ``v = W_k / s_k`` (000 eq. (7)), in place.
``C`` and ``d`` are then equilibrated (:func:`_equilibrate`: one power-of-two factor for the
level's rows, one for its variable), so that every backend sees a QP of order 1 whatever the
level's magnitude; the lift multiplies the answer back.

One compiled call per level (:func:`step`) also takes the previous level's QP answer: it measures
it with :func:`solvers.qp.kkt.kkt_equality` (``base.check``'s metric; the verdict stays with
``base.judge``) and lifts it, ``x_new = x + N_{i-1} dx``, before building the level from
``x_new``; :func:`finish` does the same for the last answer and computes the residuals. If the
verdict rejects the answer, ``x`` was not touched. Plain loops on preallocated arrays: at these
sizes a BLAS call, an allocation or one more crossing into compiled code costs more than the
arithmetic.

Work arrays, packed to keep the calls cheap (numba's dispatch is paid per argument):
``mats[0] = N``, ``mats[1] = N_{i-1}``, ``mats[2] = M``, ``mats[3] = W`` (the leading rows of
``(K, n)`` slabs, ``K = max(n, rows of the largest level)``: ``mats[j, :m]`` is C-contiguous, so
the long inner loops vectorise), ``R`` its own ``(K, K)`` array, ``vecs[0]`` the singular values,
``vecs[1] = e``, ``vecs[2] = v``; ``A_all``, ``b_all`` all levels stacked.
"""

from __future__ import annotations

import numpy as np
from numba import njit

import solvers.pinv_kernel as pinv_kernel
from solvers.numba_deps import track
from solvers.pinv_kernel import FASTMATH, _decompose, _residual, level_scale, unit_scale
from solvers.qp import kkt
from solvers.qp.kkt import kkt_equality


@njit(cache=True, fastmath=FASTMATH)
def _level(A, b, lo, fresh, x, mats, R, vecs, C, d, A_all, b_all, rtol, nf):  # pragma: no cover
    """Level rows ``A, b``: fill ``C[:r], d[:r]`` and shrink ``N``; ``(r, converged, alpha)``.

    The QP rows are equilibrated (:func:`_equilibrate`): the level's QP is posed in ``u`` with
    ``dx = alpha u``. The rows are also copied to ``A_all[lo:], b_all[lo:]`` (for the
    residuals). ``fresh``: no
    level above kept a direction, so ``x = 0`` and ``N = I`` (000 eq. (6)-(7)) and ``M = A``
    (pinv's exact shortcut). ``nf`` is the noise floor.
    """
    mi, n = A.shape
    N = mats[0, :n]
    if fresh:
        x[:] = 0.0
        N[:, :] = 0.0
        for p in range(n):
            N[p, p] = 1.0
    A_all[lo : lo + mi] = A
    b_all[lo : lo + mi] = b
    if mi == 0:
        return 0, True, 1.0
    M = mats[2, :mi]
    W = mats[3, :mi]
    R = R[:mi, :mi]
    s = vecs[0, :mi]
    e = vecs[1, :mi]
    # pinv's own loops for the rank decision (its rotations' scratch is s, overwritten after)
    cs = level_scale(A)  # 1.0 unless the squares of the rotations would over- or underflow
    thr, converged = _decompose(A, b, cs, x, N, fresh, M, W, R, e, s, s, rtol, nf)
    if thr < 0.0:
        return 0, converged, 1.0
    mats[1, :n] = N  # N_{i-1}, for the lift of this level's answer
    Nv = M[0]  # M is spent: its first row holds N v
    v = vecs[2, :n]
    r = 0
    for k in range(mi):
        if s[k] <= thr:
            continue
        c = 0.0
        for a in range(mi):
            c += R[k, a] * e[a]
        d[r] = c  # U_r^T (b_i - A_i x_{i-1})
        for q in range(n):
            C[r, q] = W[k, q]  # U_r^T A_i N_{i-1} = S_r V_r^T
            v[q] = W[k, q] / s[k]
        r += 1
        for p in range(n):  # 000 eq. (7): N (I - v v^T), undamped, as pinv_recursion
            acc = 0.0
            for q in range(n):
                acc += N[p, q] * v[q]
            Nv[p] = acc
        for p in range(n):
            for q in range(n):
                N[p, q] -= Nv[p] * v[q]
    return r, converged, _equilibrate(C, d, s, thr, r)


@njit(cache=True)
def _equilibrate(C, d, s, thr, r):  # pragma: no cover - compiled
    """Scale the level's QP ``C dx = d`` (rank ``r``) to unit size; returns ``alpha``.

    A backend's tolerances are absolute: a level of magnitude 1e-8 beside one of magnitude 1
    fails, or is "solved" with any small ``dx`` meeting ``|C dx - d| <= tol``. The rows are
    divided by one factor (their largest norm ``s_max``: one factor for the whole level, so the
    optimal set is unchanged) and the variable by ``alpha ~ |d| / s_max`` (``dx = alpha u``; the
    minimum-norm point scales with it): the backend sees ``C`` and ``d`` of order 1 whatever the
    level's scale, and :func:`solvers.qp.base.check`'s residuals become relative to it. Both
    factors are powers of two, so the scaled QP is the same problem to the last bit.
    """
    s_max = 0.0
    for k in range(s.shape[0]):
        if s[k] > thr and s[k] > s_max:
            s_max = s[k]
    if r == 0:
        return 1.0
    row = unit_scale(s_max)
    d_max = 0.0
    for k in range(r):
        d_max = max(d_max, abs(d[k] * row))
    var = unit_scale(d_max)  # d = 0: the answer is dx = 0 at any scale
    for k in range(r):
        for q in range(C.shape[1]):
            C[k, q] *= row
        d[k] *= row * var
    return 1.0 / var


@njit(cache=True)
def unit_rows(C, d, r, alpha):  # pragma: no cover - compiled
    """Rescale an equilibrated level QP (:func:`_equilibrate`) row by row: each of the ``r``
    rows of ``C dx = d`` by the power of two that brings its norm to ``[0.5, 1)``, then the
    variable again (``|d| < 1``); returns the new ``alpha``.

    One factor per level keeps the rows' ratios, the condition of ``C`` (its rows are
    orthogonal, ``W_r = S_r V_r^T``): ``s_max / s_min``, at most ``1 / rtol`` when ``rtol``
    truncates. At ``rtol = 0`` (the working sets of inequality rows, nearly dependent rows
    inverted as they are) it reaches 1e4-1e5, and the rows below 1e-4 of the largest fall under
    the backends' absolute infeasibility tests (OSQP's and ProxQP's ``eps_prim_inf`` 1e-4, PIQP's
    own): a feasible QP is called primal infeasible. Each row of an equality constraint may be
    scaled by its own factor (the feasible set, the objective and the minimum-norm point are
    kept): ``C`` becomes ``V_r^T`` up to powers of two, condition < 2, and the backend's
    residual on each row measures ``dx`` along that row's direction to its tolerance.
    """
    d_max = 0.0
    for k in range(r):
        nrm = 0.0
        for q in range(C.shape[1]):
            nrm += C[k, q] * C[k, q]
        c = unit_scale(np.sqrt(nrm))
        for q in range(C.shape[1]):
            C[k, q] *= c
        d[k] *= c
        d_max = max(d_max, abs(d[k]))
    var = unit_scale(d_max)
    for k in range(r):
        d[k] *= var
    return alpha / var


@njit(cache=True)
def _measure_and_lift(x, x_new, mats, P, q, C, d, u, y, with_dual, alpha):  # pragma: no cover
    """``(finite, eq, dual)`` of the answer ``u`` of ``min 1/2 u^T P u + q^T u, C u = d`` (the
    level's equilibrated QP), and ``x_new = x + N_{i-1} alpha u`` (the level's step ``dx =
    alpha u`` mapped into the space left free above)."""
    # the caller has checked the shapes (cascade_projector._answer): the loops index unchecked
    _, finite, eq, dual = kkt_equality(P, q, C, d, u, y, with_dual)
    n = x.shape[0]
    for p in range(n):
        acc = 0.0
        for k in range(n):
            acc += mats[1, p, k] * u[k]
        x_new[p] = x[p] + alpha * acc
    return finite, eq, dual


@njit(cache=True)
def step(
    A, b, lo, fresh, x, xn, mats, R, vecs, C, d, A_all, b_all, rtol, nf, P, q, Cp, dp, dx, y, wd, a
):  # pragma: no cover - compiled
    """Measure and lift the pending answer ``dx`` (its QP is ``P, q, Cp, dp``, its variable scale
    ``a``; none if ``dx`` is empty; ``wd``: with multipliers ``y``), then build the level
    ``A, b`` (rows ``lo:`` of the stacked levels) from the lifted ``x``, in ``xn``
    (:func:`_level`).

    Returns ``(r, converged, alpha_new, finite, eq, dual)``; ``alpha_new`` is the new level's
    variable scale, the last three describe the pending answer (``True, 0, NaN`` without one).
    """
    finite, eq, dual = True, 0.0, np.nan
    xs = x
    if dx.shape[0]:
        finite, eq, dual = _measure_and_lift(x, xn, mats, P, q, Cp, dp, dx, y, wd, a)
        xs = xn
    r, converged, a = _level(A, b, lo, fresh, xs, mats, R, vecs, C, d, A_all, b_all, rtol, nf)
    return r, converged, a, finite, eq, dual


@njit(cache=True)
def finish(A, b, offsets, x, x_new, mats, P, q, Cp, dp, dx, y, wd, alpha):  # pragma: no cover
    """Measure and lift the pending answer as :func:`step` does; then ``||A_i x - b_i||`` of
    every level (rows between ``offsets``). Returns ``(x, residuals, finite, eq, dual)`` with
    ``x`` a fresh array."""
    finite, eq, dual = True, 0.0, np.nan
    xs = x
    if dx.shape[0]:
        finite, eq, dual = _measure_and_lift(x, x_new, mats, P, q, Cp, dp, dx, y, wd, alpha)
        xs = x_new
    L = offsets.shape[0] - 1
    res = np.zeros(L)
    for i in range(L):
        res[i] = _residual(A[offsets[i] : offsets[i + 1]], b[offsets[i] : offsets[i + 1]], xs)
    return xs.copy(), res, finite, eq, dual


# pinv's rotations and check's metric are compiled into these: recompile when they change
track((_level, _equilibrate, unit_rows, _measure_and_lift, step, finish), pinv_kernel, kkt)
