"""Switching-gain laws of 000 section 3.2: fixed (FSG) and adaptive (ASG) M1 to M5.

Every law returns the per-row switching gain ``g`` that multiplies ``-sign(phi)`` in the
sliding-mode row (000 eq. (10), (27): ``b = -Wbar sign(phi) u+``, so ``g = Wbar u+``). The
continuous laws (eq. 13-16) are integrated by a Riemann sum over the samples, the current one
included, at the sampling time ``Ts``.

Two modes:

- ``per_row=False`` (scalar, as eq. 13-17 are written): one ``u+`` adapted from the norm
  ``||phi||`` (M1-M4) or from the crossing of the surface (M5), ``g = W u+``;
- ``per_row=True``: each row adapts its own gain from its own ``|phi_i|``; for M5 this is the
  pseudo-code's line 11, ``Wbar = |Wbar_prev + Ts mu sign(phi) o sign(phi_prev)|`` with ``u+``
  fixed, ``g = Wbar u+``.

M5 "relaxed" (000 section 3.2, end): the surface counts as crossed if the sign changed within
the last ``relax`` samples (``relax = 1`` is eq. 17 as printed; 000 section 8.1 uses 2). A phi of
exactly 0 now or one sample ago, with no crossing, leaves the gain unchanged (eq. 17: the product
of the signs is 0). In scalar mode with several rows, the surface counts as crossed only when
every row crossed.

The state is explicit (``state``, ``reset``) so that a run can be inspected and replayed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.errors import ConfigError, NonFiniteError

LAWS = ("fsg", "m1", "m2", "m3", "m4", "m5")


@dataclass
class GainParams:
    """``[gains]``: a law and its parameters (000 section 3.2 symbols)."""

    law: str = "m5"
    u_plus: float = 0.84  # u+ (FSG, and M5 per-row), or u+(t0) (M1, M2, M5 scalar)
    W: list[float] = field(default_factory=lambda: [0.01, 1.0, 1.0])  # Wbar per row
    K_int: float = 0.0  # M1-M4 adaptation speed
    psi: float = 0.0  # M2-M4 threshold (below the SM band)
    eta: float = 0.0  # M3, M4 exponential gain
    mu: float = 0.02  # M5 adaptation speed (000 section 8.1)
    relax: int = 2  # M5: samples within which a crossing counts (000 section 8.1: 2)
    per_row: bool = True  # pseudo-code line 11 adapts each row's weight

    def __post_init__(self):
        if self.law not in LAWS:
            raise ConfigError("gains.law", f"must be one of {LAWS}, got {self.law!r}")
        for key in ("u_plus", "K_int", "psi", "eta", "mu"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"gains.{key}", f"must be finite and >= 0, got {v!r}")
        if not self.W or any(not (math.isfinite(w) and w > 0) for w in self.W):
            raise ConfigError("gains.W", f"weights must be finite and > 0, got {self.W!r}")
        if self.relax < 1:
            raise ConfigError("gains.relax", f"must be >= 1, got {self.relax!r}")
        needs = {"m1": ("K_int",), "m2": ("K_int",), "m3": ("eta",), "m4": ("eta",), "m5": ("mu",)}
        for key in needs.get(self.law, ()):
            if getattr(self, key) <= 0:
                raise ConfigError(f"gains.{key}", f"law {self.law} needs {key} > 0")


class SwitchingGain:
    """A switching-gain law with its state; ``update(phi)`` once per sample returns ``g``."""

    def __init__(self, params: GainParams, Ts: float, rows: int | None = None):
        if not (math.isfinite(Ts) and Ts > 0):
            raise ConfigError("Ts", f"must be > 0, got {Ts!r}")
        self.p, self.Ts = params, float(Ts)
        self.rows = len(params.W) if rows is None else rows
        if len(params.W) != self.rows:
            raise ConfigError("gains.W", f"needs {self.rows} weights, got {len(params.W)}")
        self.W = np.asarray(params.W, dtype=float)
        self.reset()

    def reset(self) -> None:
        k = self.rows if self.p.per_row else 1
        self.integral = np.zeros(k)  # the integral term of M1-M4
        self.adapted = (  # M5: Wbar per row (line 11) or u+ (eq. 17); M1-M4 unused
            self.W.copy() if self.p.per_row else np.array([self.p.u_plus])
        )
        # sign(phi) of the last relax + 1 samples, a ring buffer (order is irrelevant to the
        # both-signs test; the last two are found from the count)
        self.signs = [[0] * self.rows for _ in range(self.p.relax + 1)]
        self.samples = 0
        self.gain = self._gain(np.zeros(self.rows), first=True)

    @property
    def state(self) -> dict:
        return {"integral": self.integral.copy(), "adapted": self.adapted.copy(), "g": self.gain}

    def update(self, phi: np.ndarray) -> np.ndarray:
        """The per-row gain ``g`` for this sample, given the constraint functions ``phi``."""
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.rows,):
            raise ConfigError("gains", f"phi has shape {phi.shape}, expected ({self.rows},)")
        gain = self._gain(phi, first=False)
        # M3/M4: exp(|phi|) overflows past |phi| ~ 709 (a finite sum proves every row finite)
        if not math.isfinite(gain.sum()) and not np.all(np.isfinite(gain)):
            bad = int(np.flatnonzero(~np.isfinite(gain))[0])
            raise NonFiniteError(f"gains ({self.p.law}) for phi = {phi[bad]!r}", (bad,), gain[bad])
        self.gain = gain
        return gain

    def _size(self, phi: np.ndarray) -> np.ndarray:
        """``||phi||`` (scalar mode) or ``|phi_i|`` (per row)."""
        return np.abs(phi) if self.p.per_row else np.array([np.linalg.norm(phi)])

    def _gain(self, phi: np.ndarray, first: bool) -> np.ndarray:
        p, Ts = self.p, self.Ts
        if p.law == "fsg":
            return self.W * p.u_plus
        if p.law == "m5":
            return self._m5(phi, first)
        size = self._size(phi)
        if p.law == "m1":  # 000 eq. (13)
            self.integral += 0.0 if first else Ts * size
            u = p.u_plus + p.K_int * self.integral
        elif p.law == "m2":  # 000 eq. (14)
            self.integral += 0.0 if first else Ts * (size - p.psi)
            u = np.abs(p.u_plus + p.K_int * self.integral)
        elif p.law == "m3":  # 000 eq. (15)
            self.integral += 0.0 if first else Ts * (size - p.psi)
            u = p.eta * (np.exp(size) - 1.0) + p.K_int * self.integral
        else:  # m4, 000 eq. (16)
            self.integral += 0.0 if first else Ts * size * np.sign(size - p.psi)
            u = p.eta * (np.exp(size) - 1.0) + p.K_int * self.integral
        return self.W * u  # broadcasts a scalar u+ over the rows

    def _m5(self, phi: np.ndarray, first: bool) -> np.ndarray:
        """000 eq. (17), relaxed over ``relax`` samples; per row: pseudo-code line 11."""
        p = self.p
        if first:
            return self.adapted * (p.u_plus if p.per_row else self.W)
        # plain Python on the few rows: numpy's per-call cost on (relax+1, rows) arrays was
        # most of a control tick's gain update
        size = len(self.signs)
        now = [(v > 0.0) - (v < 0.0) for v in phi.tolist()]  # sign(phi)
        self.signs[self.samples % size] = now
        self.samples += 1
        if self.samples >= 2:
            window = self.signs if self.samples >= size else self.signs[: self.samples]
            prev = self.signs[(self.samples - 2) % size]
            crossed, step = [], []
            for r, (s_now, s_prev) in enumerate(zip(now, prev, strict=True)):
                seen = [w[r] for w in window]
                crossed.append(max(seen) > 0 and min(seen) < 0)  # both signs seen
                # sign(phi(k)) sign(phi(k-1)) of eq. (17): -1 crossed, +1 not crossed, 0 when
                # phi(k) or phi(k-1) is exactly 0 (on the surface: eq. (17) leaves u+ unchanged)
                step.append(-1.0 if crossed[-1] else (0.0 if s_now * s_prev == 0 else 1.0))
            if not p.per_row:  # one u+: down if every row crossed, up if any row needs more
                step = [-1.0 if all(crossed) else max(step)]
            self.adapted = np.abs(self.adapted + self.Ts * p.mu * np.array(step))
        return self.adapted * (p.u_plus if p.per_row else self.W)


def chattering_band(gain: np.ndarray, Ts: float) -> np.ndarray:
    """Upper bound of the chattering band per row, 000 eq. (12): ``Ts u+ diag(W)`` = ``Ts g``."""
    return Ts * np.asarray(gain, dtype=float)


def sm_gain_adequate(gain: np.ndarray, Lf_phi: np.ndarray, W: np.ndarray) -> bool:
    """SM existence, 000 eq. (11): ``u+ > ||L_f phi||_1 / min diag(W)`` with ``u+ = g / W``."""
    W = np.asarray(W, dtype=float)
    u_plus = float(np.min(np.asarray(gain) / W))
    return u_plus > float(np.sum(np.abs(Lf_phi))) / float(np.min(W))
