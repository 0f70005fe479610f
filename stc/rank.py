"""The rank decision of 000 section 7: one definition for every formulation.

Both formulations (the recursive pseudoinverse and the cascaded QPs) must drop exactly the same
directions, otherwise they solve different problems (docs/formulations.md). The rule
is part of the formulation, not of a solver, so it lives here in ``stc`` and is imported by
``solvers/`` (the pinv, the cascades, their numba kernels through an argument) and by
``stc/codegen/`` (the certificate of the compiled 000 tick):

- a singular value ``s`` of a level's rows in the space left free by the levels above is kept
  when ``s > max(rtol * s_max, NOISE_FLOOR * ||A_i||)`` (:func:`threshold`);
- ``rtol`` is in ``[0, 1)`` (:func:`check_rtol`, 000 section 7 takes 1e-2).

Every truncated SVD in numpy goes through :func:`truncated_svd`; the compiled kernels
(:mod:`solvers.pinv_kernel`, :mod:`solvers.cascade_kernel`) take ``rtol`` and
:data:`NOISE_FLOOR` as arguments and apply the same rule to their Jacobi SVD.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from stc.validate import real_option

#: below this fraction of the level's own (unprojected) norm a singular value is numerical noise:
#: a level whose rows lie entirely in the row space of higher levels projects to ~1e-16 ||A||, and
#: the relative rule alone would invert that noise.
NOISE_FLOOR = 1e-9


def check_rtol(value, key: str = "resolver.rtol") -> float:
    """``float(value)`` for a truncation tolerance in ``[0, 1)``.

    Raises:
        ConfigTypeError: ``value`` is not a real number (bools and strings are refused:
            ``True`` is 1.0 to numpy, ``"0.1"`` is not a number).
        ConfigError: ``value`` is outside ``[0, 1)`` or not finite; the message names ``key``.
    """
    return real_option(key, value, 0.0, 1.0, hi_open=True)


@dataclass
class TruncatedSVD:
    """``M = U S Vt`` restricted to the retained directions, plus the dropped right directions."""

    U: np.ndarray  # (m, r) retained left singular vectors
    s: np.ndarray  # (r,) retained singular values, descending
    Vt: np.ndarray  # (r, k) retained right singular vectors (rows)
    Vt_null: np.ndarray  # (k - r, k) orthonormal complement: the directions left free
    s_all: np.ndarray  # every singular value, for reports (smallest kept, largest dropped)

    @property
    def rank(self) -> int:
        return self.s.shape[0]


def threshold(s_all: np.ndarray, rtol: float, scale: float | np.floating) -> float | np.floating:
    """000 section 7: singular values below ``rtol * s_max`` are set to zero (rtol = 1e-2), and
    none above the noise floor ``NOISE_FLOOR * scale`` is kept."""
    s_max = s_all[0] if s_all.size else 0.0
    return max(rtol * s_max, NOISE_FLOOR * scale)


def truncated_svd(
    M: np.ndarray, rtol: float, scale: float | np.floating, full: bool = False
) -> TruncatedSVD:
    """SVD of ``M`` keeping singular values above :func:`threshold`.

    Args:
        M: ``(m, k)`` matrix, a level's rows in the free space of the levels above.
        rtol: relative truncation tolerance.
        scale: norm of the level's unprojected rows (sets the noise floor).
        full: also return the complement ``Vt_null`` (needed to shrink a null-space basis).
    """
    m, k = M.shape
    if m == 0 or k == 0:
        return TruncatedSVD(np.zeros((m, 0)), np.zeros(0), np.zeros((0, k)), np.eye(k), np.zeros(0))
    try:
        U, s, Vt = np.linalg.svd(M, full_matrices=full)
    except np.linalg.LinAlgError:
        # LAPACK's divide-and-conquer (gesdd) can fail to converge on a finite, rank-deficient
        # matrix (seen: a 27 x 39 working-set level of inequality draw 489, singular values
        # 1 ... 2e-16); the QR-iteration driver gesvd answers it, slower but robust. A matrix
        # with NaN or Inf keeps numpy's LinAlgError, which the resolvers report as a failure.
        if not np.isfinite(M).all():
            raise
        U, s, Vt = scipy.linalg.svd(M, full_matrices=full, lapack_driver="gesvd")
    r = int(np.count_nonzero(s > threshold(s, rtol, scale))) if s[0] > 0 else 0
    Vt_null = Vt[r:] if full else np.zeros((0, k))
    return TruncatedSVD(U[:, :r], s[:r], Vt[:r], Vt_null, s)
