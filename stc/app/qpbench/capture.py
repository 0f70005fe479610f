"""A QP backend that records every problem it is given, while a real backend solves it.

Put in place of a :class:`solvers.cascade.CascadeResolver`'s ``backend``, it sees each level's
QP exactly as the cascade hands it to a backend (reduced or frozen form, equilibrated to order
1, the QP-native variant's inequalities): the cascade's code poses it, nothing here does. The
cascade sends views of buffers it reuses every tick, so each problem is copied when it arrives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from solvers.qp.base import QPProblem, QPResult


@dataclass
class Captured:
    """One QP as posed, and the delegate backend's answer to it."""

    tick: int
    call: int  # the QP's order within its tick (0: the first level solved)
    problem: QPProblem
    x: np.ndarray | None
    status: str


class CapturingBackend:
    """Delegates to ``inner``; keeps a copy of every :class:`QPProblem` and its answer.

    It answers for ``inner`` what the cascade asks a backend (``name``, ``tolerances``,
    ``accuracy``), so the cascade's acceptance test and reports are unchanged.
    """

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.tolerances = inner.tolerances
        self.accuracy = inner.accuracy
        self.tick = 0
        self.captured: list[Captured] = []
        self._call = 0

    def start_tick(self, tick: int) -> None:
        self.tick, self._call = tick, 0

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]:
        copy = QPProblem(*(np.array(a, dtype=float) for a in _fields(problem)))
        result, state = self.inner.solve(problem, state)
        x = None if result.x is None else np.array(result.x, dtype=float)
        self.captured.append(Captured(self.tick, self._call, copy, x, str(result.status)))
        self._call += 1
        return result, state


def _fields(p: QPProblem):
    return p.P, p.q, p.A, p.b, p.G, p.h


def capturing_cascade(backend: str, **options):
    """A :class:`CascadeResolver` on ``backend`` whose QPs are captured: ``(resolver, capture)``."""
    from solvers.cascade import CascadeResolver

    resolver = CascadeResolver(backend, **options)
    capture = CapturingBackend(resolver.backend)
    resolver.backend = capture  # read at every solve, by the projector path too
    return resolver, capture
