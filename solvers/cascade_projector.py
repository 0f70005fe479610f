"""The cascade's reduced form on the projector, with preallocated per-shape buffers.

The reduced level QP (docs/formulations.md) is posed with the null-space projector
``Z = N_{i-1}`` of 000 eq. (7) in place of an orthonormal basis of its range: the variables are a
step ``dx`` in ``R^n`` and

.. math::
    \\min_{dx} \\tfrac12 \\|dx\\|^2 \\quad \\text{s.t.} \\quad
    U_r^T A_i N_{i-1}\\, dx = U_r^T (b_i - A_i x_{i-1}), \\qquad x_i = x_{i-1} + N_{i-1}\\, dx

The constraint rows lie in ``range(N_{i-1})``, so the minimum-norm ``dx`` does too
(``N_{i-1} dx = dx`` for the exact answer; the lift only removes a solver's error outside the
free space, which would otherwise leak into the higher levels). Its answer is the pinv step
``(A_i N_{i-1})^+ (b_i - A_i x_{i-1})`` with the same truncation (000 eq. (6)). No basis is
ever formed: the rank decision, the QP data and ``N_i`` come from one compiled call per level
(:func:`solvers.cascade_kernel.step`) on the same matrices as the compiled pinv.

Each level with rank ``r > 0`` is still solved by the backend. Its answer is measured by the
next compiled call (``base.accuracy_of``'s metric, :mod:`solvers.qp.kkt`) and judged by
:func:`solvers.qp.base.judge` against the resolver's accuracy, as :func:`base.check` judges; a
rejected answer leaves ``x`` as the levels above made it. The data sent is the same objects every
tick for a given shape: ``P = I`` and ``q = 0`` read-only (a backend may skip re-sending them),
``A``, ``b`` views of the level's own preallocated buffers. ``A`` and ``b`` are the level's
rows equilibrated to order 1 (:func:`solvers.cascade_kernel._equilibrate`; the answer ``u`` is
lifted as ``dx = alpha u``), so that a backend's absolute tolerances, and the acceptance test,
are relative to the level's own scale. A resolver with ``unit_rows`` (the polish of inequality
rows, at ``rtol = 0``) then scales each row by its own power of two
(:func:`solvers.cascade_kernel.unit_rows`), so that the condition of ``A`` stays below 2 where
no truncation bounds it.
"""

from __future__ import annotations

import time

import numpy as np

from solvers.cascade_kernel import finish, step, unit_rows
from solvers.qp.base import Accuracy, QPProblem, QPResult, check, judge
from stc.hierarchy import Hierarchy, Solution, Status
from stc.rank import NOISE_FLOOR

_F64 = np.dtype(np.float64)
_NONE = np.zeros(0)  # "no pending answer" / "no multipliers" for the compiled calls


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class _Buffers:
    """Everything one hierarchy shape ``(n, rows of each level)`` needs, allocated once."""

    def __init__(self, n: int, rows: tuple[int, ...]):
        K = max(n, *rows)
        self.mats = np.zeros((4, K, n))  # N, N_{i-1}, M, W (see cascade_kernel)
        self.R = np.zeros((K, K))
        self.vecs = np.zeros((3, K))  # s, e, v
        self.A = np.zeros((sum(rows), n))  # the levels stacked
        self.b = np.zeros(sum(rows))
        offsets = np.concatenate([[0], np.cumsum(rows)]).astype(np.int64)
        self.offsets = offsets
        self.offsets_list = [int(lo) for lo in offsets[:-1]]
        self.x, self.x_new = np.zeros(n), np.zeros(n)
        self.C = [np.zeros((m, n)) for m in rows]  # each level's QP rows, its own buffer
        self.d = [np.zeros(m) for m in rows]
        # the compiled calls' arguments for "no pending answer": (Cp, dp, dx, y, with_dual, alpha)
        self.no_answer = (np.zeros((0, n)), _NONE, _NONE, _NONE, False, 1.0)
        self.P = _frozen(np.eye(n))
        self.q = _frozen(np.zeros(n))
        self.G = _frozen(np.zeros((0, n)))
        self.h = _frozen(np.zeros(0))
        self._problems: dict[tuple[int, int], QPProblem] = {}

    def problem(self, level: int, rank: int) -> QPProblem:
        """The level's QP at this rank: views of its buffers, built on first use."""
        p = self._problems.get((level, rank))
        if p is None:
            C, d = self.C[level][:rank], self.d[level][:rank]
            p = QPProblem(self.P, self.q, C, d, self.G, self.h)
            self._problems[(level, rank)] = p
        return p


def _answer(problem: QPProblem, result: QPResult, tol: float):
    """``(dx, y)`` as the compiled measure takes them, or the reason the answer is refused.

    The common answer (float64 arrays of the right shapes) passes untouched; anything else is
    judged by :func:`base.check` first, so that it fails (or raises) exactly as it would there.
    """
    x, y = result.x, result.y
    n, m = problem.A.shape[1], problem.A.shape[0]
    if (type(x) is np.ndarray and x.dtype is _F64 and x.shape == (n,)) and (
        y is None or (type(y) is np.ndarray and y.dtype is _F64 and y.shape == (m,))
    ):
        return x, y
    ok, reason, _ = check(problem, result, tol)
    if not ok:
        return reason
    return np.asarray(x, dtype=float), None if y is None else np.asarray(y, dtype=float)


class ProjectorCascade:
    """The reduced-form equality cascade of a :class:`solvers.cascade.CascadeResolver`.

    ``solve`` returns ``None`` when the Jacobi rotations did not converge (never seen on the
    test draws); the resolver then takes its general LAPACK path, as the pinv resolver does.
    """

    _MAX_SHAPES = 8

    def __init__(self, owner):
        self.owner = owner  # backend, rtol, accuracy, name and the failure report
        self._buffers: dict[tuple, _Buffers] = {}
        # one backend state per level (apart from the general path's: other shapes)
        self._states: dict[int, object] = {}

    def _buffers_for(self, n: int, rows: tuple[int, ...]) -> _Buffers:
        key = (n, rows)
        buf = self._buffers.get(key)
        if buf is None:
            if len(self._buffers) >= self._MAX_SHAPES:
                self._buffers.clear()
            buf = self._buffers[key] = _Buffers(n, rows)
        return buf

    def solve(self, hierarchy: Hierarchy) -> Solution | None:
        t0 = time.perf_counter()
        owner = self.owner
        backend, tol, rtol, states = owner.backend, owner.accuracy, owner.rtol, self._states
        levels = [lv.stacked() for lv in hierarchy.levels]
        buf = self._buffers_for(hierarchy.n, tuple([A.shape[0] for A, _ in levels]))
        A_all, b_all, mats, R, vecs, P, q = buf.A, buf.b, buf.mats, buf.R, buf.vecs, buf.P, buf.q
        x, x_new = buf.x, buf.x_new  # the kernel zeroes x while no level has kept a direction
        ranks: list[int] = []
        accepted: list[tuple[Accuracy, int | None]] = []  # accuracy, iterations of each answer
        free = hierarchy.n  # dimension the levels above left
        # the last QP answer (level, problem, result, y), measured and lifted by the next
        # compiled call, and that call's arguments for it (none: empty arrays)
        pending, answer_args = None, buf.no_answer
        for i, (A, b) in enumerate(levels):
            lo = buf.offsets_list[i]
            if free == 0:  # no freedom left: rank 0 without a call, pinv's rule; keep the rows
                A_all[lo : lo + A.shape[0]] = A
                b_all[lo : lo + A.shape[0]] = b
                ranks.append(0)
                continue
            C, d = buf.C[i], buf.d[i]
            r, converged, alpha, *measure = step(
                A, b, lo, free == hierarchy.n, x, x_new, mats, R, vecs, C, d, A_all, b_all,
                rtol, NOISE_FLOOR, P, q, *answer_args,
            )  # fmt: skip
            if not converged:
                return None
            if pending is not None:
                failure = self._judge(pending, measure, accepted, hierarchy, x, ranks, t0)
                if failure is not None:
                    return failure
                x, x_new = x_new, x  # the answer was lifted into x_new
                pending, answer_args = None, buf.no_answer
            ranks.append(r)
            free -= r
            if r == 0:  # nothing above the noise floor: no QP to solve
                continue
            if owner.unit_rows:  # each row at unit norm (rtol = 0 bounds no condition)
                alpha = unit_rows(C, d, r, alpha)
            prob = buf.problem(i, r)
            result, states[i] = backend.solve(prob, states.get(i))
            answer = _answer(prob, result, tol)
            if isinstance(answer, str):
                return owner._failure(hierarchy, x.copy(), i, answer, result, ranks, t0)
            dx, y = answer
            pending = (i, prob, result, y)
            answer_args = (prob.A, prob.b, dx, _NONE if y is None else y, y is not None, alpha)
        x_out, res, *measure = finish(A_all, b_all, buf.offsets, x, x_new, mats, P, q, *answer_args)
        if pending is not None:
            failure = self._judge(pending, measure, accepted, hierarchy, x, ranks, t0)
            if failure is not None:
                return failure
        return Solution(
            x=x_out,
            status=Status.SOLVED,
            level_residuals=res,
            level_ranks=tuple(ranks),
            active_rows=tuple([lv.active_switching_rows() for lv in hierarchy.levels]),
            solve_time_s=time.perf_counter() - t0,
            extras={
                "accuracy": max([max(a.eq, a.dual or 0.0) for a, _ in accepted], default=0.0),
                "iterations": sum([it or 0 for _, it in accepted]),
                "backend": backend.name,
            },
        )

    def _judge(self, pending, measure, accepted, hierarchy, x, ranks, t0) -> Solution | None:
        """:func:`base.judge` on the pending answer as measured; the failure, or ``None``."""
        level, _, result, y = pending
        finite, eq, dual = measure
        acc = Accuracy(eq, 0.0, None if y is None else dual)  # no dual without multipliers
        ok, reason, _ = judge(result, finite, acc, self.owner.accuracy)  # acc, when ok
        if not ok:
            return self.owner._failure(hierarchy, x.copy(), level, reason, result, ranks, t0)
        accepted.append((acc, result.iterations))  # eq is the primal residual: no G rows
        return None
