"""The pinv recursion (000 eq. (6)-(7)) compiled with numba, on a one-sided Jacobi SVD.

For the small levels of these controllers (3 to 10 rows, 7 to 60 columns) LAPACK's SVD spends
most of its time in call overhead and workspace queries; a one-sided (Hestenes) Jacobi on the
rows of ``A_i N_{i-1}`` is exact to rounding (it orthogonalises the rows by plane rotations:
``R M = W``, singular values = row norms of ``W``, ``V^T`` = normalised rows, ``U = R^T``) and
needs no workspace. The rank decision is the one of :mod:`stc.rank` (relative ``rtol`` and
the noise floor), so the numpy path and this kernel drop the same directions.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: a pair of rows counts as orthogonal below this cosine (1e-15: rounding level)
# Reassociation and FMA contraction let LLVM vectorise the dot products (measured: 1.6x at
# n = 60, ~5 % on the 000 shape; answers within 1.3e-13 of the strict-IEEE build). No
# finite-math flags: a NaN must still come out as NaN.
FASTMATH = {"reassoc", "contract"}
ORTHO_TOL = 1e-15
MAX_SWEEPS = 60
#: a level whose largest entry lies outside [2^-100, 2^100] is worked on scaled by a power of two
#: (:func:`level_scale`): the squares and products of the rotations over- or underflow far
#: before the entries do (1e78 entries made ``sqrt(a * b)`` infinite and every row pair look
#: orthogonal; 1e154 made every square infinite, rank 0 and ``x = 0``)
SAFE_LO, SAFE_HI = 2.0**-100, 2.0**100


@njit(cache=True)
def unit_scale(v):  # pragma: no cover - compiled
    """The power of two ``c`` with ``c |v|`` in ``[0.5, 1)``; ``1.0`` for 0, NaN or Inf. Scaling
    by it is exact: it changes the exponent only."""
    v = abs(v)
    if not (v > 0.0 and np.isfinite(v)):
        return 1.0
    return math.ldexp(1.0, -math.frexp(v)[1])


@njit(cache=True)
def level_scale(A):  # pragma: no cover - compiled
    """``1.0`` for a level whose largest entry is in ``[SAFE_LO, SAFE_HI]`` (or zero, or not
    finite), else the power of two that brings it into ``[0.5, 1)``.

    A power of two changes no digit of any product or sum, and the recursion does not depend on
    a level's scale (000 eq. (6)-(7) with ``c A_i, c b_i``: ``(c M)^+ c e = M^+ e``, and the
    rank rule is relative), so a scaled level gives the unscaled answer exactly; a level in the
    safe range is left as it is, bit for bit.
    """
    amax = 0.0
    for a in range(A.shape[0]):
        for q in range(A.shape[1]):
            v = abs(A[a, q])
            if v > amax:
                amax = v
    if SAFE_LO <= amax <= SAFE_HI:
        return 1.0
    return unit_scale(amax)


@njit(cache=True, fastmath=FASTMATH)
def _jacobi_rows(M, R, W, d):  # pragma: no cover - compiled
    """Rotate the rows of ``M`` into ``W = R M`` with mutually orthogonal rows.

    ``d`` holds the squared row norms, refreshed from ``W`` every sweep and updated in closed
    form after each rotation (``a' = a - t c``, ``b' = b + t c``), so a pair costs one dot product.
    """
    m, n = M.shape
    W[:, :] = M
    R[:, :] = 0.0
    for i in range(m):
        R[i, i] = 1.0
    for _ in range(MAX_SWEEPS):
        d_max = 0.0
        for i in range(m):
            acc = 0.0
            for k in range(n):
                acc += W[i, k] * W[i, k]
            d[i] = acc
            d_max = max(d_max, acc)
        # rows below 1e-15 of the largest are rounding noise (far under the noise floor of the
        # rank decision): rotating them against each other never converges and changes nothing
        tiny = 1e-30 * d_max
        rotated = False
        for i in range(m - 1):
            for j in range(i + 1, m):
                c = 0.0
                for k in range(n):
                    c += W[i, k] * W[j, k]
                a = d[i]
                b = d[j]
                if a <= tiny or b <= tiny or c == 0.0 or abs(c) <= ORTHO_TOL * np.sqrt(a * b):
                    continue
                rotated = True
                zeta = (b - a) / (2.0 * c)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                d[i] = a - t * c
                d[j] = b + t * c
                for k in range(n):
                    wi = W[i, k]
                    wj = W[j, k]
                    W[i, k] = cs * wi - sn * wj
                    W[j, k] = sn * wi + cs * wj
                for k in range(m):
                    ri = R[i, k]
                    rj = R[j, k]
                    R[i, k] = cs * ri - sn * rj
                    R[j, k] = sn * ri + cs * rj
        if not rotated:
            return True
    return False


#: :func:`pinv_recursion_into` outcomes
OK, NOT_CONVERGED, NOT_FINITE = 0, 1, 2


def workspace_size(n: int, m_max: int) -> int:
    """Length of the flat float work array :func:`pinv_recursion_into` needs."""
    return n * n + 2 * m_max * n + m_max * m_max + 3 * m_max + 2 * n


@njit(cache=True, fastmath=FASTMATH)
def pinv_recursion(A, b, offsets, rtol, noise_floor, damping):  # pragma: no cover - compiled
    """000 eq. (6)-(7) on the stacked rows ``A`` (levels between ``offsets``), allocating.

    Returns ``(x, ranks, residuals, converged)``; see :func:`pinv_recursion_into`.
    """
    m, n = A.shape
    L = offsets.shape[0] - 1
    m_max = 0
    for i in range(L):
        m_max = max(m_max, offsets[i + 1] - offsets[i])
    work = np.empty(n * n + 2 * m_max * n + m_max * m_max + 3 * m_max + 2 * n)
    x = np.empty(n)
    ranks = np.empty(L, np.int64)
    res = np.empty(L)
    code = pinv_recursion_into(A, b, offsets, rtol, noise_floor, damping, work, x, ranks, res)
    return x, ranks, res, code != NOT_CONVERGED


@njit(cache=True, fastmath=FASTMATH)
def _one_direction(A, b, cs, x, N, z, rtol, noise_floor, damping):  # pragma: no cover - compiled
    """A level when the levels above left one direction free (``N = z z^T``); its rank (0, 1).

    ``z`` is read off ``N``: its column of largest diagonal, normalised. The step is 000 eq.
    (6) with ``(A_i N)^+ = z (A_i z)^T / ||A_i z||^2``; the rank decision is the SVD path's
    (the one singular value ``||A_i z||`` is kept if above the noise floor: ``rtol`` cannot
    drop the largest singular value). ``cs``: the level's :func:`level_scale`, applied to its
    rows and to ``damping`` (which is in the rows' units).
    """
    mi, n = A.shape
    j = 0
    for p in range(1, n):
        if N[p, p] > N[j, j]:
            j = p
    if N[j, j] <= 0.0:
        return 0
    inv_root = 1.0 / np.sqrt(N[j, j])
    for p in range(n):
        z[p] = N[p, j] * inv_root
    scale = 0.0
    s2 = 0.0
    c = 0.0
    for a in range(mi):
        acc = 0.0
        err = b[a] * cs
        for q in range(n):
            aq = A[a, q] * cs
            scale += aq * aq
            acc += aq * z[q]
            err -= aq * x[q]
        s2 += acc * acc
        c += acc * err  # (A_i z) . (b_i - A_i x_{i-1})
    s = np.sqrt(s2)
    if s <= 0.0 or s <= max(rtol * s, noise_floor * np.sqrt(scale)):  # 000 section 7 + floor
        return 0
    dmp = damping * cs
    inv = s / (s * s + dmp * dmp) if damping > 0.0 else 1.0 / s
    for q in range(n):
        x[q] += z[q] * (c / s) * inv  # 000 eq. (6): x += z u^T e / s, u = A_i z / s
    return 1


@njit(cache=True, fastmath=FASTMATH)
def _decompose(A, b, cs, x, N, identity, M, W, R, e, s, d, rtol, noise_floor):  # pragma: no cover
    """The level's rank decision: ``M = A_i N_{i-1}``, ``e = b_i - A_i x_{i-1}``, rows rotated
    (``R M = W``), singular values ``s`` (row norms of ``W``); returns ``(threshold,
    converged)``, the threshold ``-1`` when every singular value is 0.

    Kept: ``s > max(rtol s_max, noise_floor ||A_i||)`` (000 section 7 + the noise floor of
    stc.rank). The cascade's level kernel calls this too, so that both resolvers take
    their rank decisions in the same loops. ``identity``: ``N = I`` exactly (no product). ``d``
    is the rotations' scratch (it may be ``s``). ``cs``: the level's :func:`level_scale`; ``M``,
    ``e``, ``W``, ``s`` and the threshold are those of the rows ``cs A_i, cs b_i``.
    """
    mi, n = A.shape
    scale = 0.0
    for a in range(mi):  # M = A_i N_{i-1}, e = b_i - A_i x_{i-1}
        acc_e = b[a] * cs
        for q in range(n):
            aq = A[a, q] * cs
            scale += aq * aq
            acc_e -= aq * x[q]
        e[a] = acc_e
        if identity:
            for q in range(n):
                M[a, q] = A[a, q] * cs
            continue
        for q in range(n):
            acc = 0.0
            for p in range(n):
                acc += (A[a, p] * cs) * N[p, q]
            M[a, q] = acc
    converged = _jacobi_rows(M, R, W, d)
    s_max = 0.0
    for k in range(mi):
        acc = 0.0
        for q in range(n):
            acc += W[k, q] * W[k, q]
        s[k] = np.sqrt(acc)
        s_max = max(s_max, s[k])
    if s_max <= 0.0:
        return -1.0, converged
    return max(rtol * s_max, noise_floor * np.sqrt(scale)), converged  # 000 section 7 + floor


@njit(cache=True, fastmath=FASTMATH)
def _level(A, b, x, work, identity, free, rtol, noise_floor, damping):  # pragma: no cover
    """One level of 000 eq. (6)-(7) on its rows ``A, b``: ``x`` and ``N`` (in ``work``) updated
    in place; returns ``(rank, converged)``.

    Exact shortcuts: the first level with rows sees ``N = I`` (``identity``: no product); a
    level that finds no free space left (``free == 0``) has rank 0 without an SVD (its ``A N``
    is rounding noise, which the noise floor would drop anyway); with one free direction left,
    :func:`_one_direction`.
    """
    mi, n = A.shape
    if mi == 0 or free == 0:
        return 0, True
    N, M, W, R, e, s, dnorm, v, Nv = _views(work, n, mi)
    cs = level_scale(A)  # 1.0 unless the level's entries would over- or underflow
    if free == 1 and not identity:
        # one free direction z: N = z z^T and A_i N = (A_i z) z^T, whose only singular
        # value is ||A_i z||; no SVD of an m x n matrix for what a 7-DOF arm's self-motion is
        return _one_direction(A, b, cs, x, N, v, rtol, noise_floor, damping), True
    thr, converged = _decompose(A, b, cs, x, N, identity, M, W, R, e, s, dnorm, rtol, noise_floor)
    dmp = damping * cs  # the step's damping is in the units of the (scaled) rows
    if thr < 0.0:
        return 0, converged
    r = 0
    for k in range(mi):
        if s[k] <= thr:
            continue
        r += 1
        c = 0.0
        for a in range(mi):
            c += R[k, a] * e[a]
        inv = s[k] / (s[k] * s[k] + dmp * dmp) if damping > 0.0 else 1.0 / s[k]
        for q in range(n):
            v[q] = W[k, q] / s[k]
            x[q] += v[q] * (c * inv)  # 000 eq. (6), one retained direction at a time
        for p in range(n):
            acc = 0.0
            for q in range(n):
                acc += N[p, q] * v[q]
            Nv[p] = acc
        for p in range(n):  # 000 eq. (7): N (I - v v^T), undamped
            for q in range(n):
                N[p, q] -= Nv[p] * v[q]
    return r, converged


@njit(cache=True)
def _views(work, n, mi):  # pragma: no cover - compiled
    """``N`` (n x n, first: it persists across levels) and the level's scratch, in ``work``."""
    o = n * n
    N = work[:o].reshape((n, n))
    M = work[o : o + mi * n].reshape((mi, n))
    W = work[o + mi * n : o + 2 * mi * n].reshape((mi, n))
    o += 2 * mi * n
    R = work[o : o + mi * mi].reshape((mi, mi))
    o += mi * mi
    e = work[o : o + mi]
    s = work[o + mi : o + 2 * mi]
    dnorm = work[o + 2 * mi : o + 3 * mi]
    o += 3 * mi
    return N, M, W, R, e, s, dnorm, work[o : o + n], work[o + n : o + 2 * n]


@njit(cache=True)
def _start(work, x, n):  # pragma: no cover - compiled
    x[:] = 0.0  # 000 eq. (6): x_0 = 0
    N = work[: n * n].reshape((n, n))
    N[:, :] = 0.0  # 000 eq. (7): N_0 = I
    for p in range(n):
        N[p, p] = 1.0


@njit(cache=True)
def _residual(A, b, x):  # pragma: no cover - compiled
    """``||A x - b||``; summed again scaled by its largest entry where the squares would over-
    or underflow (the plain sum, bit for bit, everywhere else)."""
    acc = 0.0
    big = 0.0
    for a in range(A.shape[0]):
        d = -b[a]
        for q in range(A.shape[1]):
            d += A[a, q] * x[q]
        acc += d * d
        big = max(big, abs(d))
    if not (big > 1e150 or 0.0 < big < 1e-150) or not np.isfinite(big):
        return np.sqrt(acc)
    acc = 0.0
    for a in range(A.shape[0]):
        d = -b[a]
        for q in range(A.shape[1]):
            d += A[a, q] * x[q]
        acc += (d / big) * (d / big)
    return big * np.sqrt(acc)


@njit(cache=True)
def _outcome(converged, x):  # pragma: no cover - compiled
    if not converged:
        return NOT_CONVERGED
    for q in range(x.shape[0]):
        if not np.isfinite(x[q]):
            return NOT_FINITE
    return OK


@njit(cache=True, fastmath=FASTMATH)
def pinv_recursion_into(
    A, b, offsets, rtol, noise_floor, damping, work, x, ranks, res
):  # pragma: no cover - compiled
    """000 eq. (6)-(7) on the stacked rows ``A`` (level ``i`` in rows
    ``offsets[i]:offsets[i+1]``) into caller-owned ``x``, ``ranks``, ``res``; returns
    :data:`OK`, :data:`NOT_CONVERGED` (a Jacobi sweep limit) or :data:`NOT_FINITE`.

    Plain loops on one flat work array (:func:`workspace_size`) owned by the caller: at these
    sizes a BLAS call, an allocation or boxing a returned array costs more than the arithmetic.
    """
    n = A.shape[1]
    _start(work, x, n)
    identity, free, converged = True, n, True
    for i in range(offsets.shape[0] - 1):
        Ai, bi = A[offsets[i] : offsets[i + 1]], b[offsets[i] : offsets[i + 1]]
        r, ok = _level(Ai, bi, x, work, identity, free, rtol, noise_floor, damping)
        ranks[i] = r
        free -= r
        identity = identity and r == 0
        converged &= ok
    for i in range(offsets.shape[0] - 1):
        res[i] = _residual(A[offsets[i] : offsets[i + 1]], b[offsets[i] : offsets[i + 1]], x)
    return _outcome(converged, x)


@njit(cache=True, fastmath=FASTMATH)
def pinv_levels_into(
    As, bs, rtol, noise_floor, damping, work, x, ranks, res
):  # pragma: no cover - compiled
    """:func:`pinv_recursion_into` on the levels' own arrays (tuples of C-contiguous ``A_i``,
    ``b_i``): the same loops, without stacking the levels into one matrix first."""
    n = As[0].shape[1]
    _start(work, x, n)
    identity, free, converged = True, n, True
    for i in range(len(As)):
        r, ok = _level(As[i], bs[i], x, work, identity, free, rtol, noise_floor, damping)
        ranks[i] = r
        free -= r
        identity = identity and r == 0
        converged &= ok
    for i in range(len(As)):
        res[i] = _residual(As[i], bs[i], x)
    return _outcome(converged, x)
