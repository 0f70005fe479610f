"""The skeleton shared by the backends that keep a solver object: osqp, piqp, proxsuite.

The state a :class:`WarmStarted` backend returns is ``(shape_key, solver object, Sent)``:

- first call, or the problem's shape changed: :meth:`WarmStarted._setup` builds a new solver
  object and gives it the whole problem (a cold start);
- the same shape again: :meth:`WarmStarted._update` sends the new data to the kept object, which
  starts from its previous answer (a warm start); ``P`` and ``q`` are not re-sent when they are
  the very read-only arrays sent last time (:meth:`Sent.changed`: the cascade's constant ``P``,
  ``q``; read-only data cannot have changed in between);
- the solver raised (in setup, update or solve: a bad update, inconsistent data): the result is
  ``failed`` and the state is dropped, so the next call starts cold on a new object; a solver
  object that failed half-way through an update is never reused.

A subclass supplies the four steps below; the order of the calls into the solver is the one each
module had on its own (its module docstring says what the solver is given).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solvers.qp.base import QPProblem, QPResult, QPStatus


class Sent:
    """What a solver object was last given: ``P`` and ``q`` by identity, and ``extra`` (data a
    backend makes once per object, e.g. proxsuite's lower bounds)."""

    __slots__ = ("P", "q", "extra")

    def __init__(self, P: np.ndarray, q: np.ndarray, extra: Any = None):
        self.P, self.q, self.extra = P, q, extra

    def changed(self, P: np.ndarray, q: np.ndarray) -> tuple[bool, bool]:
        """Whether ``P`` and ``q`` must be re-sent (then they are recorded as sent)."""
        new_P = P is not self.P or P.flags.writeable
        new_q = q is not self.q or q.flags.writeable
        self.P, self.q = P, q
        return new_P, new_q


class WarmStarted:
    """Base class of a backend that keeps one solver object per shape; see the module docstring.

    Subclasses set ``name``, ``tolerances`` and ``accuracy`` (the :class:`~solvers.qp.base.
    QPBackend` contract) and implement :meth:`_data`, :meth:`_setup`, :meth:`_update`,
    :meth:`_run` and :meth:`_result`.
    """

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]:
        """Solve ``problem``; ``state`` is ``(shape_key, solver object, Sent)`` or ``None``."""
        key = problem.shape_key
        data = self._data(problem)
        try:
            if state is not None and state[0] == key:
                _, solver, sent = state
                self._update(solver, problem, data, sent)
            else:
                solver, sent = self._setup(problem, data)
            raw = self._run(solver, problem)
        except Exception as exc:  # the solver's own errors (ValueError, RuntimeError from C++)
            return QPResult(x=None, status=QPStatus.FAILED, raw_status=str(exc)), None
        return self._result(solver, raw, problem), (key, solver, sent)

    def _data(self, problem: QPProblem) -> Any:
        """The problem in the solver's layout, made before any call into the solver."""
        return None

    def _setup(self, problem: QPProblem, data: Any) -> tuple[Any, Sent]:
        """A new solver object holding ``problem`` (cold), and what it was sent."""
        raise NotImplementedError

    def _update(self, solver: Any, problem: QPProblem, data: Any, sent: Sent) -> None:
        """Send ``problem`` to the kept ``solver`` (warm); ``sent`` records what it holds."""
        raise NotImplementedError

    def _run(self, solver: Any, problem: QPProblem) -> Any:
        """Solve; returns what :meth:`_result` needs from the call (if anything)."""
        raise NotImplementedError

    def _result(self, solver: Any, raw: Any, problem: QPProblem) -> QPResult:
        """The :class:`QPResult` of the solve just run."""
        raise NotImplementedError
