"""DAQP (dual active-set) through ``daqp.Model``, set up once per shape and updated after.

DAQP's form is ``min 1/2 x^T H x + f^T x  s.t.  blower <= A x <= bupper`` with a per-row ``sense``
flag (5 = equality). Equalities and inequalities are stacked ``[A; G]``; the multipliers ``lam``
come in our sign convention (``H x + f + A^T lam = 0``, positive on an active upper bound), so
they split into our ``y`` and ``z``.

The state maps each problem shape to a :class:`_Workspace`: a ``daqp.Model`` whose settings are
set once, with its own constraint, bound and sense arrays. A later problem of that shape is sent
through ``Model.update`` (the same factorisation as the one-shot ``daqp.solve``, whose keyword
settings alone cost ~3 us a call). The first problem of a shape is solved one-shot and the shape
only recorded: a Model's setup and release cost more than it saves on a shape that never comes
back (a cascade's random test draws), while a control loop's levels repeat theirs every tick.

An equality-only problem's C-contiguous writable float64 ``A`` and ``b`` are handed over without
a copy (daqp copies what it keeps into its workspace). ``H`` and ``f`` are re-sent unless they
are the very read-only arrays sent last time (the cascade's constant ``P = I``, ``q = 0``):
read-only data cannot have changed in between, and re-sending ``H`` costs a refactorisation.
"""

from __future__ import annotations

from typing import Any

import daqp
import numpy as np

from solvers.qp.base import GIVEN, QPProblem, QPResult, QPStatus

_EQUALITY = 5  # daqp's sense flag for "immutable active": an equality row
_STATUS = {
    1: (QPStatus.SOLVED, "optimal"),
    2: (QPStatus.INACCURATE, "soft optimal"),  # only with soft constraints, which are never posed
    -1: (QPStatus.INFEASIBLE, "infeasible"),
    -2: (QPStatus.FAILED, "cycling"),
    -3: (QPStatus.INFEASIBLE, "unbounded"),
    -4: (QPStatus.MAX_ITER, "iteration limit"),
    -5: (QPStatus.FAILED, "nonconvex (H not positive definite)"),
    # Not a certificate: also raised for consistent equality rows that are linearly dependent up
    # to round-off (65 of 300 badly scaled draws at primal_tol 1e-12, 14 at 1e-10).
    -6: (
        QPStatus.FAILED,
        "overdetermined initial working set (dependent or inconsistent equalities)",
    ),
    -7: (QPStatus.MAX_ITER, "time limit"),
}
_RAW = {flag: f"{flag}: {text}" for flag, (_, text) in _STATUS.items()}
_GIVEN = GIVEN
_MAX_SHAPES = 16  # workspaces kept per state; a cascade level sees a handful of ranks


_F64 = np.dtype(np.float64)


def _own(a: np.ndarray) -> bool:
    """Whether daqp can take ``a`` as it is (its buffers must be writable C-contiguous floats)."""
    flags = a.flags
    return a.dtype is _F64 and flags.c_contiguous and flags.writeable


class _Workspace:
    """A ``daqp.Model`` for one shape ``(n, m_eq, m_in)``, with its own data arrays."""

    __slots__ = ("model", "H", "f", "C", "upper", "lower", "sense", "P_sent", "q_sent", "taken")

    def __init__(self, problem: QPProblem, settings: dict):
        n, m_eq, m_in = problem.shape_key
        self.H = np.array(problem.P, dtype=float, order="C")
        self.f = np.array(problem.q, dtype=float)
        self.C = np.empty((m_eq + m_in, n))
        self.upper = np.empty(m_eq + m_in)
        self.lower = np.full(m_eq + m_in, -np.inf)
        self.sense = np.concatenate([np.full(m_eq, _EQUALITY), np.zeros(m_in)]).astype(np.intc)
        self.P_sent, self.q_sent = problem.P, problem.q
        # the last (A, b) handed over without a copy
        self.taken: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        C, upper, lower = self._rows(problem)
        self.model = daqp.Model()
        current = self.model.settings  # before setup: setup factorises H under these settings
        current.update(settings)
        self.model.settings = current
        flag, _ = self.model.setup(self.H, self.f, C, upper, lower, self.sense)
        if flag < 0:  # the model is not set up; the flag says why (e.g. -5: H not PD)
            raise _SetupFailed(int(flag))

    def _rows(self, problem: QPProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``[A; G]``, upper and lower bounds, without a copy where daqp can take the arrays."""
        A, b = problem.A, problem.b
        if problem.G.shape[0] == 0:
            taken_A, taken_b = self.taken
            if (A is taken_A and b is taken_b) or (_own(A) and _own(b)):
                self.taken = (A, b)  # dtype and layout are fixed for an array object
                return A, b, b
        m_eq = A.shape[0]
        self.C[:m_eq] = A
        self.C[m_eq:] = problem.G
        self.upper[:m_eq] = b
        self.upper[m_eq:] = problem.h
        self.lower[:m_eq] = b
        return self.C, self.upper, self.lower

    def update(self, problem: QPProblem) -> int:
        """Send ``problem``'s data; daqp's flag (negative: the update failed)."""
        P, q = problem.P, problem.q
        H = f = None
        if P is not self.P_sent or P.flags.writeable:
            self.H[:] = P
            H, self.P_sent = self.H, P
        if q is not self.q_sent or q.flags.writeable:
            self.f[:] = q
            f, self.q_sent = self.f, q
        if self.C.shape[0] == 0:  # no rows: daqp's update would index the empty buffers
            return int(self.model.update(H=H, f=f)) if H is not None or f is not None else 0
        C, upper, lower = self._rows(problem)
        return self.model.update(H, f, C, upper, lower)


class _SetupFailed(Exception):
    def __init__(self, flag: int):
        super().__init__(flag)
        self.flag = flag


class Backend:
    """DAQP backend.

    Args:
        primal_tol: largest constraint violation accepted (the default 1e-6 is loose; much
            tighter than 1e-10 makes daqp call round-off in dependent equality rows an
            inconsistency).
        iter_limit: active-set iteration limit.
    """

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-10, iter_limit: int = 10_000):
        self.tolerances = {
            "primal_tol": primal_tol,
            "dual_tol": 1e-12,
            "zero_tol": 1e-14,
            "iter_limit": iter_limit,
            # No proximal regularisation: a PSD Hessian is reported ("nonconvex") instead of being
            # regularised, since the cascade always poses a PD one and an error is informative.
            "eps_prox": 0.0,
        }
        self.accuracy = 1e-9

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]:
        """Solve ``problem``; ``state`` maps shapes to their :class:`_Workspace`."""
        key = problem.shape_key
        spaces = state if state is not None else {}
        ws = spaces.get(key)
        try:
            if ws is None:
                if len(spaces) >= _MAX_SHAPES:
                    spaces.clear()
                if key not in spaces:  # a shape seen for the first time: one-shot
                    spaces[key] = None
                    return self._one_shot(problem), spaces
                ws = _Workspace(problem, self.tolerances)
                spaces[key] = ws
            else:
                flag = ws.update(problem)
                if flag < 0:
                    del spaces[key]  # a half-updated model is not reused
                    return _status_only(flag), spaces
            x, _, flag, info = ws.model.solve()
        except _SetupFailed as exc:
            return _status_only(exc.flag), spaces
        except Exception as exc:  # daqp raises ValueError/TypeError on bad buffers
            spaces.pop(key, None)
            return QPResult(x=None, status=QPStatus.FAILED, raw_status=str(exc)), spaces
        return _result(key, x, flag, info), spaces  # Model.solve returns copies: x, lam are ours

    def _one_shot(self, problem: QPProblem) -> QPResult:
        """``daqp.solve`` on freshly stacked data (no state)."""
        key = problem.shape_key
        _, m_eq, m_in = key
        C = np.ascontiguousarray(np.vstack([problem.A, problem.G]), dtype=float)
        upper = np.concatenate([problem.b, problem.h]).astype(float)
        lower = np.concatenate([problem.b, np.full(m_in, -np.inf)]).astype(float)
        sense = np.concatenate([np.full(m_eq, _EQUALITY), np.zeros(m_in)]).astype(np.intc)
        H = np.array(problem.P, dtype=float, order="C")  # writable: daqp takes no read-only data
        x, _, flag, info = daqp.solve(
            H, np.array(problem.q, dtype=float), C, upper, lower, sense, **self.tolerances
        )
        return _result(key, x, flag, info)


def _result(key: tuple[int, int, int], x: np.ndarray, flag: int, info: dict) -> QPResult:
    """A :class:`QPResult` from daqp's outputs (``x`` and ``info["lam"]`` owned by the caller)."""
    status = _STATUS.get(flag, _UNKNOWN)[0]
    if status not in _GIVEN:
        return _status_only(flag)
    lam = info["lam"]
    m_eq = key[1]
    y = lam if key[2] == 0 else lam[:m_eq]
    return QPResult(x, status, _RAW[flag], y, lam[m_eq:], info["iterations"])


_UNKNOWN = (QPStatus.FAILED, "unknown exit flag")


def _status_only(flag: int) -> QPResult:
    """The result of a call that gave no answer: the flag says why."""
    status = _STATUS.get(flag, _UNKNOWN)[0]
    return QPResult(None, status, _RAW.get(flag, f"{flag}: unknown exit flag"))
