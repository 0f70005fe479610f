"""FrameTask's paper readings (stc.tasks.pose): the rpy pose and analytic Jacobian, the backward
and switching drifts, backward-differenced target rates; their errors, state and reset, and the
equations of 000 and 002 reproduced bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stc.errors import InputTypeError, InputValueError, NonFiniteError, ShapeError, StateError
from stc.filters import BackwardDifference
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.rotations import wrap_angle
from stc.tasks import FrameTask

TS = 0.01


@pytest.fixture(scope="module")
def panda():
    return get_robot("panda")


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    return robot.random_configuration(rng, margin=0.1), rng.uniform(-0.5, 0.5, robot.n)


def _m(q, qd, t=0.0):
    return Measurement(t, q, qd)


def test_rpy_error_rows_and_mask(panda):
    q, qd = _state(panda, 1)
    pose = panda.pose(q)
    target = pose.copy()
    target[:3] += [0.01, -0.02, 0.03]
    target[3] += 2 * math.pi + 0.05  # the same roll, one turn on: the error is 0.05, not 6.33
    task = FrameTask("tool", 2.0, 1.0, orientation="rpy", target=target)
    np.testing.assert_allclose(task.error(panda, q), [0.01, -0.02, 0.03, 0.05, 0, 0], atol=1e-12)
    t = task.compute(panda, _m(q, qd))
    assert np.array_equal(t.A, panda.analytic_jacobian(q))  # 000 eq. (29): A = J
    assert np.array_equal(task.pose, pose) and np.array_equal(task.e, task.error(panda, q))
    at_rest = FrameTask("tool", 2.0, 1.0, orientation="rpy", target=pose)
    np.testing.assert_allclose(at_rest.compute(panda, _m(q, np.zeros(7))).b, 0.0, atol=1e-12)
    rp = FrameTask("tool", 2.0, 1.0, [0, 0, 0, 1, 1, 0], orientation="rpy", target=pose)
    t2 = rp.compute(panda, _m(q, qd))  # 002's M_2: roll and pitch rows
    assert t2.m == 2 and np.array_equal(t2.A, t.A[3:5])
    assert "rows='RP'" in repr(rp) and "orientation='rpy'" in repr(rp)
    rp.set_target_from(panda, panda.q_home)
    assert np.array_equal(rp.target, panda.pose(panda.q_home))


def test_option_errors(panda):
    with pytest.raises(InputValueError, match="orientation"):
        FrameTask("tool", 1.0, 1.0, orientation="euler")
    with pytest.raises(InputValueError, match="drift"):
        FrameTask("tool", 1.0, 1.0, drift="central")
    with pytest.raises(InputValueError, match="target_rates"):
        FrameTask("tool", 1.0, 1.0, target_rates="central")
    with pytest.raises(InputValueError, match="local"):
        FrameTask("tool", 1.0, 1.0, reference="local", orientation="rpy")
    with pytest.raises(InputValueError, match="local"):
        FrameTask("tool", 1.0, 1.0, reference="local", drift="backward", Ts=TS)
    with pytest.raises(InputValueError, match="Ts"):
        FrameTask("tool", 1.0, 1.0, drift="backward")
    with pytest.raises(InputValueError, match="Ts"):
        FrameTask("tool", 1.0, 1.0, target_rates="backward", Ts=0.0)
    with pytest.raises(InputValueError, match="u_plus"):
        FrameTask("tool", 1.0, 1.0, drift="switching")
    with pytest.raises(InputValueError, match="u_plus"):
        FrameTask("tool", 1.0, 1.0, u_plus=0.1)
    with pytest.raises(InputValueError, match="kd"):  # K_p / K_d of 002 eq. (19)
        FrameTask("tool", 1.0, [1, 1, 1, 1, 0, 1], drift="switching", u_plus=0.1)
    with pytest.raises(InputValueError, match="u_plus"):
        FrameTask("tool", 1.0, 1.0, drift="switching", u_plus=-0.1)
    with pytest.raises(InputTypeError, match="Ts"):
        FrameTask("tool", 1.0, 1.0, drift="backward", Ts="fast")
    with pytest.raises(ShapeError, match="target"):  # a 4x4 is not an rpy pose
        FrameTask("tool", 1.0, 1.0, orientation="rpy", target=np.eye(4))
    task = FrameTask("tool", 1.0, 1.0, orientation="rpy", target_rates="backward", Ts=TS)
    with pytest.raises(InputValueError, match="backward"):
        task.set_target(np.zeros(6), velocity=np.zeros(6))
    with pytest.raises(StateError, match="set_target"):
        task.compute(panda, _m(panda.q_home, np.zeros(7)))
    with pytest.raises(StateError, match="before compute"):
        FrameTask("tool", 1.0, 1.0, drift="backward", Ts=TS).drift(
            panda, _m(panda.q_home, np.zeros(7))
        )


def test_backward_drift_state_and_reset(panda):
    q, qd = _state(panda, 2)
    task = FrameTask("tool", 2.0, 1.0, orientation="rpy", drift="backward", Ts=TS)
    task.set_target_from(panda, q)
    task.compute(panda, _m(q, qd))
    assert np.array_equal(task.drift(panda, _m(q, qd)), np.zeros(6))  # no previous J yet
    q1 = q + TS * qd
    t1 = task.compute(panda, _m(q1, qd))
    J0, J1 = panda.analytic_jacobian(q), panda.analytic_jacobian(q1)
    drift = ((J1 - J0) / TS) @ qd  # 000 pseudo-code line 6
    assert np.array_equal(task.drift(panda, _m(q1, qd)), drift)
    assert np.isfinite(t1.b).all()
    assert np.array_equal(task.d_J.prev, J1)
    task.reset()
    assert task.d_J.prev is None and task.last_drift is None
    task.compute(panda, _m(q1, qd))
    assert np.array_equal(task.drift(panda, _m(q1, qd)), np.zeros(6))


def test_backward_target_rates_rpy_wrap_and_reset(panda):
    q = panda.q_home
    task = FrameTask("tool", 2.0, 1.0, orientation="rpy", target_rates="backward", Ts=TS)
    p0 = np.array([0.4, 0.0, 0.3, math.pi - 0.001, 0.1, 0.2])
    p1 = p0 + [0.002, 0.0, 0.0, 0.0, 0.0, 0.0]
    p1[3] = -math.pi + 0.001  # roll crossed +-pi: a step of 0.002, not -2 pi
    p2 = p1 + [0.002, 0.001, 0.0, 0.0, 0.0, 0.0]
    for p in (p0, p1, p2):
        task.set_target(p)
        task.compute(panda, _m(q, np.zeros(7)))
        if p is p0:  # the first sample: no rate
            assert np.array_equal(task.v_ref, np.zeros(6)) and not task.a_ref.any()
        if p is p1:
            np.testing.assert_allclose(task.v_ref, [0.2, 0, 0, 0.2, 0, 0], atol=1e-9)
    np.testing.assert_allclose(task.v_ref, [0.2, 0.1, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(task.a_ref, [0, 10.0, 0, -20.0, 0, 0], atol=1e-6)
    task.compute(panda, _m(q, np.zeros(7)))  # the same target again: at rest
    np.testing.assert_allclose(task.v_ref, 0.0, atol=1e-12)
    task.reset()
    assert task.d_ref.prev is None and task.dd_ref.prev is None and not task.v_ref.any()


def test_backward_target_rates_log_is_the_world_angular_rate(panda):
    T0 = panda.frame_pose(panda.q_home, "tool").copy()
    a = 0.003
    Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    T1 = T0.copy()
    T1[:3, :3] = Rz @ T0[:3, :3]
    T1[:3, 3] += [0.0, 0.001, 0.0]
    task = FrameTask("tool", 2.0, 1.0, target_rates="backward", Ts=TS)
    for T in (T0, T1):
        task.set_target(T)
        task.compute(panda, _m(panda.q_home, np.zeros(7)))
    np.testing.assert_allclose(task.v_ref, [0, 0.1, 0, 0, 0, 0.3], atol=1e-12)


def test_000_tracking_level_bit_for_bit(panda):
    """000 eq. (29)-(30) with the pseudo-code's backward differences (lines 4-6), as the 000
    controller wrote them before the task library: the same floats."""
    kp, kd = 3.0, 5.0
    task = FrameTask(
        "tool", kp, kd, orientation="rpy", drift="backward", target_rates="backward", Ts=TS
    )
    d_J, d_ref, dd_ref = (BackwardDifference(TS) for _ in range(3))
    q, qd = _state(panda, 3)
    start = panda.pose(q)
    for k in range(4):
        p_ref = start.copy()
        p_ref[0] += 0.01 * math.cos(k)
        p_ref[1] += 0.01 * math.sin(k)
        qk = q + k * TS * qd
        task.set_target(p_ref)
        got = task.compute(panda, _m(qk, qd))
        Jn, J, pose = panda.tool_state(qk)
        Jdot = d_J.update(J)
        pd_ref = d_ref.update(p_ref)
        pdd_ref = dd_ref.update(pd_ref)
        e = p_ref - pose
        e[3:] = wrap_angle(e[3:])
        pdd_c = pdd_ref + kd * (pd_ref - J @ qd) + kp * e  # 000 eq. (30)
        assert np.array_equal(got.A, J) and np.array_equal(got.b, pdd_c - Jdot @ qd)


def test_002_switching_levels_bit_for_bit(panda):
    """002 eq. (19) (roll and pitch) and (23) (the pose) as 002's controller writes them."""
    K_p, K_d, u = 1.5, 1.8, 0.01
    q, qd = _state(panda, 4)
    o_ref = np.array([math.pi - 0.02, 0.05])
    pose = panda.pose(q)
    target = pose.copy()
    target[3:5] = o_ref
    od_ref, odd_ref = np.array([0.01, -0.02]), np.array([0.1, 0.0])
    level2 = FrameTask(
        "tool", K_p, K_d, [0, 0, 0, 1, 1, 0], orientation="rpy", drift="switching", u_plus=u
    )
    level2.set_target(target, np.r_[0, 0, 0, od_ref, 0], np.r_[0, 0, 0, odd_ref, 0])
    got = level2.compute(panda, _m(q, qd))
    J = panda.analytic_jacobian(q)
    pdot = J @ qd
    e_o = wrap_angle(o_ref - pose[3:5])
    ed_o = od_ref - pdot[3:5]
    b2 = odd_ref + K_d * ed_o + K_p * e_o + np.sign(ed_o + K_p / K_d * e_o) * u  # 002 eq. (19)
    assert np.array_equal(got.A, J[3:5]) and np.array_equal(got.b, b2)
    assert np.array_equal(level2.drift(panda, _m(q, qd)), -np.sign(ed_o + K_p / K_d * e_o) * u)
    K_p3, K_d3 = 2.0, 4.2
    p_ref = target + [0.01, 0.0, -0.01, 0.0, 0.0, 0.0]
    pd6, pdd6 = np.r_[0.02, 0.0, 0.0, od_ref, 0.0], np.r_[0.0, 0.1, 0.0, odd_ref, 0.0]
    level3 = FrameTask("tool", K_p3, K_d3, orientation="rpy", drift="switching", u_plus=u)
    level3.set_target(p_ref, pd6, pdd6)
    got = level3.compute(panda, _m(q, qd))
    e = p_ref - pose
    e[3:] = wrap_angle(e[3:])
    ed = pd6 - pdot
    b3 = pdd6 + K_d3 * ed + K_p3 * e + np.sign(ed + K_p3 / K_d3 * e) * u  # 002 eq. (23)
    assert np.array_equal(got.A, J) and np.array_equal(got.b, b3)


def test_the_default_reading_is_unchanged(panda):
    """The exact log reading computes what it computed before the options."""
    q, qd = _state(panda, 5)
    T = panda.frame_pose(panda.q_home, "tool")
    v, a = np.arange(6.0) / 10, np.arange(6.0) / 100
    task = FrameTask("tool", 3.0, 2.0, target=T)
    task.set_target(T, v, a)
    got = task.compute(panda, _m(q, qd))
    Jw = panda.frame_jacobian(q, "tool", "world")
    a_c = a + 2.0 * (v - Jw @ qd) + 3.0 * task.error(panda, q)
    assert np.array_equal(got.b, a_c - panda.frame_jdot_qd(q, qd, "tool"))


def test_absent_rates_add_nothing_down_to_the_sign_of_zero():
    """``v_ref`` and ``a_ref`` not given are ``-0.0``, the additive identity: the rows equal
    ``K_p e - K_d v - Jdot qd`` bit for bit (001 wrote its orientation level that way). On the
    KR6 at home, at rest, the log-map error has a ``-0.0`` that a ``+0.0`` rate would flip."""
    kr6 = get_robot("kr6")
    T = kr6.frame_pose(kr6.q_home, "tool")
    task = FrameTask("tool", 3.0, 2.0, mask="orientation", drift="backward", Ts=TS, target=T)
    m = _m(kr6.q_home, np.zeros(kr6.n))
    got = task.compute(kr6, m).b  # at the target, at rest
    e = task.error(kr6, m.q)[3:]
    assert np.signbit(e).any() and not e[np.signbit(e)].any()  # a -0.0 in the error
    v = (kr6.frame_jacobian(m.q, "tool", "world") @ m.qd)[3:]
    want = 3.0 * e - 2.0 * v - np.zeros(3)
    assert np.array_equal(np.signbit(got), np.signbit(want)) and np.array_equal(got, want)
    assert np.signbit(task.v_ref).all() and not task.v_ref.any()


def test_set_target_checks_every_new_rotation_and_the_last_row(panda):
    T = panda.frame_pose(panda.q_home, "tool").copy()
    task = FrameTask("tool", 2.0, 1.0, target=T)
    sheared = T.copy()
    sheared[0, 1] += 1e-3  # not orthonormal
    with pytest.raises(InputValueError, match="target: the rotation block is not a rotation"):
        task.set_target(sheared)
    mirrored = T.copy()
    mirrored[:3, 0] *= -1.0  # orthonormal, det = -1
    with pytest.raises(InputValueError, match="not a rotation matrix"):
        task.set_target(mirrored)
    bad_row = T.copy()
    bad_row[3, 0] = 1e-12
    with pytest.raises(InputValueError, match=r"last row must be \[0, 0, 0, 1\]"):
        task.set_target(bad_row)
    nan = T.copy()
    nan[1, 3] = np.nan
    with pytest.raises(NonFiniteError):
        task.set_target(nan)
    with pytest.raises(ShapeError):
        task.set_target(T[:3])
    moved = T.copy()
    moved[:3, 3] += 0.01  # the same rotation (passed before), a new position: accepted
    task.set_target(moved)
    assert np.array_equal(task.target, moved) and task.target is not moved
    neg_zero = moved.copy()
    neg_zero[3, :3] = -0.0  # -0.0 == 0.0 in the last row, as np.array_equal has it
    task.set_target(neg_zero)
    with pytest.raises(InputValueError, match="not a rotation matrix"):
        task.set_target(sheared)  # a failed check is never remembered as passed
