"""SafetyMonitor.limit's compiled kernel against its numpy reference, bit for bit (signed zeros
included: a log holds "-0.0" where numpy gives it) and event for event."""

import copy

import numpy as np
import pytest

from stc.measurement import Command, Measurement
from stc.robots import get_robot
from stc.safety import SafetyConfig, SafetyMonitor


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=float).tobytes()


def _cases(robot, rng, count):
    """Commands near and past every bound: the limits, the speed, the acceleration step, exact
    ties and zeros of both signs."""
    lo, hi, v = robot.lower + 0.01, robot.upper - 0.01, robot.velocity
    for k in range(count):
        pick = k % 6
        if pick == 0:
            q = rng.uniform(lo, hi)
        elif pick == 1:  # at the margins exactly: v_up or v_dn is 0
            q = np.where(rng.random(robot.n) < 0.5, lo, hi)
        else:
            q = rng.uniform(lo - 0.02, hi + 0.02)
        qd = rng.normal(0.0, 1.0, robot.n) * v
        value = rng.normal(0.0, 1.5, robot.n) * v
        if pick == 3:
            value = np.where(rng.random(robot.n) < 0.5, 0.0, -0.0)
        if pick == 4:
            value = qd.copy()  # no step at all
        yield Measurement(0.02 * (k + 1), q, qd), value


def limit_reference(monitor: SafetyMonitor, cmd: Command, m: Measurement) -> Command:
    """:meth:`SafetyMonitor.limit` in numpy, as it was written first: the kernel's reference."""
    self = monitor
    n = self.robot.n
    wanted = cmd.value if cmd.mode == "velocity" else (
        cmd.qd_ff if cmd.qd_ff is not None else np.zeros(n)
    )  # fmt: skip
    qd = np.zeros(n) if self.braking else wanted.copy()
    if self.braking:  # a stale sensor: bring the joints to rest within the limits
        self.events["braked"] += 1
    prev = m.qd if self.qd_prev is None else self.qd_prev
    dv = self.cfg.max_acceleration * self.Ts
    if np.any(np.abs(qd - prev) > dv):
        self.events["acceleration_limited"] += 1
        qd = np.clip(qd, prev - dv, prev + dv)
    if np.any(np.abs(qd) > self.v_max):
        self.events["velocity_limited"] += 1
    # the speed from which a joint still stops before its limit at max_acceleration
    a = self.cfg.max_acceleration
    v_up = np.minimum(self.v_max, np.sqrt(2.0 * a * np.maximum(self.hi - m.q, 0.0)))
    v_dn = np.minimum(self.v_max, np.sqrt(2.0 * a * np.maximum(m.q - self.lo, 0.0)))
    limited = np.clip(qd, -v_dn, v_up)
    if np.any((limited != qd) & (np.abs(qd) <= self.v_max)):
        self.events["braked"] += 1
    qd = limited
    self.qd_prev = qd
    if cmd.mode == "velocity":
        return Command("velocity", qd)
    # where the velocity was changed, the position target follows the limited velocity
    target = np.where(qd != wanted, m.q + qd * self.Ts, cmd.value)
    safe = np.clip(target, self.lo, self.hi)
    if np.any(safe != target):
        self.events["position_clipped"] += 1
    return Command("position", safe, qd)


@pytest.mark.parametrize("mode", ["velocity", "position"])
@pytest.mark.parametrize("braking", [False, True])
def test_the_kernel_is_the_numpy_reference_bit_for_bit(mode, braking):
    robot = get_robot("sawyer")
    rng = np.random.default_rng(7)
    fast = SafetyMonitor(robot, SafetyConfig(max_acceleration=20.0), 0.02)
    ref = copy.deepcopy(fast)
    for m, value in _cases(robot, rng, 600):
        fast.stale = ref.stale = int(braking)
        if mode == "velocity":
            cmd = Command("velocity", value)
        else:
            ff = value if rng.random() < 0.8 else None
            cmd = Command("position", m.q + 0.02 * value, ff)
        got, want = fast.limit(cmd, m), limit_reference(ref, cmd, m)
        assert got.mode == want.mode
        assert _bits(got.value) == _bits(want.value)
        assert (got.qd_ff is None) == (want.qd_ff is None)
        if got.qd_ff is not None:
            assert _bits(got.qd_ff) == _bits(want.qd_ff)
        assert _bits(fast.qd_prev) == _bits(ref.qd_prev)
    assert fast.events == ref.events
    fired = {k for k, v in fast.events.items() if v}
    expected = {"acceleration_limited", "velocity_limited", "braked"}
    if mode == "position":
        expected.add("position_clipped")
    assert expected <= fired, fast.events  # every branch was taken
