"""OSQP (v1.x) through its own Python API, set up once per shape and updated in place after.

OSQP's form is ``min 1/2 x^T P x + q^T x  s.t.  l <= C x <= u``: equalities are rows with
``l = u`` and inequalities rows with ``l = -inf``, stacked ``C = [A; G]``. Its multiplier ``y``
follows our sign convention (``P x + q + C^T y = 0``, positive on an active upper bound), so it
splits into our ``y`` and ``z``.

The data is dense, so the sparse matrices are given a *full* pattern (every entry stored, zeros
included): the pattern then depends on the shape only and ``update(Px=..., Ax=...)`` is always
legal, whatever entries happen to be zero this tick. ``P`` and ``q`` are not re-sent when they are
the very read-only arrays sent last time (the cascade's constant ``P``, ``q``): read-only data
cannot have changed in between (:class:`solvers.qp.warm.Sent`). An equality-only problem's rows
go over without stacking. Setup, update and the cold start after a failure: :mod:`solvers.qp.warm`.
"""

from __future__ import annotations

import contextlib

import numpy as np
import osqp
import scipy.sparse as sp

from solvers.qp._stdout import c_stdout_silenced
from solvers.qp.base import GIVEN, QPProblem, QPResult, QPStatus
from solvers.qp.osqp_settings import TIGHT_SETTINGS
from solvers.qp.warm import Sent, WarmStarted

_S = osqp.SolverStatus
_STATUS = {
    _S.OSQP_SOLVED: QPStatus.SOLVED,
    _S.OSQP_SOLVED_INACCURATE: QPStatus.INACCURATE,
    _S.OSQP_PRIMAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _S.OSQP_PRIMAL_INFEASIBLE_INACCURATE: QPStatus.INFEASIBLE,
    _S.OSQP_DUAL_INFEASIBLE: QPStatus.INFEASIBLE,
    _S.OSQP_DUAL_INFEASIBLE_INACCURATE: QPStatus.INFEASIBLE,
    _S.OSQP_MAX_ITER_REACHED: QPStatus.MAX_ITER,
    _S.OSQP_TIME_LIMIT_REACHED: QPStatus.MAX_ITER,
}


def _full_csc(M: np.ndarray, upper: bool = False) -> sp.csc_matrix:
    """``M`` as CSC with every (upper-triangular, if ``upper``) entry stored, zeros included."""
    rows, cols = M.shape
    if upper:
        idx = [np.arange(j + 1) for j in range(cols)]
    else:
        idx = [np.arange(rows) for _ in range(cols)]
    indices = np.concatenate(idx) if cols else np.zeros(0, dtype=np.int64)
    indptr = np.concatenate([[0], np.cumsum([len(i) for i in idx])]).astype(np.int64)
    data = _values(M, upper)
    return sp.csc_matrix((data, indices, indptr), shape=M.shape)


_TRIL: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # n -> np.tril_indices(n), made once


def _values(M: np.ndarray, upper: bool = False) -> np.ndarray:
    """The stored values of :func:`_full_csc`, in its (column-major) order."""
    if upper:
        n = M.shape[0]
        idx = _TRIL.get(n)
        if idx is None:
            idx = _TRIL[n] = np.tril_indices(n)
        return M.T[idx].astype(float)
    return np.asarray(M, dtype=float).ravel(order="F")


class Backend(WarmStarted):
    """OSQP backend with tight tolerances and solution polishing.

    Args:
        eps: absolute and relative stopping tolerance (the defaults, 1e-3, are far too loose).
        max_iter: ADMM iteration limit.
    """

    name = "osqp"

    def __init__(self, eps: float = 1e-11, max_iter: int = 100_000):
        self.tolerances = {
            **TIGHT_SETTINGS,
            "eps_abs": eps,
            "eps_rel": eps,
            "max_iter": max_iter,
            "check_termination": 5,
            "warm_starting": True,  # from the previous answer, kept in the solver object
            "verbose": False,
        }
        self.accuracy = 1e-9

    def _data(self, problem: QPProblem):
        """``C = [A; G]`` and its bounds (equalities only: ``l = u = b``, no stacking)."""
        m_in = problem.G.shape[0]
        if m_in:
            C = np.vstack([problem.A, problem.G])
            lower = np.concatenate([problem.b, np.full(m_in, -np.inf)])
            upper = np.concatenate([problem.b, problem.h])
            return C, lower, upper
        return problem.A, problem.b, problem.b

    def _setup(self, problem: QPProblem, data) -> tuple[osqp.OSQP, Sent]:
        C, lower, upper = data
        solver = osqp.OSQP()
        solver.setup(
            _full_csc(problem.P, upper=True),
            problem.q,
            _full_csc(C),
            lower,
            upper,
            **self.tolerances,
        )
        return solver, Sent(problem.P, problem.q)

    def _update(self, solver: osqp.OSQP, problem: QPProblem, data, sent: Sent) -> None:
        C, lower, upper = data
        new_P, new_q = sent.changed(problem.P, problem.q)
        values = {"Ax": _values(C), "l": lower, "u": upper}
        if new_P:
            values["Px"] = _values(problem.P, upper=True)
        if new_q:
            values["q"] = problem.q
        solver.update(**values)

    def _run(self, solver: osqp.OSQP, problem: QPProblem):
        # Polishing prints to fd 1 when no row is active; equality rows always are, so only
        # problems without equalities need the (cheap, but not free) redirection.
        quiet = c_stdout_silenced() if problem.A.shape[0] == 0 else contextlib.nullcontext()
        with quiet:
            return solver.solve(raise_error=False)

    def _result(self, solver: osqp.OSQP, res, problem: QPProblem) -> QPResult:
        m_eq = problem.A.shape[0]
        info = res.info
        status = _STATUS.get(info.status_val, QPStatus.FAILED)
        given = status in GIVEN
        return QPResult(
            x=np.array(res.x) if given else None,
            status=status,
            raw_status=str(info.status),
            y=np.array(res.y[:m_eq]) if given else None,
            z=np.array(res.y[m_eq:]) if given else None,
            iterations=int(info.iter),
            extras={"status_polish": int(info.status_polish)},
        )
