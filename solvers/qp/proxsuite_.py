"""ProxQP (proxsuite) through its direct dense API, built once per shape and warm-started after.

ProxQP's form is ours: ``min 1/2 x^T H x + g^T x  s.t.  A x = b,  l <= C x <= u`` with the
multipliers in our sign convention (``H x + g + A^T y + C^T z = 0``), so ``y`` and ``z`` are passed
through. The lower bound of every row of ``C`` is "minus infinity", which ProxQP takes to be any
value below ``-1e20``; that array is made once per shape. ``H`` and ``g`` are not re-sent when
they are the very read-only arrays sent last time (the cascade's constant ``P``, ``q``): read-only
data cannot have changed in between. Setup, update and the cold start after a failure (proxsuite
raises ``ValueError``/``RuntimeError`` from C++): :mod:`solvers.qp.warm`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import proxsuite

from solvers.qp.base import QPProblem, QPResult, QPStatus
from solvers.qp.warm import Sent, WarmStarted

_NO_LOWER = -1e20  # proxqp's own threshold for an absent bound
_OUT = proxsuite.proxqp.QPSolverOutput
_STATUS = {
    _OUT.PROXQP_SOLVED: QPStatus.SOLVED,
    _OUT.PROXQP_MAX_ITER_REACHED: QPStatus.MAX_ITER,
    _OUT.PROXQP_PRIMAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _OUT.PROXQP_DUAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _OUT.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: QPStatus.INACCURATE,
    _OUT.PROXQP_NOT_RUN: QPStatus.FAILED,
}


class Backend(WarmStarted):
    """ProxQP dense backend.

    Args:
        eps_abs: absolute stopping tolerance on the primal and dual residuals.
        max_iter: outer iteration limit (the default 10 000 is kept; tight ``eps_abs`` needs
            a few more iterations, not orders of magnitude more).
    """

    name = "proxsuite"

    def __init__(self, eps_abs: float = 1e-12, max_iter: int = 10_000):
        self.tolerances = {
            "eps_abs": eps_abs,
            # A purely absolute 1e-12 is out of reach when |b| ~ 1e3 (it runs to max_iter);
            # the relative part scales it with the data, as base.check does.
            "eps_rel": 1e-13,
            "max_iter": max_iter,
            # The dual-infeasibility test is ||H dx|| <= eps_dual_inf * ||dx|| (scaled); at tight
            # eps_abs it fired falsely on a third of cascade ticks (measured).
            # Our QPs have a PD Hessian, so they are never unbounded: with 0 the test cannot
            # pass (it would need H dx == 0 exactly). Primal infeasibility is still detected.
            "eps_dual_inf": 0.0,
            "verbose": False,
        }
        self.accuracy = 1e-9

    def _setup(self, problem: QPProblem, data) -> tuple[Any, Sent]:
        n, m_eq, m_in = problem.shape_key
        qp = proxsuite.proxqp.dense.QP(n, m_eq, m_in)
        for key, value in self.tolerances.items():
            setattr(qp.settings, key, value)
        # Recompute the Ruiz scaling when the data changes: the matrices change every tick.
        qp.settings.update_preconditioner = True
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        P, q = problem.P, problem.q
        lower = np.full(m_in, _NO_LOWER) if m_in else None  # made once per object
        qp.init(
            H=P,
            g=q,
            A=problem.A if m_eq else None,
            b=problem.b if m_eq else None,
            C=problem.G if m_in else None,
            l=lower,
            u=problem.h if m_in else None,
        )
        return qp, Sent(P, q, lower)

    def _update(self, qp: Any, problem: QPProblem, data, sent: Sent) -> None:
        _, m_eq, m_in = problem.shape_key
        P, q = problem.P, problem.q
        new_H, new_g = sent.changed(P, q)
        qp.update(
            P if new_H else None,
            q if new_g else None,
            problem.A if m_eq else None,
            problem.b if m_eq else None,
            problem.G if m_in else None,
            sent.extra,
            problem.h if m_in else None,
            update_preconditioner=True,
        )

    def _run(self, qp: Any, problem: QPProblem) -> None:
        qp.solve()

    def _result(self, qp: Any, raw, problem: QPProblem) -> QPResult:
        results = qp.results
        info = results.info
        status = _STATUS.get(info.status, QPStatus.FAILED)
        # an iterate worth checking, with its duals
        given = status not in (QPStatus.INFEASIBLE, QPStatus.FAILED)
        return QPResult(
            x=np.array(results.x) if given else None,
            status=status,
            raw_status=str(info.status.name),
            y=np.array(results.y) if given else None,
            z=np.array(results.z) if given else None,
            iterations=int(info.iter),
            extras={"pri_res": float(info.pri_res), "dua_res": float(info.dua_res)},
        )
