"""Discrete filters and derivatives with their state kept between ticks."""

from __future__ import annotations

import math

import numpy as np

from stc.errors import ConfigError


class BackwardDifference:
    """``(x_k - x_{k-1}) / Ts`` (000 pseudo-code lines 4-7); 0 at the first sample."""

    def __init__(self, Ts: float):
        if not (math.isfinite(Ts) and Ts > 0):
            raise ConfigError("Ts", f"must be > 0, got {Ts!r}")
        self.Ts = float(Ts)
        self.prev: np.ndarray | None = None

    def reset(self) -> None:
        self.prev = None

    def update(self, x) -> np.ndarray:
        x = np.array(x, dtype=float)
        d = np.zeros_like(x) if self.prev is None else (x - self.prev) / self.Ts
        self.prev = x
        return d


class FirstOrderLowPass:
    """``y' = w (u - y)``, discretised exactly for an input held over ``Ts``."""

    def __init__(self, cutoff_hz: float, Ts: float):
        if not (math.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise ConfigError("cutoff_hz", f"must be > 0, got {cutoff_hz!r}")
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * Ts)
        self.y: np.ndarray | None = None

    def reset(self, y0=None) -> None:
        self.y = None if y0 is None else np.array(y0, dtype=float)

    def update(self, u) -> np.ndarray:
        u = np.array(u, dtype=float)
        y = u if self.y is None else self.y + self.alpha * (u - self.y)
        self.y = y
        return y
