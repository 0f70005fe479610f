"""The low-pass filters of 003's sliding-mode algorithms, discrete, with their state kept.

003's appendix asks for "discrete time implementations of the low-pass filters (15), (19) and
(27)" that "preserve their internal states between calls". Both filters here are the exact
zero-order-hold discretisation of the continuous filter over one algorithm period ``T``: the
switching input is piecewise constant by construction (it only changes at samples), so the
discrete filter has the continuous one's response at every sample, whatever ``alpha T``.

A call ``update(u)`` advances the state over one period with ``u`` held and returns the new
output (the pseudo-code's ``f = Filt(alpha, u)`` uses the result in the same iteration).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from stc.errors import ConfigError


def _check(key: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(key, f"must be > 0, got {value!r}")
    return float(value)


class FirstOrderFilter:
    """``f' = -alpha f + alpha u`` (003 eq. (15), (27)), unit DC gain, exact ZOH.

    .. math::
        f_{k+1} = e^{-\\alpha T} f_k + (1 - e^{-\\alpha T}) u_k

    Args:
        alpha: cutoff, rad/s.
        T: period of the input samples, s.
        size: number of components filtered (``None`` for a scalar).
        key: config key named in errors.
    """

    def __init__(self, alpha: float, T: float, size: int | None = None, key: str = "alpha"):
        self.alpha = _check(key, alpha)
        self.T = _check("T", T)
        self.a = math.exp(-self.alpha * self.T)
        self.shape = () if size is None else (int(size),)
        self.reset()

    def reset(self, f0=None) -> None:
        """State to ``f0`` (default: at rest, 0)."""
        self.f = np.zeros(self.shape) if f0 is None else np.array(f0, dtype=float)

    def update(self, u) -> np.ndarray:
        """Advance one period with ``u`` held; return the new output."""
        self.f = self.a * self.f + (1.0 - self.a) * np.asarray(u, dtype=float)  # 003 eq. (15)
        return self.f


class ButterworthFilter:
    """``f'' = -sqrt(2) alpha f' - alpha^2 f + alpha^2 u`` (003 eq. (19)), exact ZOH.

    State ``x = [f, f']`` per component; ``x_{k+1} = A_d x_k + B_d u_k`` with
    ``[A_d B_d] = expm([[A, B], [0, 0]] T)`` computed once.

    Args:
        alpha: cutoff, rad/s.
        T: period of the input samples, s.
        size: number of components filtered (3 for 003's ``f_PC``).
        key: config key named in errors.
    """

    def __init__(self, alpha: float, T: float, size: int, key: str = "alpha"):
        self.alpha = _check(key, alpha)
        self.T = _check("T", T)
        a = self.alpha
        M = np.zeros((3, 3))
        M[:2, :2] = [[0.0, 1.0], [-a * a, -math.sqrt(2.0) * a]]  # 003 eq. (19)
        M[1, 2] = a * a
        E = expm(M * self.T)
        self.Ad, self.Bd = E[:2, :2], E[:2, 2]
        self.size = int(size)
        self.reset()

    def reset(self) -> None:
        """At rest: ``f = f' = 0``."""
        self.x = np.zeros((2, self.size))

    @property
    def f(self) -> np.ndarray:
        return self.x[0]

    @property
    def f_dot(self) -> np.ndarray:
        return self.x[1]

    def update(self, u) -> np.ndarray:
        """Advance one period with ``u`` held; return the new ``f``."""
        self.x = self.Ad @ self.x + np.outer(self.Bd, np.asarray(u, dtype=float))
        return self.x[0]
