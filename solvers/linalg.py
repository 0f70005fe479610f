"""The rank decision shared by both resolvers.

Both formulations must drop exactly the same directions, otherwise they solve different problems
(docs/formulations.md). Every truncated SVD in ``solvers/`` goes through
:func:`truncated_svd`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: below this fraction of the level's own (unprojected) norm a singular value is numerical noise:
#: a level whose rows lie entirely in the row space of higher levels projects to ~1e-16 ||A||, and
#: the relative rule alone would invert that noise.
NOISE_FLOOR = 1e-9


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


def threshold(s_all: np.ndarray, rtol: float, scale: float) -> float:
    """000 section 7: singular values below ``rtol * s_max`` are set to zero (rtol = 1e-2)."""
    s_max = s_all[0] if s_all.size else 0.0
    return max(rtol * s_max, NOISE_FLOOR * scale)


def truncated_svd(M: np.ndarray, rtol: float, scale: float, full: bool = False) -> TruncatedSVD:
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
    U, s, Vt = np.linalg.svd(M, full_matrices=full)
    r = int(np.count_nonzero(s > threshold(s, rtol, scale))) if s[0] > 0 else 0
    Vt_null = Vt[r:] if full else np.zeros((0, k))
    return TruncatedSVD(U[:, :r], s[:r], Vt[:r], Vt_null, s)
