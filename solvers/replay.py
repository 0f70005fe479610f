"""Tick replay: record every (hierarchy, solution) a controller asks for, replay it elsewhere.

Wrapping the resolver a controller holds records each tick's exact inputs; replaying them
through other resolvers compares formulations on identical hierarchies, with no change to the
controller or the loop: the replay sees what the controller asked, tick by tick.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from solvers.draws import relative_disagreement
from stc.hierarchy import Capabilities, Hierarchy, Resolver, Solution


class RecordingResolver:
    """A resolver that delegates to ``inner`` and keeps every tick's hierarchy and solution.

    It answers for ``inner`` what a controller asks a resolver (``name``, ``capabilities``,
    ``qp_native``): wrapping must not change what the controller poses.
    """

    def __init__(self, inner: Resolver, keep: bool = True):
        self.inner = inner
        self.name = inner.name
        self.capabilities = getattr(inner, "capabilities", Capabilities())
        self.qp_native = bool(getattr(inner, "qp_native", False))
        self.keep = keep
        self.ticks: list[tuple[Hierarchy, Solution]] = []
        if hasattr(inner, "solve_fused"):  # offered only where inner offers it
            self.solve_fused = self._solve_fused

    def solve(self, hierarchy: Hierarchy) -> Solution:
        sol = self.inner.solve(hierarchy)
        if self.keep:
            self.ticks.append((hierarchy, sol))
        return sol

    def _solve_fused(self, rows, out):
        """``inner.solve_fused``, keeping the rows it solved (``out`` is the tick's own)."""
        sol = self.inner.solve_fused(rows, out)  # type: ignore[attr-defined]  # checked at init
        if sol is not None and self.keep:
            self.ticks.append((rows.stacked(out), sol))
        return sol


def replay(ticks: Iterable[tuple[Hierarchy, Solution]], resolver: Resolver) -> dict:
    """Solve every recorded hierarchy with ``resolver``; compare with the recorded solution.

    Returns ``{"ticks", "failures", "max_rel", "median_rel", "worst_tick", "median_solve_us"}``
    (the last: the resolver's own ``solve_time_s``, median over the ticks it answered); the relative
    disagreement is :func:`solvers.draws.relative_disagreement` against the recorded ``x``.
    Ticks whose recorded solution itself failed are skipped (nothing to compare against).
    """
    rels: list[float] = []
    times: list[float] = []
    failures, worst, count = 0, -1, 0
    for i, (h, recorded) in enumerate(ticks):
        if not recorded.found:
            continue
        count += 1
        sol = resolver.solve(h)
        if not sol.found:
            failures += 1
            continue
        times.append(sol.solve_time_s)
        e = relative_disagreement(sol.x, recorded.x)
        if not rels or e > max(rels):
            worst = i
        rels.append(e)
    return {
        "ticks": count,
        "failures": failures,
        "max_rel": float(max(rels)) if rels else float("nan"),
        "median_rel": float(np.median(rels)) if rels else float("nan"),
        "worst_tick": worst,
        "median_solve_us": float(np.median(times) * 1e6) if times else None,
    }
