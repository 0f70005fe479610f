"""What every controller shares: the contract with the loop, and the command integrator.

A controller is built with its robot, its parameters and a resolver (it never imports a
backend), keeps its own state, and turns one :class:`~stc.measurement.Measurement` into one
:class:`~stc.measurement.Command` per period. After each ``step`` its ``info`` holds the tick's
figures for the log (solution status, residuals, switching signals, gains).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from stc.errors import StateError
from stc.hierarchy import Solution
from stc.measurement import Command, Measurement


class Controller(Protocol):
    # read-only members: a controller's class attributes satisfy them, and so does a wrapper's
    # delegating properties (stc.app.bench.ticks.TimedController)
    @property
    def name(self) -> str: ...

    @property
    def info(self) -> dict: ...  # the last step's figures for the tick log

    def reset(self, measurement: Measurement) -> None: ...

    def step(self, measurement: Measurement) -> Command: ...


class AccelerationIntegrator:
    """Integrate a commanded acceleration into the joint command the robot takes.

    The papers solve their hierarchies for ``qdd_c`` and integrate it once (a velocity command)
    or twice (a position command, 002 section 3). The integrator keeps the commanded state, not
    the measured one, so that the command is smooth whatever the sensor noise; it starts from the
    measured state at ``reset``.
    """

    def __init__(self, Ts: float, mode: str = "position"):
        self.Ts = float(Ts)
        self.mode = mode
        self.q: np.ndarray | None = None  # the commanded state, from reset on
        self.qd: np.ndarray | None = None

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.q, self.qd = q.copy(), qd.copy()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The commanded ``(q, qd)``."""
        if self.q is None or self.qd is None:
            raise StateError("AccelerationIntegrator.state before reset: no commanded state")
        return self.q, self.qd

    def command(self, qdd: np.ndarray) -> Command:
        """Semi-implicit Euler: ``qd += Ts qdd``, ``q += Ts qd``."""
        q, qd = self.q, self.qd
        if q is None or qd is None:
            raise StateError("AccelerationIntegrator.command before reset: no commanded state")
        self.qd = qd = qd + self.Ts * qdd
        self.q = q = q + self.Ts * qd
        if self.mode == "velocity":
            return Command("velocity", qd)
        return Command("position", q, qd)

    def hold(self) -> Command:
        """The previous command with zero acceleration (the loop's fallback)."""
        return self.command(np.zeros_like(self.qd))


def solution_info(sol: Solution) -> dict:
    """The figures of a solve that go into the tick log."""
    return {
        "status": sol.status.value,
        "solve_us": sol.solve_time_s * 1e6,
        "residuals": sol.level_residuals,
        "ranks": list(sol.level_ranks),
        "failed_level": -1 if sol.failed_level is None else sol.failed_level,
    }
