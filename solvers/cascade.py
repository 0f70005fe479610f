"""Cascaded QPs: the same hierarchy as the pseudoinverse, one QP per level on any backend.

Level ``i`` minimises its residual while the levels above keep their optimal residuals. Posed
literally (``min ||A_i x - b_i||^2`` under ``A_j x = A_j x_j*``) the Hessian is singular and the
frozen rows are linearly dependent; solvers then fail or drift (docs/formulations.md).
So the level's optimum is written through the rank decision that the pseudoinverse takes
(:func:`stc.rank.truncated_svd` of the level's rows in the free space ``Z`` of the levels
above, ``A_i Z = U S V^T``): its optimal set is ``U_r^T (A_i x - b_i) = 0`` within that space, and
the level's QP is the minimum-norm point of it,

.. math::
    \\min_z \\tfrac12 \\|z\\|^2 \\quad \\text{s.t.} \\quad
    U_r^T A_i Z z = U_r^T (b_i - A_i x_{i-1})

(*reduced* form, ``x_i = x_{i-1} + Z z``, ``Z_i = Z V_\\perp``, as OpenSoT's nHQP), or in ``x``
with every level's compressed rows stacked and frozen at their optimal values (*frozen* form). Both
are strictly convex with full-row-rank constraints, and their answers are the lexicographic
minimum-norm least-squares solution with the same truncation: the pinv answer (000 eq. (6)-(7)).

The reduced form runs on :mod:`solvers.cascade_projector`: ``Z`` is the projector ``N_{i-1}``
of 000 eq. (7) instead of an orthonormal basis (variables ``dx`` in ``R^n``,
``x_i = x_{i-1} + N_{i-1} dx``), the rank decision and the QP data come from one compiled call per
level on the same matrices as the compiled pinv (:mod:`solvers.cascade_kernel`), and every buffer
is allocated once per hierarchy shape. The basis form below (numpy's SVD, ``Z Z^T = N``) remains
for the frozen and QP-native variants, and as the fallback when the Jacobi rotations do not
converge (as the pinv resolver falls back to LAPACK).

The *QP-native* variant keeps active switching rows as inequalities ``A x <= b`` (hard, at their
level and every level below) instead of equalities; it is a different controller, compared but
never claimed equal. Its level objective is the level's truncated least squares plus a weight
on the directions it leaves free; with no inequality active it returns the pinv answer.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from solvers.cascade_inequality import InequalityCascade
from solvers.cascade_projector import ProjectorCascade
from solvers.pinv_kernel import level_scale, unit_scale
from solvers.qp import make_backend
from solvers.qp.base import QPProblem, QPStatus, check
from stc.errors import ConfigError, InputValueError
from stc.hierarchy import Capabilities, Hierarchy, Solution, Status
from stc.hierarchy_check import check_hierarchy, verify
from stc.rank import check_rtol, truncated_svd
from stc.validate import bool_option, int_option, real_option

FORMS = ("reduced", "frozen")


class CascadeResolver:
    """Cascade of per-level QPs on one backend.

    Args:
        backend: QP backend name (see ``solvers.qp.available()``).
        rtol: the truncation tolerance, identical in meaning to the pinv resolver's.
        form: ``"reduced"`` (null-space coordinates) or ``"frozen"`` (stacked frozen rows).
        qp_native: pose active switching rows as inequalities (a different controller).
        accuracy: acceptance tolerance of each QP answer; defaults to the backend's declared one.
        max_iter: bound of the active-set loop of a hierarchy with inequality rows
            (:mod:`solvers.cascade_inequality`); ``None``: by the rows, as the pinv's.
        unit_rows: scale each kept row of a level's QP to unit norm by its own power of two
            (:func:`solvers.cascade_kernel.unit_rows`) instead of one factor per level: the
            equality cascade that polishes inequality rows sets it (at ``rtol = 0`` nothing
            bounds the condition of a level's rows; the QPs are the same problems to the bit).
    """

    #: every form, the QP-native variant (every backend takes inequality rows), a hierarchy's
    #: inequality rows (solvers/cascade_inequality.py; not in the QP-native variant, which
    #: poses switching rows only: an instance with ``qp_native`` declares that), not compiled
    capabilities = Capabilities(
        forms=FORMS, qp_native=True, inequalities=True, inequality_rows=True
    )

    def __init__(
        self,
        backend: str,
        rtol: float = 1e-2,
        form: str = "reduced",
        qp_native: bool = False,
        accuracy: float | None = None,
        max_iter: int | None = None,
        unit_rows: bool = False,
    ):
        rtol = check_rtol(rtol)
        self.unit_rows = bool_option("resolver.unit_rows", unit_rows)
        if max_iter is not None:
            max_iter = int_option("resolver.max_iter", max_iter, 1)
        self.max_iter = max_iter
        if form not in self.capabilities.forms:
            raise ConfigError(
                "resolver.form", f"must be one of {self.capabilities.forms}, got {form!r}"
            )
        qp_native = bool_option("resolver.qp_native", qp_native)  # "no" is truthy, not False
        if accuracy is not None:  # 0 would accept no answer; NaN every answer
            accuracy = real_option("resolver.accuracy", accuracy, 0.0, 1.0, lo_open=True)
        self.backend = make_backend(backend)
        self.rtol = rtol
        self.form = form
        self.qp_native = qp_native
        self.accuracy = float(accuracy if accuracy is not None else self.backend.accuracy)
        self.name = f"cascade:{self.backend.name}" + (":native" if qp_native else "")
        self._states: dict[int, object] = {}  # one backend state per level: warm starts
        self._projector = ProjectorCascade(self) if form == "reduced" and not qp_native else None
        # the points of its active-set loop: this backend's equality cascade on the compressed
        # rows, which the rank decision has already made (rtol = 0), each QP row at unit norm
        polisher = lambda: CascadeResolver(  # noqa: E731
            backend, 0.0, form, accuracy=self.accuracy, unit_rows=True
        )
        self._inequality = None if qp_native else InequalityCascade(self, polisher)
        if qp_native:  # this instance's capabilities
            self.capabilities = dataclasses.replace(self.capabilities, inequality_rows=False)

    def solve(self, hierarchy: Hierarchy) -> Solution:
        check_hierarchy(
            hierarchy, self.name
        )  # not a Hierarchy, or arrays changed since the Task was built
        if hierarchy.has_inequalities:
            return self._solve_inequalities(hierarchy)
        try:
            if self._projector is not None:
                solution = self._projector.solve(hierarchy)
                if solution is not None:
                    return solution
            return self._solve_general(hierarchy)
        except np.linalg.LinAlgError:  # a NaN written into a task after construction
            verify(hierarchy)  # raises NonFiniteError naming it
            raise

    def _solve_inequalities(self, hierarchy: Hierarchy) -> Solution:
        """Inequality rows: native level QPs, then the polish (solvers/cascade_inequality.py)."""
        if self._inequality is None:
            raise InputValueError(
                f"{self.name}: the hierarchy has inequality rows and the QP-native variant "
                "poses switching rows only (capabilities: inequality_rows is False); use "
                "qp_native = false"
            )
        try:
            return self._inequality.solve(hierarchy)
        except np.linalg.LinAlgError:
            verify(hierarchy)
            raise

    def _solve_general(self, hierarchy: Hierarchy) -> Solution:
        """Every form and variant, on a null-space basis from numpy's SVD."""
        t0 = time.perf_counter()
        n = hierarchy.n
        x = np.zeros(n)
        Z = np.eye(n)  # basis of the space left free by the levels above
        frozen_C: list[np.ndarray] = []  # frozen form: compressed rows
        frozen_d: list[np.ndarray] = []  # and their optimal values
        G_all, h_all = np.zeros((0, n)), np.zeros(0)  # QP-native: inequalities kept below
        ranks, worst, iters = [], 0.0, 0
        for i, level in enumerate(hierarchy.levels):
            if self.qp_native:
                A, b, G, h = level.split()
                G, h = _unit_rows(G, h)  # a hard row's feasible set ignores its row's scale
                G_all, h_all = np.vstack([G_all, G]), np.concatenate([h_all, h])
            else:
                A, b = level.stacked()
            cs = level_scale(A)  # a power of two where the squares would over- or underflow
            if cs != 1.0:
                A, b = A * cs, b * cs
            svd = truncated_svd(A @ Z, self.rtol, np.linalg.norm(A), full=True)
            ranks.append(svd.rank)
            if svd.rank == 0 and not (self.qp_native and G_all.shape[0]):
                Z = Z @ svd.Vt_null.T
                continue
            problem, lift = self._level_problem(A, b, x, Z, svd, frozen_C, frozen_d, G_all, h_all)
            result, self._states[i] = self.backend.solve(problem, self._states.get(i))
            verdict = check(problem, result, self.accuracy)
            if not verdict[0]:  # indexed, not unpacked: an accepted verdict has its accuracy
                return self._failure(hierarchy, x, i, verdict[1], result, ranks, t0)
            acc = verdict[2]
            worst = max(worst, acc.primal, acc.dual or 0.0)
            iters += result.iterations or 0
            x = lift(result.x)
            if self.form == "frozen" and svd.rank:
                # 'A_j x = A_j x_j*' compressed by the rank decision, its rows at unit scale
                C = problem.A[-svd.rank :] if self.unit_rows else svd.U.T @ A * unit_scale(svd.s[0])
                frozen_C.append(C)
                frozen_d.append(C @ x)
            Z = Z @ svd.Vt_null.T
        return Solution(
            x=x,
            status=Status.SOLVED,
            level_residuals=hierarchy.residuals(x),
            level_ranks=tuple(ranks),
            active_rows=tuple(lv.active_switching_rows() for lv in hierarchy.levels),
            solve_time_s=time.perf_counter() - t0,
            extras={"accuracy": worst, "iterations": iters, "backend": self.backend.name},
        )

    def _level_problem(self, A, b, x, Z, svd, frozen_C, frozen_d, G_all, h_all):
        """The level's QP, equilibrated, and the map from its variables back to ``x``.

        Every QP is handed to the backend at order 1 (a backend's tolerances are absolute): the
        level's rows by one power-of-two factor (their largest singular value ``s_0``: one factor
        per level keeps the optimal set), its variable by another (``alpha``, the answer's
        expected size), so that the scaled problem is the same problem to the last bit and
        :func:`solvers.qp.base.check` judges it relative to the level's own scale.
        """
        k = Z.shape[1]
        r = b - A @ x
        # one power of two per kept row: the level's largest singular value's, or with
        # unit_rows each row's own (CascadeResolver); a scalar's product, bitwise, either way
        if self.unit_rows or not svd.rank:
            row = np.array([unit_scale(v) for v in svd.s], dtype=float)
        else:
            row = np.full(svd.rank, unit_scale(svd.s[0]))
        if self.qp_native:
            # min ||M_r z - r||^2 + w ||V_null^T z||^2  s.t.  G (x + Z z) <= h, with M_r the
            # level's rows truncated by the same rank decision: without an active inequality
            # the answer is the equality cascade's (the pinv step), and the directions the level
            # leaves free are weighted like its weakest kept one (P stays well conditioned;
            # a plain ridge on every direction biased the kept ones and tripped OSQP's
            # infeasibility test).
            Vr, s = svd.Vt.T, svd.s
            w = (self.rtol * s[0]) ** 2 if svd.rank else 1.0
            P = (Vr * s**2) @ Vr.T + w * (svd.Vt_null.T @ svd.Vt_null)
            q = -Vr @ (s * (svd.U.T @ r))
            # the objective divided by the geometric mean of P's extreme eigenvalues (its
            # minimiser is kept), so that they straddle 1: divided by s_0^2, a weight
            # w = (rtol s_0)^2 fell under OSQP's and PIQP's absolute dual-infeasibility tests;
            # divided by w, a well-conditioned P went to ~1e2 and stalled OSQP
            lam_min = min(s[-1] ** 2, w if svd.Vt_null.shape[0] else np.inf) if svd.rank else w
            lam_max = s[0] ** 2 if svd.rank else w
            obj = unit_scale(np.sqrt(lam_max * lam_min)) if lam_min > 0 else 1.0
            P, q = P * obj, q * obj
            var = unit_scale(np.abs(q).max()) if k else 1.0  # z = u / var, |u| ~ 1
            G, h = _unit_rows(G_all @ Z / var, h_all - G_all @ x)
            problem = QPProblem(P, q * var, *_no_rows(k), G, h)
            return problem, lambda u: x + Z @ (np.asarray(u) / var)
        if self.form == "reduced":
            C = svd.U.T @ (A @ Z) * row[:, None]
            d = svd.U.T @ r * row
            var = unit_scale(np.abs(d).max())
            problem = QPProblem(np.eye(k), np.zeros(k), C, d * var, *_no_rows(k))
            return problem, lambda u: x + Z @ (np.asarray(u) / var)
        n = A.shape[1]
        if self.unit_rows:
            # the level's rows on the set the frozen rows above leave (x = x_{i-1} + Z z):
            # S V^T Z^T x = U^T (b - A x_{i-1}) + S V^T Z^T x_{i-1}. Its rows Z V_r, orthogonal
            # to each other and to the frozen rows above (their span is Z's complement), keep
            # the stack's condition below 2; U_r^T A itself has the part outside Z, of size
            # ||A|| / s_k against s_k inside: the stack's condition up to 1e5 at rtol = 0
            SVZ = (svd.s[:, None] * svd.Vt) @ Z.T
            C_level = SVZ * row[:, None]
            d_level = (svd.U.T @ r + SVZ @ x) * row
        else:
            C_level, d_level = svd.U.T @ A * row[:, None], svd.U.T @ b * row
        C = np.vstack([*frozen_C, C_level])
        # the level's optimal residual, compressed; every block at unit row scale
        d = np.concatenate([*frozen_d, d_level])
        var = unit_scale(np.abs(d).max())
        problem = QPProblem(np.eye(n), np.zeros(n), C, d * var, *_no_rows(n))
        return problem, lambda u: np.asarray(u) / var

    def _failure(self, hierarchy, x, level, reason, result, ranks, t0) -> Solution:
        """Keep the higher levels' answer when a lower level fails; NaN when nothing is kept."""
        verify(hierarchy)  # an Inf written into a task after construction: named, not reported
        if level == 0:
            status = Status.INFEASIBLE if result.status == QPStatus.INFEASIBLE else Status.FAILED
            if result.x is not None and result.status not in (QPStatus.INFEASIBLE, QPStatus.FAILED):
                status = Status.INACCURATE
            x = np.full(hierarchy.n, np.nan)  # never a silent zero command
        else:
            status = Status.DEGRADED
        ranks = tuple(ranks) + (0,) * (len(hierarchy) - len(ranks))
        return Solution(
            x=x,
            status=status,
            level_residuals=hierarchy.residuals(np.nan_to_num(x)),
            level_ranks=ranks,
            active_rows=tuple(lv.active_switching_rows() for lv in hierarchy.levels),
            solve_time_s=time.perf_counter() - t0,
            failed_level=level,
            message=f"{self.name} level {level}: {reason}",
            extras={"raw_status": result.raw_status, "backend": self.backend.name},
        )

    def __repr__(self) -> str:
        return f"CascadeResolver({self.name!r}, rtol={self.rtol}, form={self.form!r})"


def _no_rows(k: int) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros((0, k)), np.zeros(0)


def _unit_rows(G: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G x <= h`` with each row scaled by the power of two that brings its norm to order 1:
    the same feasible set, and a backend's absolute feasibility tolerance becomes relative."""
    if not G.shape[0]:
        return G, h
    c = np.array([unit_scale(v) for v in np.abs(G).max(axis=1)])
    return G * c[:, None], h * c
