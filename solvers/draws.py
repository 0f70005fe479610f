"""Seeded random hierarchies over the profiles that stress the equivalence of the resolvers.

Each profile makes one kind of trouble on purpose:

- ``full_rank``: generic Gaussian levels;
- ``deficient_free``: a level of rank below its row count, independent of the levels above;
- ``deficient_linked``: a level with rows that are combinations of higher levels' rows (its
  projection loses rank: the case where stacked frozen equalities become dependent);
- ``switching``: switching rows, some active and some not, a task sometimes entirely off;
- ``near_singular``: levels whose singular values straddle the truncation threshold, so that
  truncation happens (values kept at >= 5 rtol, dropped at <= rtol / 5 of the largest, to keep
  the rank decision itself away from a razor's edge).

Sizes: 7 to 60 variables, 2 to 8 levels.

The ``scaled`` profile set (``stc equiv --profile scaled``) takes the same draws and multiplies
each level (its rows and right-hand side) by a factor of its own, ``10^k`` with ``k`` drawn in
``[-12, 12]``: the lexicographic answer does not change, so every resolver must give the answer
it gives unscaled, or report a failure -- never a wrong ``x`` marked solved.
"""

from __future__ import annotations

import numpy as np

from stc.errors import InputValueError
from stc.hierarchy import Hierarchy, Level, Task

PROFILES = ("full_rank", "deficient_free", "deficient_linked", "switching", "near_singular")
#: ``stc equiv --profile NAME``: the draws of each check, in turn
#: hierarchies with inequality rows (``stc equiv --profile inequality``): the levels of the
#: profiles without switching rows, each with inequality rows beside (or instead of) its
#: equality rows (``near_singular``: the truncation acts on levels that have inequality rows)
INEQUALITY_PROFILES = tuple(f"inequality:{p}" for p in PROFILES if p != "switching")
PROFILE_SETS = {
    "default": PROFILES,
    "scaled": tuple(f"scaled:{p}" for p in PROFILES),
    "inequality": INEQUALITY_PROFILES,
}
#: the decades a ``scaled`` draw multiplies each level by
SCALE_DECADES = (-12, 12)


def _with_singular_values(rng, m: int, n: int, s: np.ndarray) -> np.ndarray:
    """An ``(m, n)`` matrix with the given singular values and random singular vectors."""
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    k = min(m, n, s.size)
    return (U[:, :k] * s[:k]) @ V[:, :k].T


def _level_rows(rng, profile: str, m: int, n: int, above: list[np.ndarray], rtol: float):
    if profile == "deficient_free":
        r = int(rng.integers(1, max(2, m)))
        return rng.standard_normal((m, r)) @ rng.standard_normal((r, n))
    if profile == "deficient_linked" and above:
        higher = np.vstack(above)
        k = int(rng.integers(1, m + 1))  # rows mixed from the levels above
        linked = rng.standard_normal((k, higher.shape[0])) @ higher
        own = rng.standard_normal((m - k, n))
        rows = np.vstack([linked, own])
        return rows[rng.permutation(m)]
    if profile == "near_singular":
        k = min(m, n)
        kept = rng.uniform(5 * rtol, 1.0, size=k)
        dropped = rng.uniform(1e-6, rtol / 5, size=k)
        s = np.where(rng.random(k) < 0.6, kept, dropped)
        s[0] = 1.0
        return float(rng.uniform(0.5, 20.0)) * _with_singular_values(rng, m, n, np.sort(s)[::-1])
    return rng.standard_normal((m, n))


def draw_hierarchy(rng: np.random.Generator, profile: str, rtol: float = 1e-2) -> Hierarchy:
    """One random hierarchy of the given profile (``scaled:NAME``: NAME's, levels scaled)."""
    if profile.startswith("scaled:") and profile[7:] in PROFILES:
        return scale_levels(rng, draw_hierarchy(rng, profile[7:], rtol))
    if profile in INEQUALITY_PROFILES:
        return draw_inequality_hierarchy(rng, profile.split(":", 1)[1], rtol)
    if profile not in PROFILES:
        known = (*PROFILES, *INEQUALITY_PROFILES)
        raise InputValueError(f"unknown profile {profile!r}; choose one of {known}")
    n = int(rng.integers(7, 61))
    n_levels = int(rng.integers(2, 9))
    # rows per level: mostly fewer than n in total, sometimes more (the last levels then have no
    # freedom left, which the resolvers must handle too)
    budget = int(n * rng.uniform(0.6, 1.4))
    cuts = np.sort(rng.choice(np.arange(1, max(budget, n_levels + 1)), n_levels - 1, replace=False))
    sizes = np.diff(np.concatenate([[0], cuts, [max(budget, n_levels + 1)]]))
    levels: list[Level] = []
    above: list[np.ndarray] = []  # the rows of the levels drawn so far
    for i, m in enumerate(sizes):
        m = int(max(1, m))
        A = _level_rows(rng, profile, m, n, above, rtol)
        b = rng.standard_normal(m) * float(rng.uniform(0.1, 3.0))
        above.append(A)
        if profile == "switching" and rng.random() < 0.7:
            split = int(rng.integers(0, m + 1))
            tasks = []
            if split:
                act = (rng.random(split) < 0.5).astype(float)
                if rng.random() < 0.2:
                    act[:] = 0.0  # the whole constraint inactive
                tasks.append(Task(A[:split], b[:split], f"switch{i}", switching=act))
            if split < m:
                tasks.append(Task(A[split:], b[split:], f"eq{i}"))
            levels.append(Level(tasks))
        else:
            levels.append(Level([Task(A, b, f"level{i}")]))
    return Hierarchy(levels)


def draw_inequality_hierarchy(rng: np.random.Generator, profile: str, rtol: float) -> Hierarchy:
    """A hierarchy with inequality rows at several levels: 5 to 40 variables, 2 to 6 levels.

    Each level draws its rows as ``profile`` draws them (full rank, rank deficient, linked to
    the rows above, which makes degenerate and duplicate rows, or with singular values on both
    sides of ``rtol``, for the equality rows: an inequality row is never truncated, and nearly
    dependent working rows are left to ``deficient_*``'s exact dependence); a part of them, or
    all, become
    inequality rows ``G x <= g`` around a random point (so that some bind and some do not, and
    some cannot all be met), sometimes with an exact duplicate row; a last level is sometimes a
    box ``|x_i| <= c`` on every variable.
    """
    n = int(rng.integers(5, 41))
    n_levels = int(rng.integers(2, 7))
    levels: list[Level] = []
    above: list[np.ndarray] = []
    x0 = rng.standard_normal(n)
    for i in range(n_levels):
        m = int(rng.integers(1, max(2, (3 * n) // n_levels)))
        A = _level_rows(rng, profile, m, n, above, rtol)
        above.append(A)
        n_eq = int(rng.integers(0, m + 1)) if rng.random() < 0.7 else 0
        tasks = []
        if n_eq:
            b = rng.standard_normal(n_eq) * float(rng.uniform(0.1, 3.0))
            tasks.append(Task(A[:n_eq], b, f"eq{i}"))
        if n_eq < m:
            G = A[n_eq:]
            if profile == "near_singular":  # the truncation acts on the equality rows only
                G = rng.standard_normal((m - n_eq, n))
            g = G @ x0 + rng.standard_normal(m - n_eq) * float(rng.uniform(0.1, 2.0))
            if rng.random() < 0.3:  # an exact duplicate of one row
                j = int(rng.integers(0, G.shape[0]))
                G, g = np.vstack([G, G[j]]), np.concatenate([g, g[j : j + 1]])
            tasks.append(Task(G, g, f"ineq{i}", inequality=True))
        levels.append(Level(tasks))
    if rng.random() < 0.4:
        c = float(rng.uniform(0.2, 1.5))
        levels.append(Level([Task.bounds(np.eye(n), -c, c, "box")]))
    return Hierarchy(levels)


def scale_levels(rng: np.random.Generator, h: Hierarchy, decades=SCALE_DECADES) -> Hierarchy:
    """``h`` with each level's rows and right-hand side multiplied by ``10^k``, ``k`` an integer
    drawn in ``decades`` per level (one factor per level: the lexicographic answer is kept)."""
    levels = []
    for lv in h.levels:
        c = 10.0 ** int(rng.integers(decades[0], decades[1] + 1))
        tasks = [
            Task(t.A * c, t.b * c, t.name, switching=t.switching, inequality=t.inequality)
            for t in lv.tasks
        ]
        levels.append(Level(tasks, name=lv.name))
    return Hierarchy(levels)


def relative_disagreement(x: np.ndarray, reference: np.ndarray) -> float:
    """``||x - x_ref|| / max(||x_ref||, 1)``: relative for large answers, absolute near zero."""
    return float(np.linalg.norm(x - reference) / max(float(np.linalg.norm(reference)), 1.0))
