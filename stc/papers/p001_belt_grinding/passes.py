"""The passes of a belt-grinding run: the offline-programmed path, repeated from the same start.

001 grinds the same path again and again (``i`` is "not only the number of iterations but also
the number of grinding"), so the run is a sequence of identical passes. Each pass, in the plane
of the feed ``u`` and the contact normal ``w`` (metres from the start pose; ``w`` positive from
the wheel towards the workpiece):

1. approach: down from the lift height to the programmed depth, off the workpiece's end;
2. grind: along the feed at the feed speed (001: MOVL at 25 mm/s), at the programmed depth; the
   force law's offset is added here (by the controller), the wheel meets the bar's edge and
   runs along its face;
3. retreat: up to the lift height;
4. return: back above the pass start.

Before the first pass a lead-in moves the tool from its start to the first approach. Phases
other than the grind follow minimum-jerk profiles, so only the feed's start is a velocity step
(the MOVL's). An optional probing pass (index -1) runs first with the same path (001 eq. 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from stc.errors import ConfigError

PHASES = ("lead_in", "approach", "grind", "retreat", "return", "done")


@dataclass
class PassPlan:
    """``[controller.path]``: the programmed path; lengths in m, times in s, world directions."""

    feed: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])  # feed direction
    normal: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])  # wheel -> workpiece
    gap_m: float = 0.002  # face-to-wheel gap at the start pose (the cell's calibration)
    planned_depth_m: float = 0.001  # programmed interference: f_xd / k_mount (20 N, 2e4 N/m)
    pass_from_m: float = -0.12  # feed coordinate of the pass start: 20 mm off the bar's end
    pass_to_m: float = 0.06  # 180 mm of feed, 160 mm of them on the bar (001: 160 mm bar)
    feed_speed: float = 0.025  # 001 section 5.1
    lift_m: float = 0.005  # retreat height above the programmed depth
    lead_in_s: float = 1.5
    approach_s: float = 0.3
    retreat_s: float = 0.3
    return_s: float = 1.0

    def __post_init__(self):
        for key in ("feed", "normal"):
            v = getattr(self, key)
            if len(v) != 3 or not math.isclose(math.hypot(*v), 1.0, rel_tol=1e-6):
                raise ConfigError(f"controller.path.{key}", f"needs a unit 3-vector, got {v!r}")
        if abs(sum(a * b for a, b in zip(self.feed, self.normal, strict=True))) > 1e-6:
            raise ConfigError("controller.path.normal", "must be perpendicular to the feed")
        for key in ("feed_speed", "lift_m", "lead_in_s", "approach_s", "retreat_s", "return_s"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) > 0):
                raise ConfigError(
                    f"controller.path.{key}", f"must be > 0, got {getattr(self, key)}"
                )
        for key in ("gap_m", "planned_depth_m"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ConfigError(
                    f"controller.path.{key}", f"must be >= 0, got {getattr(self, key)}"
                )
        if not self.pass_to_m > self.pass_from_m:
            raise ConfigError("controller.path.pass_to_m", "must be beyond pass_from_m")

    @property
    def grind_s(self) -> float:
        return (self.pass_to_m - self.pass_from_m) / self.feed_speed

    @property
    def pass_s(self) -> float:
        return self.approach_s + self.grind_s + self.retreat_s + self.return_s

    @property
    def w_grind(self) -> float:
        """Normal coordinate of the programmed depth (below the start pose)."""
        return -(self.gap_m + self.planned_depth_m)

    @property
    def w_lift(self) -> float:
        return self.w_grind + self.lift_m


@dataclass
class Phase:
    """Where a run is: phase name, pass index (-1: the probe), time into the phase."""

    name: str
    index: int
    tau: float
    duration: float


def _min_jerk(a: float, b: float, tau: float, T: float) -> tuple[float, float, float]:
    """Position, velocity, acceleration of a rest-to-rest quintic from ``a`` to ``b``."""
    s = min(max(tau / T, 0.0), 1.0)
    d = b - a
    p = a + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
    v = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    acc = d * (60 * s - 180 * s**2 + 120 * s**3) / (T * T)
    return p, v, acc


class PassSchedule:
    """The timeline of ``passes`` passes (after an optional probe) of a :class:`PassPlan`."""

    def __init__(self, plan: PassPlan, passes: int, probe: bool):
        self.plan, self.passes, self.probe = plan, passes, probe
        self.first = -1 if probe else 0
        self.duration = plan.lead_in_s + (passes - self.first) * plan.pass_s

    def at(self, t: float) -> Phase:
        """The phase at time ``t`` since the run began."""
        P = self.plan
        if t < P.lead_in_s:
            return Phase("lead_in", self.first, t, P.lead_in_s)
        k, tau = divmod(t - P.lead_in_s, P.pass_s)
        index = self.first + int(k)
        if index >= self.passes:
            return Phase("done", self.passes - 1, t - self.duration, math.inf)
        for name, T in (
            ("approach", P.approach_s),
            ("grind", P.grind_s),
            ("retreat", P.retreat_s),
            ("return", P.return_s),
        ):
            if tau < T or name == "return":
                return Phase(name, index, tau, T)
            tau -= T
        raise AssertionError("unreachable")  # the loop returns at "return"

    def reference(self, ph: Phase, w_end: float) -> tuple[tuple[float, ...], ...]:
        """``((u, w), (u', w'), (u'', w''))`` of the programmed path in the phase.

        ``w_end`` is where the grind ended along the normal (programmed depth plus the last
        offset), so that the retreat starts where the tool is.
        """
        P = self.plan
        u0, u1, wg, wl = P.pass_from_m, P.pass_to_m, P.w_grind, P.w_lift
        if ph.name == "lead_in":
            u, w = _min_jerk(0.0, u0, ph.tau, ph.duration), _min_jerk(0.0, wl, ph.tau, ph.duration)
        elif ph.name == "approach":
            u, w = (u0, 0.0, 0.0), _min_jerk(wl, wg, ph.tau, ph.duration)
        elif ph.name == "grind":
            tau = min(ph.tau, ph.duration)
            u, w = (u0 + P.feed_speed * tau, P.feed_speed, 0.0), (wg, 0.0, 0.0)
        elif ph.name == "retreat":
            u, w = (u1, 0.0, 0.0), _min_jerk(w_end, wl, ph.tau, ph.duration)
        elif ph.name == "return":
            u, w = _min_jerk(u1, u0, ph.tau, ph.duration), (wl, 0.0, 0.0)
        else:  # done: hold above the pass start
            u, w = (u0, 0.0, 0.0), (wl, 0.0, 0.0)
        return (u[0], w[0]), (u[1], w[1]), (u[2], w[2])
