"""What both formulations share for inequality rows: the levels as the rank rule leaves them,
the recursion on a working set, its multipliers, and the test of their signs.

*The rank decision.* ``rtol`` truncates a level's *equality* rows exactly as it does without
inequality rows: the equality rows of every level go through the recursion of 000 eq. (6)-(7)
alone (:func:`compressed_levels`), and level ``k``'s rows become ``U_r^T E_k``, ``U_r^T e_k``,
the directions that decision keeps (the least squares on them unchanged; the dropped ones left
to the levels below, as before). The problem with inequality rows is then posed on those rows
*without* further truncation (the noise floor of :mod:`stc.rank` only, which removes rows that
are combinations of rows above): convex, with one answer, which both the pinv's active-set loop
and the cascade reach. An inequality row is never truncated; a working row nearly dependent on
the rows above is inverted as it is (docs/formulations.md, "Inequality rows").

*The multipliers* (Escande et al. 2014), from the recursion's own SVDs:

- a working row's multiplier at its own level is its slack ``w = G x - g``, which must be
  ``>= 0`` (a row the least squares pushes inside its bound was not violated);
- a row met exactly (``w = 0``) also has a multiplier for every level below, and for the final
  minimum-norm stage, and the first of them that is not zero decides (a level below may want
  the row released only where the levels between do not hold it): level ``k``'s gradient
  ``f = C_k^T (C_k x - d_k)`` (``x`` for the stage) is written back through the levels above,
  ``lambda_j = -U_r S_r^{-1} V_r^T f``, ``f <- f + C_j^T lambda_j``, from level ``k-1`` up to
  level 1 (``V_r^T C_j^T = S_r U_r^T``, since ``V_r`` lies in the range of ``N_{j-1}``). It
  must be ``>= 0`` (``G x <= g`` read as ``f + lambda G^T = 0``). A level whose rows are all
  met (to rounding) has no preference: its multipliers are rounding noise and are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solvers.pinv_kernel import level_scale
from stc.hierarchy import Hierarchy
from stc.hierarchy_check import verify
from stc.rank import truncated_svd

#: a row's slack or multiplier counts as zero within this fraction of its scale
#: (``||a|| max(1, ||x||) + |g|``); the recursion is exact to rounding
SIGN_TOL = 1e-10


@dataclass
class _Level:
    E: np.ndarray  # equality rows (inactive switching rows zeroed)
    e: np.ndarray
    G: np.ndarray  # inequality rows G x <= g
    g: np.ndarray


@dataclass
class _Step:
    """One level of the recursion on a working set: what the multipliers need."""

    C: np.ndarray  # the level's rows, scaled: equality rows, then the working inequality rows
    d: np.ndarray
    U: np.ndarray  # truncated SVD of C N_{j-1}
    s: np.ndarray
    Vt: np.ndarray
    m_eq: int
    cs: float  # the power of two the level's rows were scaled by


def compressed_levels(hierarchy: Hierarchy, rtol: float) -> list[_Level]:
    """Each level's equality rows as the rank decision of the equality recursion keeps them
    (module docstring; ``rtol = 0``: as they are), and its inequality rows.

    Raises:
        NonFiniteError: a NaN or Inf written into a task after it was built (named by
            :func:`stc.hierarchy_check.verify`: a NaN bound compares false, so it would
            otherwise pass for a row that is met).
    """
    if not all(
        np.isfinite(t.A).all() and np.isfinite(t.b).all()
        for lv in hierarchy.levels
        for t in lv.tasks
    ):
        verify(hierarchy)
    n = hierarchy.n
    N = np.eye(n)
    out = []
    for lv in hierarchy.levels:
        E, e = lv.equality_rows()
        G, g = lv.inequality_rows()
        if rtol > 0 and E.shape[0]:
            cs = level_scale(E)
            svd = truncated_svd(E * cs @ N, rtol, np.linalg.norm(E * cs))
            E, e = svd.U.T @ E, svd.U.T @ e  # U_r^T E_k: the kept directions, the same scale
            N = N - (N @ svd.Vt.T) @ svd.Vt  # 000 eq. (7)
        out.append(_Level(E, e, G, g))
    return out


def recursion(levels: list[_Level], working: list[list[int]], rtol: float = 0.0):
    """000 eq. (6)-(7) on each level's equality rows and working inequality rows: ``(x, steps)``
    (``rtol`` 0: the levels are :func:`compressed_levels`, the noise floor alone decides)."""
    n = levels[0].E.shape[1]
    x = np.zeros(n)  # 000 eq. (6): x_0 = 0
    N = np.eye(n)  # 000 eq. (7): N_0 = I
    steps = []
    for lv, W in zip(levels, working, strict=True):
        C = np.vstack([lv.E, lv.G[W]]) if W else lv.E
        d = np.concatenate([lv.e, lv.g[W]]) if W else lv.e
        cs = level_scale(C)  # a power of two where the squares would over- or underflow
        if cs != 1.0:
            C, d = C * cs, d * cs
        svd = truncated_svd(C @ N, rtol, np.linalg.norm(C))
        steps.append(_Step(C, d, svd.U, svd.s, svd.Vt, lv.E.shape[0], cs))
        if svd.rank == 0:
            continue
        x = x + svd.Vt.T @ ((svd.U.T @ (d - C @ x)) / svd.s)  # 000 eq. (6)
        N = N - (N @ svd.Vt.T) @ svd.Vt  # 000 eq. (7)
    return x, steps


def multipliers(steps: list[_Step], x: np.ndarray, level: int) -> list[np.ndarray]:
    """The multipliers ``lambda_j`` (``j < level``) of the rows of the levels above for level
    ``level``'s objective at ``x`` (``level == len(steps)``: the minimum-norm stage), written
    back through the recursion (module docstring)."""
    if level < len(steps):
        st = steps[level]
        # the whole residual: the part the level could not reduce (no freedom left for it, or
        # truncated) is what trades against the rows above
        f = st.C.T @ (st.C @ x - st.d)
    else:
        f = x.copy()
    out: list[np.ndarray] = [np.zeros(0)] * level
    for j in range(level - 1, -1, -1):
        st = steps[j]
        lam = -(st.U @ ((st.Vt @ f) / st.s)) if st.s.size else np.zeros(st.C.shape[0])
        out[j] = lam
        f = f + st.C.T @ lam
    return out


def row_scale(G: np.ndarray, g: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The scale a row's slack is judged at: ``||a|| max(1, ||x||) + |g|``."""
    return np.linalg.norm(G, axis=1) * max(1.0, float(np.linalg.norm(x))) + np.abs(g)


def _met(step: _Step, x: np.ndarray) -> bool:
    """Whether a level's rows are met to rounding at ``x``: then its gradient, and every
    multiplier it gives, is rounding noise, whose sign means nothing."""
    residual = float(np.linalg.norm(step.C @ x - step.d))
    scale = float(np.linalg.norm(step.C)) * max(1.0, float(np.linalg.norm(x)))
    return residual <= SIGN_TOL * (scale + float(np.linalg.norm(step.d)))


def to_drop(levels, working, steps, x, keep=frozenset()) -> tuple[int, int] | None:
    """The working row whose multiplier is the most negative (relative to its scale), or None;
    the rows ``(level, row)`` in ``keep`` are not candidates."""
    worst, pick = -SIGN_TOL, None
    p = len(levels)
    lams = None  # every lower level's multipliers, computed when a row is met exactly
    for j, (lv, W) in enumerate(zip(levels, working, strict=True)):
        if not W:
            continue
        G, g = lv.G[W], lv.g[W]
        scale = row_scale(G, g, x)
        w = (G @ x - g) / scale
        for t in range(len(W)):
            if (j, W[t]) in keep:
                continue
            if w[t] < worst:  # pushed inside its bound: not violated after all
                worst, pick = w[t], (j, W[t])
            elif abs(w[t]) <= SIGN_TOL:  # met exactly: its multipliers below must be >= 0
                if lams is None:  # None for a level met to rounding: it wants nothing
                    lams = [
                        multipliers(steps, x, k) if k == p or not _met(steps[k], x) else None
                        for k in range(1, p + 1)
                    ]
                # the multiplier of the unscaled row, relative to the row and the answer
                unit = steps[j].cs * np.linalg.norm(G[t]) / max(1.0, float(np.linalg.norm(x)))
                for k in range(j + 1, p + 1):  # lexicographic: the first level that cares
                    lam = lams[k - 1]
                    if lam is None:
                        continue
                    mu = lam[j][steps[j].m_eq + t] * unit
                    if abs(mu) > SIGN_TOL:
                        if mu < worst:
                            worst, pick = mu, (j, W[t])
                        break
    return pick
