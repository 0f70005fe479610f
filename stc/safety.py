"""The safety layer between controller and robot: command limits, joint-limit braking, sensor
plausibility, a watchdog and force limits (the anchors: libfranka's rejection of non-finite and
over-limit commands, ros2_control's limit checks that name the joint).

It is controller-agnostic: the loop calls :meth:`SafetyMonitor.check` on every sample before the
controller sees it and :meth:`SafetyMonitor.limit` on every command before the plant does. What
it changed is counted in :attr:`SafetyMonitor.events` and reported with the run; what it cannot
make safe stops the run with :class:`~stc.errors.RunAborted` naming the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from stc.errors import ConfigError, RunAborted
from stc.measurement import Command, Measurement
from stc.robot import Robot
from stc.validate import require

EVENTS = (
    "velocity_limited",
    "acceleration_limited",
    "braked",
    "position_clipped",
    "stale_samples",
    "rejected_samples",
)


@dataclass
class SafetyConfig:
    """``[safety]``: every limit in SI units; 0 switches a check off where noted."""

    velocity_scale: float = 1.0  # fraction of the robot's joint velocity limits allowed
    max_acceleration: float = 50.0  # rad/s^2 per joint, between successive commands
    limit_margin: float = 0.01  # rad: the command never goes closer to a position limit
    watchdog_ticks: int = 3  # samples whose time does not advance: brake, then abort
    max_joint_jump: float = 0.5  # rad between samples: an implausible reading (0 = off)
    max_force: float = 0.0  # N, norm of the contact force: abort beyond (0 = off)

    def __post_init__(self):
        if not (0 < self.velocity_scale <= 1.0):
            raise ConfigError(
                "safety.velocity_scale", f"must be in (0, 1], got {self.velocity_scale!r}"
            )
        require(self, "safety", ("max_acceleration", "limit_margin"), strict=True)
        require(self, "safety", ("max_joint_jump", "max_force"), strict=False)  # 0 = off
        if self.watchdog_ticks < 1:
            raise ConfigError("safety.watchdog_ticks", f"must be >= 1, got {self.watchdog_ticks!r}")


class SafetyMonitor:
    """Checks samples and limits commands for one robot at one control period ``Ts``."""

    def __init__(self, robot: Robot, config: SafetyConfig, Ts: float):
        self.robot, self.cfg, self.Ts = robot, config, float(Ts)
        self.v_max = robot.velocity * config.velocity_scale
        self.lo = robot.lower + config.limit_margin
        self.hi = robot.upper - config.limit_margin
        self.events = dict.fromkeys(EVENTS, 0)
        self.last: Measurement | None = None
        self.stale = 0
        self.qd_prev: np.ndarray | None = None

    # -- samples ------------------------------------------------------------------------------
    def check(self, m: Measurement) -> Measurement:
        """The sample the controller may use; raises :class:`RunAborted` when none is safe."""
        cfg = self.cfg
        if cfg.max_force and m.wrench is not None:
            f = float(np.linalg.norm(m.wrench[:3]))
            if f > cfg.max_force:
                raise RunAborted(
                    f"t = {m.t:.3f} s: contact force {f:.1f} N exceeds safety.max_force "
                    f"= {cfg.max_force:.1f} N (constraint 'max_force')"
                )
        last = self.last
        if last is not None and cfg.max_joint_jump:
            jump = np.abs(m.q - last.q)
            j = int(np.argmax(jump))
            if jump[j] > cfg.max_joint_jump:
                self.events["rejected_samples"] += 1
                return self._stale(last, f"joint {self.robot.joint_names[j]} jumped "
                                   f"{jump[j]:.3f} rad in one sample (implausible)")  # fmt: skip
        if last is not None and not m.t > last.t:
            return self._stale(last, f"sample time {m.t:.3f} s did not advance")
        self.stale = 0
        self.last = m
        return m

    def _stale(self, last: Measurement, why: str) -> Measurement:
        self.stale += 1
        self.events["stale_samples"] += 1
        if self.stale > self.cfg.watchdog_ticks:
            age = self.stale * self.Ts
            raise RunAborted(
                f"watchdog: no valid sample for {age:.3f} s ({self.stale} ticks): {why}"
            )
        return last

    @property
    def braking(self) -> bool:
        """True while the watchdog holds a stale sample: commands are braked to rest."""
        return self.stale > 0

    # -- commands -----------------------------------------------------------------------------
    def limit(self, cmd: Command, m: Measurement) -> Command:
        """Clip velocity and acceleration, brake before position limits, keep inside them.

        One compiled call (:func:`_limit_kernel`), bitwise the numpy it replaced (kept as the
        reference of tests/test_safety_kernel.py): ~30 us of numpy on 7-vectors every tick."""
        n = self.robot.n
        velocity = cmd.mode == "velocity"
        wanted = cmd.value if velocity else (cmd.qd_ff if cmd.qd_ff is not None else np.zeros(n))
        prev = m.qd if self.qd_prev is None else self.qd_prev
        qd, safe = np.empty(n), np.empty(n)
        flags = _limit_kernel(
            wanted, cmd.value, prev, m.q, self.v_max, self.lo, self.hi,
            self.cfg.max_acceleration, self.Ts, self.braking, velocity, qd, safe,
        )  # fmt: skip
        for bit, event in enumerate(_LIMIT_EVENTS):
            if flags >> bit & 1:
                self.events[event] += 1
        self.qd_prev = qd
        if velocity:
            return Command("velocity", qd)
        return Command("position", safe, qd)


#: the events of :meth:`SafetyMonitor.limit`, by the bit the kernel sets
_LIMIT_EVENTS = ("braked", "acceleration_limited", "velocity_limited", "braked",
                 "position_clipped")  # fmt: skip


# numpy's own choices between equal values (signed zeros), so that the kernel's bits are
# numpy's: np.clip is min(max(x, lo), hi) with "a > b ? a : b" and "a < b ? a : b" (its
# PyArray_MAX / PyArray_MIN), np.maximum / np.minimum keep the first of equal values
@njit(cache=True, inline="always")
def _clip(x, lo, hi):  # pragma: no cover - compiled
    x = x if x > lo else lo
    return x if x < hi else hi


@njit(cache=True, inline="always")
def _maximum(a, b):  # pragma: no cover - compiled
    return a if a >= b else b


@njit(cache=True, inline="always")
def _minimum(a, b):  # pragma: no cover - compiled
    return a if a <= b else b


@njit(cache=True)
def _limit_kernel(
    wanted, value, prev, q, v_max, lo, hi, a, Ts, braking, velocity, qd, safe
):  # pragma: no cover - compiled
    """The numpy reference (tests/test_safety_kernel.py) element by element (no fastmath: the
    same IEEE operations in the same order, so the same bits); ``qd`` and ``safe`` are written,
    the events returned as bits (:data:`_LIMIT_EVENTS`)."""
    n = q.shape[0]
    flags = 1 if braking else 0
    dv = a * Ts
    two_a = 2.0 * a
    for i in range(n):
        qd[i] = 0.0 if braking else wanted[i]
    for i in range(n):
        if abs(qd[i] - prev[i]) > dv:
            flags |= 2
    if flags & 2:
        for i in range(n):
            qd[i] = _clip(qd[i], prev[i] - dv, prev[i] + dv)
    for i in range(n):
        if abs(qd[i]) > v_max[i]:
            flags |= 4
    for i in range(n):
        v_up = _minimum(v_max[i], np.sqrt(two_a * _maximum(hi[i] - q[i], 0.0)))
        v_dn = _minimum(v_max[i], np.sqrt(two_a * _maximum(q[i] - lo[i], 0.0)))
        limited = _clip(qd[i], -v_dn, v_up)
        if limited != qd[i] and abs(qd[i]) <= v_max[i]:
            flags |= 8
        qd[i] = limited
    if velocity:
        return flags
    for i in range(n):
        target = q[i] + qd[i] * Ts if qd[i] != wanted[i] else value[i]
        safe[i] = _clip(target, lo[i], hi[i])
        if safe[i] != target:
            flags |= 16
    return flags
