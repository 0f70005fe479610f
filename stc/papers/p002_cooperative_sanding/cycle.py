"""The automatic operation of 002 section 3.4.2: four stages per target point, resumable.

For each pre-established point of the workpiece surface, cyclically (002 section 3.4.2):

1. fast approach to a stand-off point above the target;
2. slow linear approach to the target;
3. dwell at the target (the treatment itself);
4. slow linear retreat to the stand-off point; then the next target.

002 gives neither the stand-off distance, the speeds, the dwell time nor the time profile of a
stage; they are parameters here (:class:`CycleParams`). Each stage is a straight segment from
where the reference is when the stage starts to the stage's goal, timed by a quintic smoothstep
(zero speed and acceleration at both ends) over ``distance / speed``, then a hold (the dwell, for
stage 3). Goals are fixed to the workpiece: they are recomputed every tick from its present pose
(the vision estimate), so a relocated workpiece carries the cycle with it.

An interruption by manual operation freezes the cycle (002: "it resumes the stage where it was
before the interruption"). On resuming, the interrupted stage is re-planned from where the tool
is then, with the time already dwelt kept: the tool goes back to the stage's goal at the stage's
own speed and completes the stage.

Without targets the automatic reference is the pose at which automatic operation began (the
tool is held still; 002's first two experiments use manual operation only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.errors import ConfigError, StateError

STAGES = ("fast_approach", "slow_approach", "dwell", "retreat")
HOLD = -1  # stage index of the no-target hold


@dataclass
class CycleParams:
    """``[controller.cycle]``: the automatic operation (not given in 002; our choices)."""

    targets: list[list[float]] = field(default_factory=list)  # workpiece frame, m
    standoff: float = 0.05  # m along the workpiece z axis above each target
    fast_speed: float = 0.05  # m/s, mean speed of stage 1
    slow_speed: float = 0.01  # m/s, mean speed of stages 2 and 4 (and of a resumed dwell)
    dwell_s: float = 3.0  # s, stage 3 (002 section 4.2, 4th c: set by the task)
    target_offset: float = 0.0  # m along workpiece z: the stage 2 goal above the target

    def __post_init__(self):
        for i, t in enumerate(self.targets):
            if len(t) != 3 or not all(math.isfinite(v) for v in t):
                raise ConfigError(f"controller.cycle.targets[{i}]", f"needs 3 finite values: {t!r}")
        for key in ("standoff", "fast_speed", "slow_speed", "dwell_s"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"controller.cycle.{key}", f"must be > 0, got {v!r}")
        if not math.isfinite(self.target_offset):
            raise ConfigError("controller.cycle.target_offset", "must be finite")


def smoothstep5(tau: float) -> float:
    """Quintic ``10 t^3 - 15 t^4 + 6 t^5`` on ``[0, 1]`` (clamped)."""
    t = min(max(tau, 0.0), 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


class AutomaticCycle:
    """The stage machine of the automatic reference position (world frame)."""

    def __init__(self, params: CycleParams):
        self.p = params
        self.targets = [np.asarray(t, dtype=float) for t in params.targets]
        self.target = 0
        self.stage = 0 if self.targets else HOLD
        self.held = 0.0  # s dwelt so far in the present stage
        self._start: np.ndarray | None = None  # the present segment, from start() on:
        self._t0 = self._duration = 0.0  # its start point, time and duration
        self._last: tuple[float, float] | None = None  # (t, tau) of the last reference

    # -- the stage goals, in the world, from the workpiece pose ---------------------------------
    def goal(self, stage: int, R_w: np.ndarray, o_w: np.ndarray) -> np.ndarray:
        """Goal of ``stage`` for the present target, world frame."""
        P, z = self.p, R_w[:, 2]
        point = o_w + R_w @ self.targets[self.target]
        if stage in (1, 2):  # slow approach, dwell: at the target
            return point + P.target_offset * z
        return point + P.standoff * z  # fast approach, retreat: the stand-off point

    def speed(self, stage: int) -> float:
        return self.p.fast_speed if stage == 0 else self.p.slow_speed

    def hold_time(self, stage: int) -> float:
        return self.p.dwell_s if stage == 2 else 0.0

    # -- running ------------------------------------------------------------------------------
    def start(self, t: float, position: np.ndarray, R_w: np.ndarray, o_w: np.ndarray) -> None:
        """Automatic operation (re)begins at ``t`` with the tool at ``position``: re-plan the
        present stage from there (002 section 3.4.2: the interrupted stage is resumed)."""
        self._plan(t, np.asarray(position, dtype=float).copy(), R_w, o_w)

    def _plan(self, t, start, R_w, o_w) -> None:
        self._start, self._t0 = start, t
        if self.stage == HOLD:
            self._duration = 0.0
            return
        dist = float(np.linalg.norm(self.goal(self.stage, R_w, o_w) - start))
        self._duration = dist / self.speed(self.stage)

    def reference(self, t: float, R_w: np.ndarray, o_w: np.ndarray) -> np.ndarray:
        """Reference position at ``t``; advances the stage (and target) when one is done."""
        if self._start is None:
            raise StateError("AutomaticCycle.reference before start: no segment planned")
        if self.stage == HOLD:
            return self._start.copy()
        while True:
            tau = t - self._t0
            goal = self.goal(self.stage, R_w, o_w)
            s = smoothstep5(tau / self._duration) if self._duration > 0 else 1.0
            ref = self._start + s * (goal - self._start)
            if tau < self._duration:
                break
            dwell = tau - self._duration  # on the goal since the segment ended
            if self.held + dwell < self.hold_time(self.stage):
                break
            # stage complete: the next one starts from this reference, at the time it was due
            done_at = self._t0 + self._duration + (self.hold_time(self.stage) - self.held)
            self.stage, self.held = (self.stage + 1) % len(STAGES), 0.0
            if self.stage == 0:
                self.target = (self.target + 1) % len(self.targets)
            self._plan(done_at, ref, R_w, o_w)
        self._last = (t, tau)
        return ref

    def interrupt(self, t: float) -> None:
        """Manual operation takes over at ``t``: keep the stage and the time dwelt in it."""
        if self.stage == HOLD or self._last is None:
            return
        _, tau = self._last
        self.held = min(self.hold_time(self.stage), self.held + max(0.0, tau - self._duration))
