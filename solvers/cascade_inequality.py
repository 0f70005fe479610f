"""Inequality rows in the cascade: each level's rows posed natively as QP inequalities.

The levels are those of :func:`solvers.lexicographic.compressed_levels`: each level's equality
rows as the rank decision of ``rtol`` keeps them (the equality case's decision), its inequality
rows as they are. Level ``k`` (Kanoun et al. 2011, Escande et al. 2014) is then one QP, in the
coordinates ``z`` of the space ``Z`` the levels above leave free (``x = x_{k-1} + Z z``, as the
reduced form):

.. math::
    \\min_{z, w} \\tfrac12 \\|M z - r\\|^2 + \\tfrac12 \\|w\\|^2
        + \\tfrac{\\rho}{2} \\|V_\\perp^T z\\|^2 \\quad \\text{s.t.}\\quad
    G_k (x_{k-1} + Z z) - w \\le g_k, \\qquad H (x_{k-1} + Z z) \\le h

with ``E_k Z = U S V^T`` (``M = S V^T``, ``r = U^T (e_k - E_k x_{k-1})``) and ``H x <= h`` the
inequality rows the levels above met. What the level reaches is kept for the levels below: its
equality directions and the rows it violated (``w* > 0``, now ``G x = g + w*``) leave ``Z``
(null space by the noise floor), the rows it met join ``H`` (``G x <= g + max(w*, 0)``). A final
stage takes the minimum-norm point, ``min ||x_p + Z z||`` under ``H``. The weight ``rho`` on
the directions ``V_perp`` the level leaves free makes every QP strictly convex (quadprog and
DAQP need that; the interior-point and ADMM solvers call a flat direction dual infeasible).

That weight biases the answer slightly, and the backends answer to 1e-9; so the native stages
decide the *active sets* and the answer is made exact by the active-set loop of
:mod:`solvers.pinv_active_set`, started from the native answer with the rows it meets with
equality or violates as the working sets: each point of the loop is the resolver's own equality
cascade (``rtol = 0`` on the compressed rows, the form of the resolver) on the hierarchy with
the working rows as equality rows at their level, each row of its QPs at unit norm
(``unit_rows``: nearly dependent working rows are inverted as they are, and scaled by one factor
per level their condition reached 2.8e4, which the ADMM and interior-point backends' absolute
infeasibility tests called primal infeasible). It usually ends at once: the native active
sets are the optimal ones and the polished answer meets every row outside them, violates none
inside them the wrong way (``w >= 0``) and gives their multipliers the right sign
(:func:`solvers.lexicographic.to_drop`, from the SVDs of the same rows). When it does not, rows
move in and out as in the pinv's loop, at most ``max_iter`` times (``Status.MAX_ITER``).

A native QP whose answer the backend's check refuses ends the native stages there (the loop
starts from the levels above, ``extras["native_refused"]`` says why); an equality cascade that
fails fails the solve.
"""

from __future__ import annotations

import time

import numpy as np

from solvers.lexicographic import compressed_levels, recursion, row_scale
from solvers.pinv_active_set import active_set_loop, default_max_iter
from solvers.pinv_kernel import unit_scale
from solvers.qp.base import QPProblem, check
from stc.hierarchy import Hierarchy, Level, Solution, Status, Task
from stc.rank import truncated_svd

#: a row within this fraction of its scale of its bound after the native stages is taken as met
#: with equality (the polish then decides; the backends are judged at 1e-9)
TIGHT_TOL = 1e-7
#: weight of the directions a level leaves free in its native QP (the level's rows are at unit
#: scale): small enough to leave the active sets as they are, large enough for a definite P
RIDGE = 1e-6


class InequalityCascade:
    """The inequality-row path of a :class:`solvers.cascade.CascadeResolver` (module docstring)."""

    def __init__(self, owner, make_polisher):
        """``owner``: the resolver (backend, rtol, accuracy, form, name, max_iter);
        ``make_polisher()``: its equality cascade at ``rtol = 0`` (built on first use)."""
        self.owner = owner
        self.backend = owner.backend
        self._states: dict[int, object] = {}
        self._make_polisher = make_polisher
        self._polisher = None

    def _polish(self, hierarchy: Hierarchy) -> Solution:
        if self._polisher is None:
            self._polisher = self._make_polisher()
        return self._polisher.solve(hierarchy)

    def solve(self, hierarchy: Hierarchy) -> Solution:
        t0 = time.perf_counter()
        levels = compressed_levels(hierarchy, self.owner.rtol)
        x, iterations, refused = self._native(hierarchy, levels)
        # the rows the native answer meets with equality or violates: the first working sets;
        # a row outside them is met (to rounding, which the loop's steps clip)
        working = [
            np.flatnonzero(lv.G @ x - lv.g >= -TIGHT_TOL * row_scale(lv.G, lv.g, x)).tolist()
            for lv in levels
        ]

        def target(W):
            polished = self._polish(_equality_hierarchy(hierarchy, levels, W))
            extras: dict[str, object] = {"solution": polished}
            if not polished.found:
                extras["status"] = polished.status
                extras["message"] = f"polish (equality cascade): {polished.message}"
                return None, [], extras
            frozen = [list(w) for w in W]  # the multipliers, only when the loop needs them
            return polished.x, lambda: recursion(levels, frozen)[1], extras

        bound = self.owner.max_iter or default_max_iter(levels)
        out = active_set_loop(levels, working, x, target, bound, self.owner.name)
        last = (out.target_extras or {}).get("solution")
        ok = out.status is Status.SOLVED
        return Solution(
            x=out.x if ok else np.full(hierarchy.n, np.nan),
            status=out.status if ok or out.status is Status.MAX_ITER else Status.FAILED,
            level_residuals=(hierarchy.residuals(out.x) if ok else np.full(len(hierarchy), np.nan)),
            level_ranks=last.level_ranks if ok and last else (0,) * len(hierarchy),
            active_rows=tuple(lv.active_switching_rows() for lv in hierarchy.levels),
            solve_time_s=time.perf_counter() - t0,
            failed_level=None if ok else 0,
            message=out.message,
            extras={
                "iterations": iterations,
                "active_set_iterations": out.iterations,
                "backend": self.owner.backend.name,
                "inequality_active": tuple(np.asarray(W, int) for W in out.working),
                **({"native_refused": refused} if refused else {}),
            },
        )

    def _native(self, hierarchy, levels) -> tuple[np.ndarray, int, str]:
        """The level QPs and the minimum-norm stage: ``(x, iterations, refused)``.

        A QP whose answer the backend's check refuses ends the native stages there: ``x`` is
        then the answer of the levels above (it meets their rows), from which the active-set
        loop starts, and ``refused`` says why (reported in the solution's extras).
        """
        n = hierarchy.n
        x, Z = np.zeros(n), np.eye(n)
        H, h = np.zeros((0, n)), np.zeros(0)  # the inequality rows met above, kept below
        iterations = 0
        for i, lv in enumerate(levels):
            rows = np.vstack([lv.E, lv.G])
            # one power of two for the whole level (its least squares keep their weights), which
            # brings its largest entry to order 1
            c = unit_scale(float(np.abs(rows).max())) if rows.size else 1.0
            E, e, G, g = lv.E * c, lv.e * c, lv.G * c, lv.g * c
            k, mi = Z.shape[1], G.shape[0]
            # the rows are compressed already: the noise floor alone (stc.rank)
            svd = truncated_svd(E @ Z, 0.0, np.linalg.norm(E), full=True)
            if k == 0:
                continue
            M = svd.s[:, None] * svd.Vt
            r = svd.U.T @ (e - E @ x)
            if mi == 0 and H.shape[0] == 0:  # nothing to hold: the minimum-norm step will do
                z = svd.Vt.T @ (r / svd.s) if svd.rank else np.zeros(k)
            else:
                P = np.zeros((k + mi, k + mi))
                # the directions the level leaves free get a small weight, which makes P
                # definite (the active-set loop removes its bias: it decides the sets only)
                Vn = svd.Vt_null
                P[:k, :k] = M.T @ M + RIDGE * (Vn.T @ Vn)
                P[k:, k:] = np.eye(mi)
                q = np.concatenate([-M.T @ r, np.zeros(mi)])
                HZ, hz = _in_free_space(H, h, x, Z)
                Gq = np.block([[G @ Z, -np.eye(mi)], [HZ, np.zeros((HZ.shape[0], mi))]])
                hq = np.concatenate([g - G @ x, hz])
                result = self._solve(i, P, q, *_unit_rows(Gq, hq))
                if isinstance(result, str):
                    return x, iterations, f"level {i}: {result}"
                z, its = result
                iterations += its
                z = z[:k]
            x_new = x + Z @ z
            w = G @ x_new - g
            violated = w > TIGHT_TOL * row_scale(G, g, x_new)
            # what the level reached leaves Z: its kept directions and the rows it violated
            F = np.vstack([svd.Vt, G[violated] @ Z])
            if F.shape[0]:
                Z = Z @ truncated_svd(F, 0.0, np.linalg.norm(F), full=True).Vt_null.T
            met = ~violated
            H = np.vstack([H, G[met]])
            h = np.concatenate([h, g[met] + np.maximum(w[met], 0.0)])
            x = x_new
        k = Z.shape[1]
        if k and H.shape[0]:  # the final stage: min ||x + Z z|| under the rows met
            HZ, hz = _in_free_space(H, h, x, Z)
            result = self._solve(len(levels), np.eye(k), Z.T @ x, *_unit_rows(HZ, hz))
            if isinstance(result, str):
                return x, iterations, f"minimum-norm stage: {result}"
            x = x + Z @ result[0]
            iterations += result[1]
        elif k:
            x = x - Z @ (Z.T @ x)
        return x, iterations, ""

    def _solve(self, level, P, q, G, h) -> tuple[np.ndarray, int] | str:
        """One QP on the semidefinite backend: ``(u, iterations)``, or why it was refused."""
        problem = QPProblem(P, q, np.zeros((0, P.shape[0])), np.zeros(0), G, h)
        result, self._states[level] = self.backend.solve(problem, self._states.get(level))
        verdict = check(problem, result, self.owner.accuracy)
        if not verdict[0]:
            return f"{verdict[1]} (raw status {result.raw_status!r})"
        return np.asarray(result.x), result.iterations or 0


def _equality_hierarchy(hierarchy: Hierarchy, levels, working) -> Hierarchy:
    """Each level's equality rows as the rank decision keeps them, then its working inequality
    rows as equalities (the rows of :func:`solvers.lexicographic.recursion`, in its order); a
    level left without rows is a zero row (rank 0)."""
    out = []
    n = hierarchy.n
    for lv, data, W in zip(hierarchy.levels, levels, working, strict=True):
        tasks = []
        if data.E.shape[0]:
            tasks.append(Task(data.E, data.e, f"{lv.name}:equality"))
        if W:
            tasks.append(Task(data.G[W], data.g[W], f"{lv.name}:active"))
        if not tasks:
            tasks = [Task(np.zeros((1, n)), np.zeros(1), f"{lv.name}:none")]
        out.append(Level(tasks, lv.name))
    return Hierarchy(out)


def _in_free_space(H, h, x, Z) -> tuple[np.ndarray, np.ndarray]:
    """The rows met above as constraints on ``z`` (``x + Z z``): ``H Z z <= h - H x``, without
    the rows the free space cannot move (``H Z`` rounding noise: scaled to order 1 they would
    be noise times 2^50), and with ``h - H x`` clipped at 0 (``x`` meets them to rounding, and
    ``z = 0`` stays feasible)."""
    HZ = H @ Z
    moves = np.abs(HZ).max(axis=1, initial=0.0) > 1e-12 * np.abs(H).max(axis=1, initial=0.0)
    return HZ[moves], np.maximum(h[moves] - H[moves] @ x, 0.0)


def _unit_rows(G: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G x <= h`` with each row scaled to order 1 by a power of two (the same feasible set)."""
    if not G.shape[0]:
        return G, h
    c = np.array([unit_scale(v) if v > 0 else 1.0 for v in np.abs(G).max(axis=1)])
    return G * c[:, None], h * c
