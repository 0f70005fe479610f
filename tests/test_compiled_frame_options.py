"""The compiled rows of FrameTask's paper readings (stc.codegen.stack_rows.frame_rows) against
the Python rows of a twin stack, tick after tick on a path: roll-pitch-yaw with the analytic
Jacobian (000's and 002's reading, angles wrapped), the switching drift (002 eq. (19), (23)),
the backward-difference drift and backward target rates (000 pseudo-code lines 4-6), whose
state the task updates once per measurement (FrameTask.advance)."""

from __future__ import annotations

import numpy as np
import pytest

from stc.codegen.stack_tick import RTOL, CompiledStack, rows_disagreement
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.tasks import FrameTask, PostureTask, Stack

TS = 0.01
VARIANTS = {
    # 002's Level 2: roll and pitch, switching drift, rates differenced from the targets
    "002 level 2": dict(mask=[0, 0, 0, 1, 1, 0], orientation="rpy", drift="switching",
                        u_plus=0.7, target_rates="backward", Ts=TS),
    # 002's automatic Level 3: the whole pose, switching drift, rates given
    "002 level 3": dict(orientation="rpy", drift="switching", u_plus=[1, 1, 1, 2, 2, 2]),
    # 000's Level 2 (PAPER_READING): rpy, backward drift and target rates
    "000 level 2": dict(orientation="rpy", drift="backward", target_rates="backward", Ts=TS),
    # the log error with backward target rates and the switching drift
    "log": dict(drift="switching", u_plus=0.5, target_rates="backward", Ts=TS),
}  # fmt: skip


def _stack(kw):
    return Stack([[FrameTask("tool", 9.0, 4.0, name="frame", **kw)], [PostureTask(1.0, 2.0)]])


def _target(task, robot, q, k):
    """A target near the tool; its roll is turned past +-pi every few ticks (the wrap)."""
    if task.orientation == "rpy":
        pose = robot.pose(q, "tool") + np.array([0.01, -0.02, 0.01, 0.2, -0.1, 0.05]) * k
        pose[3] = np.pi - 0.02 + 0.01 * (k % 5)  # wraps past pi
        given = {} if task.target_rates == "backward" else {"velocity": np.full(6, 0.1)}
        task.set_target(pose, **given)
    else:
        task.set_target(robot.frame_pose(q + 0.01 * k, "tool"))


@pytest.mark.parametrize("robot_name", ["panda", "sawyer"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_compiled_frame_rows_follow_the_python_rows(robot_name, variant, tmp_path):
    robot = get_robot(robot_name)
    stack, twin = _stack(VARIANTS[variant]), _stack(VARIANTS[variant])
    cs = CompiledStack(stack, robot, check_every=10**6, cache_dir=tmp_path)
    rng = np.random.default_rng(2)
    q0 = robot.random_configuration(rng, margin=0.4)
    qd = rng.uniform(-0.5, 0.5, robot.n)
    for run in range(2):  # the second after a reset
        stack.reset(), twin.reset(), cs.reset()
        for k in range(10):
            m = Measurement(TS * k, q0 + TS * k * qd, qd * (1 + 0.02 * k))
            _target(stack.tasks[0], robot, m.q, k), _target(twin.tasks[0], robot, m.q, k)
            ref = twin.hierarchy(robot, m)
            h = cs.hierarchy(robot, m)  # certified at k = 0, compiled after
            assert rows_disagreement(h, ref) <= RTOL, (run, k)
            assert cs.last_compiled and cs.failures == 0
            a, b = stack.tasks[0], twin.tasks[0]
            np.testing.assert_array_equal(a.v_ref, b.v_ref)  # the same update, in Python
            if b.d_J is not None:
                np.testing.assert_allclose(a.d_J.prev, b.d_J.prev, rtol=0, atol=1e-12)
    assert cs.checks == 2


def test_advance_takes_the_rates_once_per_measurement():
    """002 reads Level 2's rates before its rows: advance, then compute with the same
    measurement, updates the differences once, as compute alone does."""
    robot = get_robot("panda")
    kw = VARIANTS["002 level 2"]
    once, twice = FrameTask("tool", 9.0, 4.0, **kw), FrameTask("tool", 9.0, 4.0, **kw)
    q = robot.random_configuration(np.random.default_rng(0), margin=0.4)
    for k in range(3):
        m = Measurement(TS * k, q, np.zeros(robot.n))
        for t in (once, twice):
            _target(t, robot, q, k)
        twice.advance(m)
        a, b = once.compute(robot, m), twice.compute(robot, m)
        np.testing.assert_array_equal(a.b, b.b)
    assert np.any(once.v_ref != 0.0)


def test_a_sliding_variable_zero_to_rounding_switches_nothing():
    """002's first automatic tick: the target is the pose, so ``e_dot + K_p/K_d e`` is zero up to
    the rounding of the kinematics; within SIGN_ZERO the switching term is 0 (Python and
    compiled alike), past it the full ``u+``."""
    from stc.tasks.frame import SIGN_ZERO

    robot = get_robot("panda")
    q = robot.random_configuration(np.random.default_rng(5), margin=0.4)
    m = Measurement(0.0, q, np.zeros(robot.n))
    task = FrameTask("tool", 9.0, 9.0, orientation="rpy", drift="switching", u_plus=0.5)
    for offset, term in ((0.0, 0.0), (0.5 * SIGN_ZERO, 0.0), (1e-9, 0.5)):
        pose = robot.pose(q, "tool")
        pose[2] += offset
        task.set_target(pose)
        b = task.compute(robot, m).b
        np.testing.assert_allclose(b[2] - 9.0 * offset, term, rtol=0, atol=1e-12)
