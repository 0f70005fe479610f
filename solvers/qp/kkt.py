"""The KKT accuracy of an equality-only QP answer, compiled: :func:`base.accuracy_of`'s metric.

For ``min 1/2 x^T P x + q^T x  s.t.  A x = b`` (no ``G`` rows) and multipliers ``y``,

    eq   = max |A x - b| / (1 + max(|A x|, |b|))
    dual = max |P x + q + A^T y| / (1 + max(|P x|, |q|, |A^T y|))

(max norms), exactly as :func:`solvers.qp.base.accuracy_of` computes them with numpy, in one
call instead of about a dozen numpy operations (each ~1 us on the cascade's per-tick path).
A NaN anywhere in a term makes that residual NaN, so that :func:`base.check` rejects it.
Only the summation order of the products may differ from numpy's (rounding level).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _amax(acc, v):  # pragma: no cover - compiled
    """``max(acc, |v|)`` that keeps a NaN once one is seen."""
    v = abs(v)
    if v > acc or v != v:
        return v
    return acc


@njit(cache=True)
def kkt_equality(P, q, A, b, x, y, with_dual):  # pragma: no cover - compiled
    """``(shapes_ok, finite, eq, dual)``: whether the shapes agree and ``x`` is finite, and the
    two scaled residuals.

    ``dual`` is computed only when ``with_dual`` (the multipliers ``y`` are given, or there are
    no rows); otherwise it is returned as NaN and must be ignored by the caller.
    """
    n = x.shape[0]
    m = A.shape[0]
    if P.shape[0] != n or P.shape[1] != n or q.shape[0] != n or A.shape[1] != n:
        return False, False, np.nan, np.nan
    if b.shape[0] != m or (with_dual and m and y.shape[0] != m):
        return False, False, np.nan, np.nan
    finite = True
    for j in range(n):
        if not np.isfinite(x[j]):
            finite = False
    eq = 0.0
    if m:
        num = 0.0
        ax_inf = 0.0
        b_inf = 0.0
        for i in range(m):
            ax = 0.0
            for j in range(n):
                ax += A[i, j] * x[j]
            num = _amax(num, ax - b[i])
            ax_inf = _amax(ax_inf, ax)
            b_inf = _amax(b_inf, b[i])
        eq = num / (1.0 + _amax(ax_inf, b_inf))
    dual = np.nan
    if with_dual:
        num = 0.0
        px_inf = 0.0
        q_inf = 0.0
        aty_inf = 0.0
        for j in range(n):
            px = 0.0
            for k in range(n):
                px += P[j, k] * x[k]
            t = px + q[j]
            if m:
                aty = 0.0
                for i in range(m):
                    aty += A[i, j] * y[i]
                t += aty
                aty_inf = _amax(aty_inf, aty)
            num = _amax(num, t)
            px_inf = _amax(px_inf, px)
            q_inf = _amax(q_inf, q[j])
        dual = num / (1.0 + _amax(_amax(px_inf, q_inf), aty_inf))
    return True, finite, eq, dual


_F64 = np.dtype(np.float64)  # builtin dtypes are singletons: ``is`` is the cheap test
_NO_Y = np.zeros(0)


def equality_accuracy(problem, x: np.ndarray, y) -> tuple[bool, float, float | None] | None:
    """``(finite, eq, dual)`` by :func:`kkt_equality`, or ``None`` when it does not apply.

    It applies to float64 arrays of the expected shapes with no inequality rows; anything else
    (integer data, a ``y`` of the wrong length, inequalities) goes the general numpy way.
    """
    P, q, A, b = problem.P, problem.q, problem.A, problem.b
    if problem.G.shape[0] or x.ndim != 1 or x.dtype is not _F64:
        return None
    if P.dtype is not _F64 or q.dtype is not _F64 or A.dtype is not _F64 or b.dtype is not _F64:
        return None
    if P.ndim != 2 or q.ndim != 1 or A.ndim != 2 or b.ndim != 1:
        return None
    with_dual = y is not None or A.shape[0] == 0
    if y is None or A.shape[0] == 0:
        y = _NO_Y
    elif type(y) is not np.ndarray or y.dtype is not _F64 or y.ndim != 1:
        return None
    shapes_ok, finite, eq, dual = kkt_equality(P, q, A, b, x, y, with_dual)
    if not shapes_ok:
        return None
    return finite, eq, (dual if with_dual else None)
