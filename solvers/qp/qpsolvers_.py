"""The generic path: any solver qpsolvers knows, through ``qpsolvers.solve_problem``.

qpsolvers' form is ours (``G x <= h``, ``A x = b``) and so is its multiplier convention
(``P x + q + G^T z + A^T y = 0``, ``z >= 0``), so ``y`` and ``z`` pass through. qpsolvers builds
the solver afresh on every call: no state, no warm start. It is the reference path, not the fast
one; the direct backends (``proxsuite``, ``osqp``, ...) are.

Each solver gets tight settings of its own (:data:`SETTINGS`); a solver missing from that table
is not offered, since its defaults would be too loose to trust.
"""

from __future__ import annotations

import contextlib
import warnings
from typing import Any

import numpy as np
import qpsolvers

from solvers.qp._stdout import c_stdout_silenced
from solvers.qp.base import QPProblem, QPResult, QPStatus
from solvers.qp.osqp_settings import TIGHT_SETTINGS as OSQP_SETTINGS

#: tight settings per qpsolvers solver name (passed as keyword arguments to the solver)
SETTINGS: dict[str, dict] = {
    "clarabel": {
        "tol_feas": 1e-12,
        "tol_gap_abs": 1e-12,
        "tol_gap_rel": 1e-12,
        "tol_ktratio": 1e-10,
        "max_iter": 500,
    },
    "daqp": {"primal_tol": 1e-10, "dual_tol": 1e-12, "iter_limit": 10_000, "eps_prox": 0.0},
    "osqp": dict(OSQP_SETTINGS),
    "piqp": {
        "eps_abs": 1e-12,
        "eps_rel": 1e-12,
        "eps_duality_gap_abs": 1e-12,
        "eps_duality_gap_rel": 1e-12,
        "max_iter": 500,
        "backend": "dense",
    },
    # qpsolvers' proxqp entry point exposes no eps_dual_inf: the false dual-infeasibility flag
    # that the direct "proxsuite" backend switches off cannot be switched off here.
    "proxqp": {"eps_abs": 1e-12, "eps_rel": 1e-13, "max_iter": 10_000, "backend": "dense"},
    "quadprog": {},  # no settings: exact up to round-off
}

_ACCURACY = {name: 1e-9 for name in SETTINGS}
_PRINTS_WITHOUT_EQUALITIES = {"osqp"}  # see solvers.qp._stdout
_LSQR_WHEN_UNCONSTRAINED = {"clarabel"}  # qpsolvers bypasses these solvers without constraints


def _writable(a):
    """``a``, or a copy of it when read-only: some solvers (daqp, quadprog) take their data as
    Cython memoryviews, which refuse read-only buffers (the cascade sends its constants so)."""
    return np.array(a) if isinstance(a, np.ndarray) and not a.flags.writeable else a


class Backend:
    """One qpsolvers solver.

    Args:
        solver: the qpsolvers name (``"clarabel"``, ``"osqp"``, ...); must be in :data:`SETTINGS`.
    """

    def __init__(self, solver: str):
        if solver not in SETTINGS:
            raise KeyError(f"no tight settings known for qpsolvers solver {solver!r}")
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        self.tolerances = dict(SETTINGS[solver])
        self.accuracy = _ACCURACY[solver]

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]:
        """Solve ``problem`` from scratch; ``state`` is returned unchanged."""
        n, m_eq, m_in = problem.shape_key
        G, h = (problem.G, problem.h) if m_in else (None, None)
        if self.solver in _LSQR_WHEN_UNCONSTRAINED and m_eq + m_in == 0:
            # qpsolvers would hand an unconstrained QP to SciPy's LSQR (~1e-10 accurate) instead
            # of the solver; the vacuous row 0 x <= 1 keeps the solver in charge.
            G, h = np.zeros((1, n)), np.ones(1)
        qp = qpsolvers.Problem(
            P=_writable(problem.P),
            q=_writable(problem.q),
            G=_writable(G),
            h=_writable(h),
            A=_writable(problem.A) if m_eq else None,
            b=_writable(problem.b) if m_eq else None,
        )
        quiet = (
            c_stdout_silenced()
            if self.solver in _PRINTS_WITHOUT_EQUALITIES and m_eq == 0
            else contextlib.nullcontext()
        )
        try:
            # qpsolvers warns on every unsuccessful solve; the status says it already.
            with warnings.catch_warnings(), quiet:
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(
                    qp, solver=self.solver, verbose=False, **self.tolerances
                )
        except Exception as exc:  # qpsolvers re-raises solver errors as its own exceptions
            return QPResult(x=None, status=QPStatus.FAILED, raw_status=str(exc)), state
        raw = _raw_status(sol)
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            # qpsolvers folds every failure into found=False; an iterate might still be there but
            # it cannot be told apart from a certificate of infeasibility, so none is returned.
            low = raw.lower()
            status = (
                QPStatus.INFEASIBLE
                if "infeas" in low
                else QPStatus.MAX_ITER
                if "max_iter" in low
                else QPStatus.FAILED
            )
            return QPResult(x=None, status=status, raw_status=raw), state
        result = QPResult(
            x=np.array(sol.x, dtype=float),
            status=QPStatus.SOLVED,
            raw_status=raw,
            y=_duals(sol.y, m_eq),
            z=_duals(sol.z, m_in),
        )
        return result, state


def _raw_status(sol: qpsolvers.Solution) -> str:
    """The solver's own status, dug out of ``Solution.extras`` (each solver puts it elsewhere)."""
    extras = sol.extras or {}
    info = extras.get("info")
    for candidate in (extras.get("status"), getattr(info, "status", None)):
        if candidate is not None:
            return str(candidate)
    return "found" if sol.found else "not found"


def _duals(values: np.ndarray | None, rows: int) -> np.ndarray | None:
    """Multipliers as an array; qpsolvers gives ``None`` both for "no rows" and "not computed"."""
    if rows == 0:  # quadprog via qpsolvers reports one phantom multiplier when there are no rows
        return np.zeros(0)
    if values is None or np.size(values) != rows:
        return None
    return np.asarray(values, dtype=float).reshape(rows)
