"""PIQP (proximal interior point) through its direct dense API, set up once per shape.

PIQP's form is ``min 1/2 x^T P x + c^T x  s.t.  A x = b,  h_l <= G x <= h_u`` with multipliers
``y`` and ``z_u``, ``z_l >= 0`` such that ``P x + c + A^T y + G^T (z_u - z_l) = 0``. We give no
lower bound, so ``z_l`` is zero and our ``z`` is ``z_u - z_l``.

The matrices must be Fortran-ordered (PIQP binds Eigen's column-major matrices without a copy).
``P`` and ``c`` are not re-sent when they are the very read-only arrays sent last time (the
cascade's constant ``P``, ``q``): read-only data cannot have changed in between. Setup, update
and the cold start after a failure (PIQP raises ``ValueError`` on inconsistent dimensions):
:mod:`solvers.qp.warm`.
"""

from __future__ import annotations

import numpy as np
import piqp

from solvers.qp.base import QPProblem, QPResult, QPStatus
from solvers.qp.warm import Sent, WarmStarted

_S = piqp.Status
_STATUS = {
    _S.PIQP_SOLVED: QPStatus.SOLVED,
    _S.PIQP_MAX_ITER_REACHED: QPStatus.MAX_ITER,
    _S.PIQP_PRIMAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _S.PIQP_DUAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _S.PIQP_NUMERICS: QPStatus.FAILED,
    _S.PIQP_UNSOLVED: QPStatus.FAILED,
    _S.PIQP_INVALID_SETTINGS: QPStatus.FAILED,
}


def _f(M: np.ndarray) -> np.ndarray:
    return np.asfortranarray(M, dtype=float)


class Backend(WarmStarted):
    """PIQP dense backend.

    Args:
        eps: absolute and relative stopping tolerance (primal and dual residuals).
        max_iter: interior-point iteration limit (the default 250 is raised for tight ``eps``).
    """

    name = "piqp"

    def __init__(self, eps: float = 1e-12, max_iter: int = 500):
        self.tolerances = {
            "eps_abs": eps,
            "eps_rel": eps,
            "eps_duality_gap_abs": eps,
            "eps_duality_gap_rel": eps,
            "max_iter": max_iter,
            "verbose": False,
        }
        self.accuracy = 1e-9

    def _data(self, problem: QPProblem) -> dict:
        return {
            "A": _f(problem.A),
            "b": np.asarray(problem.b, dtype=float),
            "G": _f(problem.G),
            "h_u": np.asarray(problem.h, dtype=float),
        }

    def _setup(self, problem: QPProblem, data: dict) -> tuple[piqp.DenseSolver, Sent]:
        solver = piqp.DenseSolver()
        for key, value in self.tolerances.items():
            setattr(solver.settings, key, value)
        P, q = problem.P, problem.q
        solver.setup(P=_f(P), c=np.asarray(q, dtype=float), **data)
        return solver, Sent(P, q)

    def _update(self, solver: piqp.DenseSolver, problem: QPProblem, data: dict, sent: Sent):
        P, q = problem.P, problem.q
        new_P, new_q = sent.changed(P, q)
        if new_P:
            data["P"] = _f(P)
        if new_q:
            data["c"] = np.asarray(q, dtype=float)
        solver.update(**data)

    def _run(self, solver: piqp.DenseSolver, problem: QPProblem):
        return solver.solve()

    def _result(self, solver: piqp.DenseSolver, status_raw, problem: QPProblem) -> QPResult:
        res = solver.result
        status = _STATUS.get(status_raw, QPStatus.FAILED)
        given = status in (QPStatus.SOLVED, QPStatus.MAX_ITER)
        return QPResult(
            x=np.array(res.x) if given else None,
            status=status,
            raw_status=status_raw.name,
            y=np.array(res.y) if given else None,
            z=np.array(res.z_u) - np.array(res.z_l) if given else None,
            iterations=int(res.info.iter),
        )
