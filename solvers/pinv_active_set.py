"""Inequality rows for the pseudoinverse: a primal active-set loop around 000 eq. (6)-(7).

The problem (Kanoun et al. 2011; Escande, Mansard, Wieber 2014) is, level by level,

.. math::
    \\min_{x, w} \\tfrac12 \\|E_k x - e_k\\|^2 + \\tfrac12 \\|w_k\\|^2 \\quad \\text{s.t.}\\quad
    G_k x - w_k \\le g_k, \\quad x \\text{ optimal for the levels above,}

then ``min ||x||`` over what the last level leaves. In ``(x, w)`` it is a lexicographic QP
whose inequality rows are all hard; a row in the *working set* ``W_k`` is an equality
``G x - w = g`` (so the row enters level ``k``'s least squares, ``w = G x - g``), a row outside
it has ``w = 0`` and must hold, ``G x <= g``. The recursion of 000 eq. (6)-(7) solves the
equality problem of a working set: each level's rows are its equality rows as the rank rule
keeps them and its working inequality rows (:mod:`solvers.lexicographic`).

The loop (a primal active-set method, Nocedal & Wright 16.3, in the lexicographic form of
Escande et al. 2014): from a point ``x`` that meets every row outside the working sets, step
towards the recursion's answer ``x*`` and stop at the first row outside that would be violated
(it joins its level's working set); at ``x*`` itself, add the most violated row outside (if
rounding left one) or else drop the working row whose multiplier has the wrong sign, the most
negative first (:func:`solvers.lexicographic.to_drop`).

The loop stops when no row is dropped; it is bounded (``max_iter`` steps), and a loop that hits
the bound is :attr:`Status.MAX_ITER`, never an answer marked solved. In exact arithmetic each
working set's answer is reached at most once (every step lowers the objectives
lexicographically); a working set whose answer is reached a second time means that rounding
decided a row's sign (a working row nearly dependent on its level's other rows, below the noise
floor, on inequality draw 489 of ``deficient_linked``: dropped, then blocking, then dropped
again). The loop then stops at once as :attr:`Status.FAILED`, naming the row, rather than
circling until ``max_iter`` (docs/formulations.md, "Inequality rows"). One degenerate case is
resolved instead: a row dropped that blocks the very next step at once (a step of rounding's
size) moved nothing, so it is kept and is no candidate for dropping until ``x`` moves; if no
other row is to be dropped, the conditions hold with it (003's discrete rows: a speed bound
and a plane met together, the sign decided by a level 1.7e-6 from met), provided that only a
lower level asks for its release. Where the kept row's own level does, that level is left
short by a vertex rounding decided, and the loop stops as :attr:`Status.FAILED` too
(:func:`_own_level_objects`; draw 489 on another host ends there instead of cycling).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from solvers.lexicographic import (
    SIGN_TOL,
    _met,
    compressed_levels,
    multipliers,
    recursion,
    row_scale,
    to_drop,
)
from stc.hierarchy import Hierarchy, Solution, Status


def _blocking(levels, working, x, dx) -> tuple[float, tuple[int, int] | None]:
    """The largest step ``alpha <= 1`` along ``dx`` that keeps every row outside the working
    sets met, and the row that stops it."""
    alpha, block = 1.0, None
    for j, (lv, W) in enumerate(zip(levels, working, strict=True)):
        if not lv.G.shape[0]:
            continue
        out = np.ones(lv.G.shape[0], dtype=bool)
        out[W] = False
        rows = np.flatnonzero(out)
        G, g = lv.G[rows], lv.g[rows]
        rate = G @ dx
        slack = np.maximum(g - G @ x, 0.0)  # met (within rounding) by construction
        moving = rate > SIGN_TOL * row_scale(G, g, x)
        if not moving.any():
            continue
        ratio = slack[moving] / rate[moving]
        i = int(np.argmin(ratio))
        if ratio[i] < alpha:
            alpha, block = float(ratio[i]), (j, int(rows[moving][i]))
    return alpha, block


def _most_violated(levels, working, x) -> tuple[int, int] | None:
    """The row outside the working sets that ``x`` violates most (relative to its scale)."""
    worst, pick = SIGN_TOL, None
    for j, (lv, W) in enumerate(zip(levels, working, strict=True)):
        if not lv.G.shape[0]:
            continue
        v = (lv.G @ x - lv.g) / row_scale(lv.G, lv.g, x)
        v[W] = -np.inf
        i = int(np.argmax(v))
        if v[i] > worst:
            worst, pick = float(v[i]), (j, i)
    return pick


def _own_level_objects(levels, working, steps, x, keep) -> tuple[int, int] | None:
    """A kept row (module docstring) whose *own* level's multiplier has the wrong sign, or None.

    Keeping a dropped row that blocks at once is right where only a lower level would gain by
    its release (003's speed rows: the cascades agree to 1e-12); where its own level would, the
    higher level is left short of its optimum by a vertex rounding decided (inequality draw
    489 of ``deficient_linked`` on an AMD EPYC host: a level-0 residual of 1.2e-4 where the
    cascades reach 1e-10, marked solved), and the loop cannot certify its answer."""
    p = len(levels)
    for j, r in sorted(keep):
        W = working[j]
        if r not in W or (j + 1 < p and _met(steps[j + 1], x)):
            continue  # released since, or its own level is met: it wants nothing
        t = W.index(r)
        G = levels[j].G[W]
        unit = steps[j].cs * np.linalg.norm(G[t]) / max(1.0, float(np.linalg.norm(x)))
        mu = multipliers(steps, x, j + 1)[j][steps[j].m_eq + t] * unit
        if mu < -SIGN_TOL:
            return j, r
    return None


def _key(working) -> tuple:
    """The working sets as a dictionary key."""
    return tuple(tuple(W) for W in working)


@dataclass
class LoopResult:
    """Where :func:`active_set_loop` stopped."""

    status: Status
    x: np.ndarray
    working: list[list[int]]
    steps: list  # the recursion on the last working sets (ranks, multipliers)
    iterations: int
    message: str = ""
    target_extras: dict | None = None  # what the last target call reported


def active_set_loop(levels, working, x, target, max_iter: int, who: str) -> LoopResult:
    """The primal active-set loop (module docstring) from ``x``, which meets every row outside
    ``working`` (rows it violates must be in ``working``).

    Args:
        target: ``target(working) -> (x*, steps, extras)``, the lexicographic answer of the
            equality problem of the working sets and the recursion on them (for the
            multipliers; a list, or a callable that computes it when they are needed); ``x*``
            ``None`` when it could not be computed (``extras["message"]`` says why,
            ``extras["status"]`` how it ended).
    """
    steps: list = []
    extras: dict = {}
    reached: dict[tuple, int] = {}  # the working sets whose answer x has stood at, and when
    dropped: tuple[int, int] | None = None  # the last row dropped
    keep: set[tuple[int, int]] = set()  # rows whose drop was refused by a zero step, at this x
    for iterations in range(1, max_iter + 1):
        goal, steps, extras = target(working)
        if goal is None or not np.all(np.isfinite(goal)):
            message = extras.get("message", f"{who}: the answer is not finite")
            status = extras.get("status", Status.FAILED)
            return LoopResult(status, x, working, [], iterations, message, extras)
        alpha, block = _blocking(levels, working, x, goal - x)
        if block is not None:  # a row outside would be violated: it joins its level
            step = alpha * float(np.linalg.norm(goal - x))
            if block == dropped and step <= SIGN_TOL * max(1.0, float(np.linalg.norm(x))):
                # the row just dropped blocks at once (a step of rounding's size): releasing it
                # moves nowhere, a degenerate vertex whose multiplier sign a level near met
                # decided (003's discrete speed rows under an RR level 1.7e-6 from met). It
                # stays, and the other rows are tried at this x (module docstring)
                keep.add(block)
                working[block[0]] = sorted([*working[block[0]], block[1]])
                reached.pop(_key(working), None)  # this x again: no cycle
                continue
            x = x + alpha * (goal - x)
            if alpha > 0.0:
                keep.clear()
            working[block[0]] = sorted([*working[block[0]], block[1]])
            continue
        if np.any(goal != x):
            keep.clear()
        x = goal
        add = _most_violated(levels, working, x)
        if add is not None:
            working[add[0]] = sorted([*working[add[0]], add[1]])
            continue
        key = _key(working)
        if key in reached:  # the answer of this working set again: cycling (module docstring)
            row = "" if dropped is None else f"row {dropped[1]} of level {dropped[0]} "
            message = (
                f"{who} active set: cycling, the working sets of iteration {reached[key]} came "
                f"back at iteration {iterations} ({row}dropped and blocking again: a sign "
                "decided by rounding); no answer"
            )
            return LoopResult(Status.FAILED, x, working, [], iterations, message, extras)
        reached[key] = iterations
        if callable(steps):
            steps = steps()
        drop = to_drop(levels, working, steps, x, frozenset(keep))
        if drop is None:
            unsure = _own_level_objects(levels, working, steps, x, keep)
            if unsure is not None:  # a kept row its own level wants released: not certified
                message = (
                    f"{who} active set: degenerate vertex, row {unsure[1]} of level {unsure[0]} "
                    "blocks its own release while its level's multiplier asks for it (rows "
                    "nearly dependent: a sign decided by rounding); no answer"
                )
                return LoopResult(Status.FAILED, x, working, [], iterations, message, extras)
            return LoopResult(Status.SOLVED, x, working, steps, iterations, "", extras)
        working[drop[0]].remove(drop[1])
        dropped = drop
    if callable(steps):
        steps = steps()
    message = (
        f"{who} active set: no optimum after {max_iter} iterations (resolver.max_iter); the "
        "working sets were still changing"
    )
    return LoopResult(Status.MAX_ITER, x, working, steps, max_iter, message, extras)


def default_max_iter(levels) -> int:
    """``50 + 5 m`` for ``m`` inequality rows (each row joins and leaves a working set a few
    times at most on the test draws)."""
    return 50 + 5 * sum(lv.G.shape[0] for lv in levels)


def solve_active_set(hierarchy: Hierarchy, rtol: float, max_iter: int | None) -> Solution:
    """The lexicographic answer of a hierarchy with inequality rows (module docstring);
    ``max_iter`` ``None``: :func:`default_max_iter`."""
    t0 = time.perf_counter()
    levels = compressed_levels(hierarchy, rtol)
    n = hierarchy.n
    # start at x = 0: the rows it violates (g < 0) begin in their level's working set
    working = [sorted(np.flatnonzero(lv.g < 0).tolist()) for lv in levels]

    def target(W):
        goal, steps = recursion(levels, W)
        return goal, steps, {}

    bound = default_max_iter(levels) if max_iter is None else max_iter
    out = active_set_loop(levels, working, np.zeros(n), target, bound, "pinv")
    ok = out.status is Status.SOLVED
    return Solution(
        x=out.x if ok else np.full(n, np.nan),
        status=out.status,
        level_residuals=hierarchy.residuals(out.x) if ok else np.full(len(hierarchy), np.nan),
        level_ranks=tuple(st.s.size for st in out.steps),
        active_rows=hierarchy.active_switching_rows(),
        solve_time_s=time.perf_counter() - t0,
        failed_level=None if ok else 0,
        message=out.message,
        extras={
            "iterations": out.iterations,
            "inequality_active": tuple(np.asarray(W, dtype=int) for W in out.working),
        },
    )
