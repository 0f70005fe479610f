"""001's deformation-based grinding model (eq. 7-14) as a fast ODE plant along the contact normal.

001 eq. (11)-(14): the grinding depth ``a_p`` obeys the process model ``m a_p'' + c a_p' + k a_p``
(eq. 7, 11), and the arm, commanded to the planned depth ``a_p*``, is deflected by
``delta_x = a_p* - a_p`` (eq. 12) with the deformation force ``f_sx = k_s delta_x`` (eq. 13).
Reading: (14) is the force balance through the contact,

.. math::
    f_x = m \\ddot a_p + c \\dot a_p + k a_p = k_s \\delta_x + c_s \\dot\\delta_x ,

the process side and the arm side of the one grinding force (summed as (14) is printed, the
force would be counted twice, twice the steady force for the same deflection). The plant here
keeps the three bodies apart so that contact can be lost: the wheel on its compliant mount
(``m, c, k``: the process of eq. 11), the arm's tool point (effective mass ``m_s`` on the servo
spring ``k_s`` and damper ``c_s``: eq. 13), and a stiff unilateral contact between them. With
the contact closed it is (14) with mass ``m + m_s``. Ahead of the arm, the robot's path
interpolator: the commanded depth follows the reference through the tracking loop of the
controller's Level 1 (``track_hz``, critically damped).

Defaults mirror the MuJoCo belt cell (sim/scenes/belt.py, KR6 at home): wheel 3 kg on
2e4 N/m and 400 N s/m; the arm's Cartesian inertia along the normal 4.07 kg (``(J M^-1
J^T)^-1`` at the KR6 home with the belt tool) on the 30 Hz computed-torque servo,
``k_s = m_s (2 pi 30)^2 = 1.45e5 N/m`` (the belt scene's test measured ~1.4e5), ``c_s = 2 m_s
(2 pi 30)``. The geometry of a pass (the bar's edge and the curved face) is ``PassGeometry``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from stc.errors import ConfigError
from stc.papers.p001_belt_grinding.law import SlidingModeILC
from stc.papers.p001_belt_grinding.pass_metrics import pass_stats

_SERVO_W = 2.0 * math.pi * 30.0  # the plant's position-servo bandwidth (sim.plant default)


@dataclass
class GrindingModelParams:
    """Masses in kg, stiffnesses in N/m, dampings in N s/m (module docstring)."""

    m: float = 3.0  # process (wheel and mount) mass of eq. (11)
    c: float = 400.0
    k: float = 2.0e4
    m_s: float = 4.07  # the arm's effective mass along the normal
    k_s: float = 4.07 * _SERVO_W**2  # eq. (13)
    c_s: float = 2.0 * 4.07 * _SERVO_W
    contact_stiffness: float = 1.0e6  # the belt contact itself, stiff against the mount
    contact_damping: float = 2.0e3
    track_hz: float = 10.0  # the controller's Level 1 tracking pole
    substeps: int = 10  # integration steps per sample
    noise_std: float = 0.1  # N, 1-D sensor noise (001: +-0.2 N error)
    seed: int = 0

    def __post_init__(self):
        for key in ("m", "k", "m_s", "k_s", "contact_stiffness", "track_hz"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) > 0):
                raise ConfigError(f"model.{key}", f"must be > 0, got {getattr(self, key)!r}")
        for key in ("c", "c_s", "contact_damping", "noise_std"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ConfigError(f"model.{key}", f"must be >= 0, got {getattr(self, key)!r}")
        if self.substeps < 1:
            raise ConfigError("model.substeps", f"must be >= 1, got {self.substeps!r}")


@dataclass
class PassGeometry:
    """Where the wheel meets the workpiece during a pass, as the belt scene builds it.

    The wheel's top is at bar coordinate ``s`` (0 under the tool tip); the feed moves it from
    ``s_start`` towards ``-s``. Off the bar (``|s| > half_length``) the interference falls by
    the wheel's sag ``u^2 / (2 R)`` at distance ``u`` from the edge; on a curved face it rises by
    the profile height ``h(s)`` (sim.scenes.belt: the same clamped cubic spline).
    """

    feed_speed: float = 0.025  # m/s (001 section 5.1)
    s_start: float = 0.12  # m: the pass starts 20 mm off the bar's end
    half_length: float = 0.1  # m, half the bar (sim.scenes.belt bar_size[0] / 2)
    wheel_radius: float = 0.1
    profile: tuple[tuple[float, ...], ...] | None = None  # ((s, h), ...) or None for a plane

    _spline: CubicSpline | None = field(default=None, init=False, repr=False)

    def __post_init__(self):
        if self.profile is not None:
            knots = np.asarray(self.profile, float)
            self._spline = CubicSpline(knots[:, 0], knots[:, 1], bc_type="clamped")

    def s(self, t: float) -> float:
        return self.s_start - self.feed_speed * t

    def interference(self, s: float) -> float:
        """What the face gains on the flat wheel top at ``s``: profile minus edge sag, m."""
        u = abs(s) - self.half_length
        if u > 0:
            return -(u * u) / (2.0 * self.wheel_radius)
        if self._spline is None:
            return 0.0
        lo, hi = self._spline.x[0], self._spline.x[-1]
        return float(self._spline(min(max(s, lo), hi)))


class GrindingODE:
    """The wheel, the arm's tool point and the contact between them (module docstring)."""

    def __init__(self, params: GrindingModelParams, Ts: float):
        self.p, self.Ts = params, float(Ts)
        w = 2.0 * math.pi * params.track_hz
        self.kp, self.kv = w * w, 2.0 * w
        self.rng = np.random.default_rng(params.seed)
        self.reset()

    def reset(self, depth: float = 0.0) -> None:
        """At rest at the programmed ``depth`` (m), the wheel unloaded (the pass starts off the
        workpiece, Assumption 1: the same initial state every pass)."""
        self.zc, self.zcd = float(depth), 0.0  # commanded depth (the interpolator's output)
        self.x, self.xd = float(depth), 0.0  # tool depth below the flat, unloaded wheel top
        self.w = self.wd = 0.0  # wheel deflection (down)
        self.force = 0.0

    def step(self, z_ref: float, gain: float) -> float:
        """One sample with depth reference ``z_ref`` (m) and interference ``gain`` (m) held;
        returns the sensor's normal force (N, with noise)."""
        p = self.p
        h = self.Ts / p.substeps
        zc, zcd, x, xd, w, wd = self.zc, self.zcd, self.x, self.xd, self.w, self.wd
        for _ in range(p.substeps):
            pen, pend = x + gain - w, xd - wd
            f = p.contact_stiffness * pen + p.contact_damping * pend if pen > 0 else 0.0
            f = max(f, 0.0)  # a contact pushes, never pulls
            zcd += h * (self.kp * (z_ref - zc) - self.kv * zcd)  # Level 1 tracking
            zc += h * zcd
            xd += h * (p.k_s * (zc - x) + p.c_s * (zcd - xd) - f) / p.m_s  # eq. (12)-(13)
            x += h * xd
            wd += h * (f - p.k * w - p.c * wd) / p.m  # eq. (11)
            w += h * wd
        self.zc, self.zcd, self.x, self.xd, self.w, self.wd = zc, zcd, x, xd, w, wd
        self.force = f
        noise = self.rng.normal(0.0, p.noise_std) if p.noise_std else 0.0
        return f + noise


def simulate_passes(
    law: SlidingModeILC,
    plant: GrindingODE,
    geometry: PassGeometry,
    depth: float,
    duration: float,
    passes: int,
    steady_after_s: float,
    keep=(),
) -> tuple[list[dict], dict[int, dict[str, np.ndarray]]]:
    """Run ``passes`` identical passes of the law on the ODE plant.

    Each pass starts from the same state (``plant.reset(depth)``) and lasts ``duration``; the
    law's learned term carries over (``law.begin_pass`` / ``end_pass``). The steady part of a
    pass begins ``steady_after_s`` after first contact, as in the MuJoCo controller.

    Returns:
        ``(stats, traces)``: the sensed force's
        :func:`stc.papers.p001_belt_grinding.pass_metrics.pass_stats` per pass
        (from the law's first contact), and for the passes in ``keep`` their time series
        (``t``, ``force`` sensed, ``force_true``, ``offset``, ``sigma_hat``).
    """
    Ts, n = plant.Ts, int(round(duration / plant.Ts))
    steady_from = round(steady_after_s / Ts)
    stats, traces = [], {}
    for i in range(passes):
        plant.reset(depth)
        law.begin_pass()
        rows = np.empty((n, 4))
        f = 0.0
        for k in range(n):
            offset = law.step(k, f)
            f = plant.step(depth + offset, geometry.interference(geometry.s(k * Ts)))
            rows[k] = (f, plant.force, offset, law.info["sigma_hat"])
        law.end_pass()
        on = slice(law.k_active, n) if law.active else slice(n, n)
        stats.append(pass_stats(rows[on, 0], law.s.f_xd, steady_from))
        if i in keep:
            traces[i] = {
                "t": np.arange(n) * Ts,
                "force": rows[:, 0],
                "force_true": rows[:, 1],
                "offset": rows[:, 2],
                "sigma_hat": rows[:, 3],
                "k_active": law.k_active,
            }
    return stats, traces
