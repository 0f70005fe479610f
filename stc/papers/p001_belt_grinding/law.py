"""001: the adaptive sliding-mode iterative force law (eq. 15-24) with its learning memory.

The law turns the grinding normal force ``f_x`` into the normal offset ``Delta a_p`` of the tool
path (001 section 4.1, the dots lost in the text read back; docs/reproduction_001.md):

.. math::
    e_x = f_x - f_{xd} \\quad (16), \\qquad S_x = \\lambda e_x + \\dot e_x \\quad (18), \\qquad
    e_i = S_{xd} - S_{xi} = -S_{xi} \\quad (23)

    \\Delta a_p = k_p e_i + k_d \\dot e_i + \\hat\\sigma_i(t) \\mathrm{sgn}(\\dot e_i) \\quad (22),

    \\qquad \\hat\\sigma_i(t) = \\hat\\sigma_{i-1}(t) + \\gamma \\dot e_i \\mathrm{sgn}(\\dot e_i)
    \\quad (24), \\quad \\hat\\sigma_{-1} = 0

``i`` is the pass (the iteration), ``t`` the time since the pass began: the learned term is a
table with one entry per sample of a pass, kept from pass to pass. Without learning (``learning
= false``) the law is 001's "non-iterative sliding-mode control" (Fig. 8 without the red box).

Readings (docs/reproduction_001.md gives the reasons):

- units: ``Delta a_p`` in mm (``offset_unit_m = 1e-3``), forces in N, and the derivatives per
  sample of the 1 ms loop (``derivative_unit_s = 1e-3``: ``de_x/dt`` is the change of ``e_x``
  over one sample), so ``lambda`` is per sample, ``S_x`` and ``e_i`` are in N, ``k_p`` in mm/N,
  ``k_d`` and ``gamma`` in mm per (N per sample). With ``derivative_unit_s = 1`` (per second)
  the paper's gains are unstable at its 100 ms output (reproduction_001.md). A positive offset
  moves the tool deeper (into the wheel), so a force above ``f_xd`` retracts.
- derivatives: ``e_x`` goes through a second-order state-variable filter (``filter_hz``,
  ``filter_zeta``) that gives the smoothed error and its first two derivatives consistently;
  ``de_i/dt = -(lambda de_x/dt + d2e_x/dt2)``. Raw backward differences at 1 ms amplify the
  sensor noise twice (docs/reproduction_001.md).
- output: 001 updates its output every 100 ms (``output_period_s``); ``Delta a_p`` is latched at
  that rate. ``offset = "absolute"`` applies it as the offset itself (a proportional law, with
  a steady error); ``"increment"`` adds it to the offset at each output (an integrating law).
- learned term: ``learned_term = "stored"`` applies ``sigma_{i-1}(t)`` in pass ``i`` (so pass 0,
  with ``sigma_{-1} = 0``, is exactly the non-iterative law, as Table 3's iteration 0) and stores
  ``sigma_i`` for the next pass; ``"updated"`` applies ``sigma_i(t)`` as eq. (22) is printed,
  which adds ``gamma de_i/dt`` to the derivative gain within the pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from stc.errors import ConfigError

OFFSET_MODES = ("absolute", "increment")
LEARNED_TERMS = ("stored", "updated")


@dataclass
class GrindingGains:
    """One of 001's gain sets (units: module docstring)."""

    k_p: float = 0.055  # mm/N (001 section 5.2, plane)
    k_d: float = 0.02  # mm per (N per sample)
    lam: float = 0.5  # per sample, sliding-surface coefficient of eq. (18)
    gamma: float = 0.3  # mm per (N per sample), iterative learning rate of eq. (24)

    def __post_init__(self):
        for key in ("k_p", "k_d", "lam", "gamma"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(
                    f"controller.<plane|curved>.{key}", f"must be finite and >= 0, got {v!r}"
                )


PLANE_GAINS = GrindingGains(0.055, 0.02, 0.5, 0.3)  # 001 section 5.2
CURVED_GAINS = GrindingGains(0.04, 0.04, 0.5, 0.4)  # 001 section 5.3


@dataclass
class LawSettings:
    """How the law is run: what 001 leaves to the implementation (module docstring)."""

    f_xd: float = 20.0  # N, 001 section 5.2-5.3
    learning: bool = True  # false: the non-iterative baseline
    offset: str = "increment"  # "increment" | "absolute"
    output_period_s: float = 0.1  # 001 section 5.1: output every 100 ms
    filter_hz: float = 5.0  # Nyquist of the 100 ms output (reproduction_001.md)
    filter_zeta: float = 1.0  # critically damped: no overshoot on the contact step
    learned_term: str = "stored"  # "stored" (sigma_{i-1}) | "updated" (sigma_i)
    offset_unit_m: float = 1e-3  # Delta a_p is read in mm
    derivative_unit_s: float = 1e-3  # time unit of the derivatives: per sample (1 ms)
    offset_limit_m: float = 0.003  # |offset| clamp, a safety limit of the cell (counted)
    contact_threshold_N: float = 2.0  # the law starts when f_x first exceeds this (Assumption 1)

    def __post_init__(self):
        pos: tuple[str, ...]
        pos = ("output_period_s", "filter_hz", "filter_zeta", "offset_unit_m", "offset_limit_m")
        pos += ("derivative_unit_s",)
        for key in (*pos, "f_xd", "contact_threshold_N"):
            v, strict = getattr(self, key), key in pos
            if not (math.isfinite(v) and (v > 0 if strict else v >= 0)):
                bound = "> 0" if strict else ">= 0"
                raise ConfigError(f"controller.law.{key}", f"must be finite and {bound}, got {v!r}")
        if self.offset not in OFFSET_MODES:
            raise ConfigError(
                "controller.law.offset", f"one of {OFFSET_MODES}, got {self.offset!r}"
            )
        if self.learned_term not in LEARNED_TERMS:
            raise ConfigError(
                "controller.law.learned_term", f"one of {LEARNED_TERMS}, got {self.learned_term!r}"
            )


class StateVariableFilter:
    """``y'' = w^2 (u - y) - 2 zeta w y'``: a low-pass that also gives ``y'`` and ``y''``.

    Discretised exactly for an input held over ``Ts`` (matrix exponential), so the derivatives
    are those of the smoothed signal, not differences of samples.
    """

    def __init__(self, cutoff_hz: float, zeta: float, Ts: float):
        w = 2.0 * math.pi * cutoff_hz
        self.w2, self.c = w * w, 2.0 * zeta * w
        A = np.array([[0.0, 1.0], [-self.w2, -self.c]])
        B = np.array([[0.0], [self.w2]])
        M = expm(np.block([[A, B], [np.zeros((1, 3))]]) * Ts)
        self.Ad, self.Bd = M[:2, :2], M[:2, 2]
        self.Ts = float(Ts)
        self.x = np.zeros(2)

    def reset(self, y0: float = 0.0) -> None:
        self.x = np.array([float(y0), 0.0])

    def update(self, u: float) -> tuple[float, float, float]:
        """Advance one sample with input ``u``; returns ``(y, y', y'')`` after it.

        ``y''`` is the mean over the sample (the change of ``y'``): under a held input the
        instantaneous ``y''`` jumps by ``w^2 du`` at every sample.
        """
        yd_prev = self.x[1]
        self.x = self.Ad @ self.x + self.Bd * u
        y, yd = self.x
        return float(y), float(yd), float((yd - yd_prev) / self.Ts)


class LearningMemory:
    """``sigma_hat(t)`` of eq. (24): one value per sample of a pass, carried across passes."""

    def __init__(self, samples: int):
        self.stored = np.zeros(samples)  # sigma_{i-1}: what the passes so far learned
        self.current = np.zeros(samples)  # sigma_i: being written during pass i

    def begin_pass(self) -> None:
        self.current = self.stored.copy()

    def update(self, k: int, gamma: float, edot_i: float) -> tuple[float, float]:
        """Eq. (24) at sample ``k``; returns ``(sigma_{i-1}(k), sigma_i(k))``."""
        if not 0 <= k < self.stored.size:
            return 0.0, 0.0  # past the pass table (a pass that runs long): nothing learned
        prev = float(self.stored[k])
        self.current[k] = prev + gamma * edot_i * np.sign(edot_i)  # 001 eq. (24)
        return prev, float(self.current[k])

    def end_pass(self) -> None:
        self.stored = self.current.copy()


class SlidingModeILC:
    """The force law of 001 for one gain set; ``step`` once per sample during a pass."""

    def __init__(self, gains: GrindingGains, law: LawSettings, Ts: float, pass_samples: int):
        self.g, self.s, self.Ts = gains, law, float(Ts)
        ratio = law.output_period_s / Ts
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(
                "controller.law.output_period_s", f"must be a whole multiple of Ts = {Ts}"
            )
        self.every = round(ratio)
        self.filter = StateVariableFilter(law.filter_hz, law.filter_zeta, Ts)
        self.memory = LearningMemory(pass_samples)
        self.offset_m = 0.0
        self.pass_index = -1
        self.saturated = 0  # outputs clamped to offset_limit_m, over the whole run
        self.active, self.k_active = False, 0
        self.info: dict = {}

    def begin_pass(self) -> None:
        """A new iteration: the offset and the filter start from rest, the memory is kept."""
        self.pass_index += 1
        self.filter.reset(-self.s.f_xd)  # out of contact: e_x = -f_xd
        self.offset_m = 0.0
        self.active, self.k_active = False, 0
        self.memory.begin_pass()

    def end_pass(self) -> None:
        if self.s.learning:
            self.memory.end_pass()

    def step(self, k: int, f_x: float) -> float:
        """Sample ``k`` of the pass with normal force ``f_x`` (N); returns the offset (m)."""
        g, s = self.g, self.s
        e, ed, edd = self.filter.update(f_x - s.f_xd)  # 001 eq. (16)-(17), filtered
        tau = s.derivative_unit_s  # derivatives in the paper's time unit
        ed, edd = ed * tau, edd * tau * tau
        S = g.lam * e + ed  # 001 eq. (18)
        e_i, ed_i = -S, -(g.lam * ed + edd)  # 001 eq. (23): S_xd = 0
        if not self.active and f_x >= s.contact_threshold_N:
            self.active, self.k_active = True, k  # Assumption 1: the law starts at contact
        sig_prev = sig_new = 0.0
        if self.active and s.learning:
            sig_prev, sig_new = self.memory.update(k, g.gamma, ed_i)
        sigma = sig_prev if s.learned_term == "stored" else sig_new
        delta = g.k_p * e_i + g.k_d * ed_i + sigma * np.sign(ed_i)  # 001 eq. (22), mm
        if self.active and (k - self.k_active) % self.every == 0:  # output every 100 ms
            step = delta * s.offset_unit_m
            new = step if s.offset == "absolute" else self.offset_m + step
            lim = s.offset_limit_m
            if abs(new) > lim:
                self.saturated += 1
                new = math.copysign(lim, new)
            self.offset_m = new
        self.info = {
            "S_x": S,
            "e_i": e_i,
            "edot_i": ed_i,
            "sigma_hat": sigma,
            "delta_ap_mm": delta,
            "offset_m": self.offset_m,
            "law_active": float(self.active),
        }
        return self.offset_m
