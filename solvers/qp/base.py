"""The contract every QP backend meets: one problem type, one result type, one entry point.

A backend solves

.. math::  \\min_x \\tfrac12 x^T P x + q^T x \\quad \\text{s.t.}\\quad A x = b,\\; G x \\le h

with dense numpy data (``A``/``G`` may have zero rows). It is stateful in an explicit way:
``solve(problem, state) -> (result, state)``; the state holds the solver object built at the first
call and updated (and warm-started where the solver allows) while the problem dimensions stay the
same. The caller keeps one state per cascade stage.

A backend never decides on its own that an answer is good enough: :func:`check` measures the
achieved primal (and, with duals, dual) accuracy against the backend's declared ``accuracy``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from solvers.qp.kkt import equality_accuracy


@dataclass
class QPProblem:
    """Dense QP data; see the module docstring for the form."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    h: np.ndarray

    @property
    def n(self) -> int:
        return self.P.shape[0]

    @property
    def shape_key(self) -> tuple[int, int, int]:
        return (self.P.shape[0], self.A.shape[0], self.G.shape[0])


class QPStatus(enum.StrEnum):
    """A backend's status, normalised from the solver's own (``QPResult.raw_status`` keeps that).

    A ``StrEnum``, as :class:`stc.hierarchy.Status`: ``QPStatus.SOLVED == "solved"``.
    """

    SOLVED = "solved"
    INFEASIBLE = "infeasible"  # a certificate of primal (or dual) infeasibility
    MAX_ITER = "max_iter"  # iteration or time limit; the iterate may still be judged
    INACCURATE = "inaccurate"  # the solver's own accuracy not reached; judged like the others
    FAILED = "failed"  # raised, refused the data, or stopped without an answer


#: statuses that come with an iterate worth judging (``check`` decides, not the label)
GIVEN = frozenset({QPStatus.SOLVED, QPStatus.INACCURATE, QPStatus.MAX_ITER})


@dataclass
class QPResult:
    """A backend's answer.

    Attributes:
        x: primal solution, or ``None`` when the backend returned none.
        status: a :class:`QPStatus` (normalised from the backend's own status).
        raw_status: the backend's own status, verbatim, for reports.
        y: equality multipliers (``P x + q + A^T y + G^T z = 0``), or ``None``.
        z: inequality multipliers (``z >= 0``), or ``None``.
        iterations: iteration count when the backend reports one.
        extras: anything else worth reporting.
    """

    x: np.ndarray | None
    status: QPStatus
    raw_status: str = ""
    y: np.ndarray | None = None
    z: np.ndarray | None = None
    iterations: int | None = None
    extras: dict = field(default_factory=dict)


class QPBackend(Protocol):
    """What the cascade resolver needs from a backend module's ``Backend`` class."""

    name: str
    #: the solver settings this backend sets explicitly (never the loose defaults)
    tolerances: dict
    #: the accuracy it promises on the primal residual; :func:`check` holds it to that
    accuracy: float

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]: ...


@dataclass
class Accuracy:
    """Achieved accuracy of an answer: KKT residuals scaled as OSQP and ProxQP scale theirs.

    Each residual is divided by ``1 +`` the largest term it is made of, so that a problem with
    large multipliers (an ill-conditioned frozen level) is not judged by an absolute yardstick.
    """

    eq: float  # max |A x - b| / (1 + max(|A x|, |b|))
    ineq: float  # max (G x - h)_+ / (1 + max(|G x|, |h|))
    dual: float | None  # max |P x + q + A^T y + G^T z| / (1 + max of the four terms), with duals

    @property
    def primal(self) -> float:
        # not a bare max(): max(0.0, nan) is 0.0, and a NaN residual must not vanish (np.max
        # of a list did this at ~2 us a call, on the cascade's per-tick path)
        eq, ineq = self.eq, self.ineq
        if math.isnan(eq) or math.isnan(ineq):
            return math.nan
        return float(max(eq, ineq))


def _inf(v: np.ndarray) -> float:
    # the ndarray method: np.max(..., initial=) costs ~5 us of Python dispatch per call, seven
    # calls per QP answer on the cascade's per-tick path
    return float(np.abs(v).max()) if v.size else 0.0


def accuracy_of(problem: QPProblem, result: QPResult) -> Accuracy:
    """Measure how well ``result`` meets the KKT conditions of ``problem``.

    Equality-only float64 problems are measured by the compiled :func:`kkt.kkt_equality` (the
    same metric in one call); everything else by the numpy expressions below.
    """
    x = np.asarray(result.x)
    fast = equality_accuracy(problem, x, result.y)
    if fast is not None:
        return Accuracy(eq=fast[1], ineq=0.0, dual=fast[2])
    return _accuracy_numpy(problem, x, result)


def _accuracy_numpy(problem: QPProblem, x: np.ndarray, result: QPResult) -> Accuracy:
    """:func:`accuracy_of` with numpy, any problem."""
    eq = ineq = 0.0
    if problem.A.shape[0]:
        Ax = problem.A @ x
        eq = _inf(Ax - problem.b) / (1.0 + max(_inf(Ax), _inf(problem.b)))
    if problem.G.shape[0]:
        Gx = problem.G @ x
        ineq = float(np.maximum(Gx - problem.h, 0.0).max()) / (1.0 + max(_inf(Gx), _inf(problem.h)))
    dual = None
    have_y = result.y is not None or problem.A.shape[0] == 0
    have_z = result.z is not None or problem.G.shape[0] == 0
    if have_y and have_z:
        terms = [problem.P @ x, problem.q]
        if problem.A.shape[0]:
            terms.append(problem.A.T @ result.y)
        if problem.G.shape[0]:
            terms.append(problem.G.T @ result.z)
        dual = _inf(sum(terms)) / (1.0 + max(_inf(t) for t in terms))
    return Accuracy(eq=eq, ineq=ineq, dual=dual)


# a verdict: ``(ok, reason, accuracy)``; an accepted answer always carries its accuracy
Verdict = tuple[Literal[True], str, Accuracy] | tuple[Literal[False], str, Accuracy | None]


def check(problem: QPProblem, result: QPResult, tol: float) -> Verdict:
    """Accept an answer only if it is finite and meets ``tol`` on the primal (and dual) residual.

    Returns ``(ok, reason, accuracy)``. A "solved" status with a wrong or non-finite ``x`` is
    rejected; an "inaccurate"/"max_iter" status whose answer still meets ``tol`` is accepted
    (the residuals, not the label, decide).
    """
    x = result.x
    if x is None:
        return False, f"no solution (status {result.raw_status or result.status})", None
    if type(x) is not np.ndarray:
        x = np.asarray(x)
    if x.shape != (problem.n,):
        return False, f"solution has shape {x.shape}, expected ({problem.n},)", None
    fast = equality_accuracy(problem, x, result.y)  # finiteness and residuals in one call
    if fast is not None:
        return judge(result, fast[0], Accuracy(eq=fast[1], ineq=0.0, dual=fast[2]), tol)
    if not np.all(np.isfinite(x)):
        return _non_finite(result)
    if result.status == QPStatus.INFEASIBLE:  # not measured
        return _infeasible(result)
    return judge(result, True, _accuracy_numpy(problem, x, result), tol)


def _non_finite(result: QPResult) -> Verdict:
    return False, f"non-finite solution (status {result.raw_status or result.status})", None


def _infeasible(result: QPResult) -> Verdict:
    return False, f"reported infeasible ({result.raw_status})", None


def judge(result: QPResult, finite: bool, acc: Accuracy, tol: float) -> Verdict:
    """:func:`check`'s verdict on an answer already measured (``acc`` is not read when the
    answer is not finite or reported infeasible). Also used by the cascade, which measures its
    equality QPs' answers in its own compiled call with :func:`kkt.kkt_equality`."""
    if not finite:
        return _non_finite(result)
    if result.status == QPStatus.INFEASIBLE:
        return _infeasible(result)
    # "not <=" rather than ">": a NaN residual (NaN in the data or in the duals) must fail too.
    if not acc.primal <= tol:
        return False, f"primal residual {acc.primal:.2e} > tolerance {tol:.1e}", acc
    if acc.dual is not None and not acc.dual <= tol:
        return False, f"dual residual {acc.dual:.2e} > tolerance {tol:.1e}", acc
    return True, "", acc
