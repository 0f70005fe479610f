"""quadprog (Goldfarb-Idnani dual active set) through ``quadprog.solve_qp``.

quadprog's form is ``min 1/2 x^T G x - a^T x  s.t.  C^T x >= b``, the first ``meq`` rows held as
equalities, with multipliers ``lam >= 0`` on the inequalities and ``G x - a - C lam = 0``. Ours
maps to it with ``a = -q``, ``C = [A^T, -G^T]``, ``b = [b, -h]``; then our ``y = -lam[:meq]`` and
``z = lam[meq:]``. quadprog needs ``P`` strictly positive definite and linearly independent
equality rows; it says so by raising ``ValueError``, which is reported as "failed", never raised.

quadprog has no tolerance settings and no warm start: ``tolerances`` is empty on purpose. It
copies every input into Fortran order itself, so the data is handed over as it is (``C = A^T`` is
a view) except where its typed memoryviews refuse it: a read-only array (the cascade's constant
``P`` and ``q``) is copied once and the copy reused while the very same array comes back; that
is all the state holds.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import quadprog

from solvers.qp.base import QPProblem, QPResult, QPStatus


def _usable(a: np.ndarray) -> bool:
    """Whether quadprog's ``double[:]`` memoryviews take ``a`` as it is."""
    return a.dtype is _F64 and a.flags.writeable


_F64 = np.dtype(np.float64)
_UNSET = np.zeros(0)  # _Inputs' stand-ins before the first problem


class _Inputs:
    """Writable stand-ins for read-only ``P`` and ``-q``, kept while the same arrays come back."""

    __slots__ = ("P_src", "P", "q_src", "a")

    def __init__(self):
        # P and a are read only once P_src and q_src are set (with them): never this stand-in
        self.P_src: np.ndarray | None = None
        self.q_src: np.ndarray | None = None
        self.P: np.ndarray = _UNSET
        self.a: np.ndarray = _UNSET

    def hessian(self, P: np.ndarray) -> np.ndarray:
        if P is self.P_src and not P.flags.writeable:
            return self.P
        self.P_src = P
        self.P = P if _usable(P) else np.array(P, dtype=float)
        return self.P

    def linear(self, q: np.ndarray) -> np.ndarray:
        if q is self.q_src and not q.flags.writeable:
            return self.a
        self.q_src = q
        self.a = -np.asarray(q, dtype=float)  # quadprog minimises 1/2 x^T G x - a^T x
        return self.a


class Backend:
    """quadprog backend (no settings: the algorithm is exact up to round-off)."""

    name = "quadprog"

    def __init__(self):
        self.tolerances: dict = {}
        self.accuracy = 1e-9

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]:
        """Solve ``problem``; ``state`` keeps the writable copies of read-only ``P``, ``q``."""
        n, m_eq, m_in = problem.shape_key
        inputs = state if isinstance(state, _Inputs) else _Inputs()
        try:
            if m_in == 0 and _usable(problem.A) and _usable(problem.b):
                C, b = problem.A.T, problem.b  # quadprog copies C into Fortran order itself
            else:
                C = np.hstack([problem.A.T, -problem.G.T]).reshape(n, m_eq + m_in).astype(float)
                b = np.concatenate([problem.b, -problem.h]).astype(float)
            # An empty C trips a buffer check inside quadprog: no constraints means no C at all.
            constraints = (C, b, m_eq) if b.size else ()
            x, _, _, iterations, lam, _ = quadprog.solve_qp(
                inputs.hessian(problem.P), inputs.linear(problem.q), *constraints
            )
        except Exception as exc:
            # Never "infeasible": quadprog's "constraints are inconsistent, no solution" also comes
            # for consistent but linearly dependent equality rows (3 draws in 8, measured), so it
            # is no certificate. "matrix G is not positive definite" is a failure too.
            return QPResult(x=None, status=QPStatus.FAILED, raw_status=str(exc)), inputs
        # x and lam are fresh arrays of quadprog's own
        return QPResult(
            x, QPStatus.SOLVED, "solved", -lam[:m_eq], lam[m_eq:], int(iterations[0])
        ), inputs
