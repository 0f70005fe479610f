"""The robot's kinematics cache (stc.robot_cache): answers equal to those computed afresh, bit for
bit; emptied at a new configuration; read-only; off by default, on with
``kinematics_cache = True``."""

from __future__ import annotations

import numpy as np
import pytest

from stc.robots import get_robot


@pytest.fixture(params=["sawyer", "panda"])
def pair(request):
    """The same robot twice: the cache on (the default) and off."""
    on, off = get_robot(request.param), get_robot(request.param)
    assert not off.kinematics_cache  # the default (docs/performance.md: it did not pay)
    on.kinematics_cache = True
    return on, off


def _states(robot, count=4, seed=7):
    rng = np.random.default_rng(seed)
    return [
        (robot.random_configuration(rng, margin=0.05), rng.uniform(-1.0, 1.0, robot.n))
        for _ in range(count)
    ]


def _calls(robot, q, qd, frame):
    """Every cached call of the robot, at ``q`` (and ``qd``), for ``frame``."""
    return {
        "fk": robot.fk(q, frame),
        "frame_pose": robot.frame_pose(q, frame),
        "position": robot.position(q, frame),
        "rpy": robot.rpy(q, frame),
        "pose": robot.pose(q, frame),
        "J world": robot.frame_jacobian(q, frame, "world"),
        "J local": robot.frame_jacobian(q, frame, "local"),
        "jacobian world": robot.jacobian(q, "world"),
        "jacobian tool": robot.jacobian(q, "tool"),
        "jdot": robot.frame_jdot_qd(q, qd, frame),
        "analytic": robot.analytic_jacobian(q, frame),
        **{f"state {i}": a for i, a in enumerate(robot.frame_state(q, frame))},
        **{f"tool_state {i}": a for i, a in enumerate(robot.tool_state(q))},
    }


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_cached_answers_are_the_computed_ones_bit_for_bit(pair):
    on, off = pair
    frames = ("tool", "flange", on.joint_names[2])
    for q, qd in _states(on):
        for frame in frames:
            fresh = _calls(off, q, qd, frame)
            first, again = _calls(on, q, qd, frame), _calls(on, q, qd, frame)  # miss, then hit
            for name, value in fresh.items():
                assert _same_bits(first[name], value), name
                assert _same_bits(again[name], value), name
                assert np.shares_memory(first[name], again[name]), f"{name} not from the cache"


def test_a_new_configuration_empties_the_cache(pair):
    on, off = pair
    (q1, qd1), (q2, qd2) = _states(on, 2, seed=11)
    T1 = on.fk(q1).copy()
    _calls(on, q1, qd1, "tool")
    full = len(on._cache)
    assert full > 0
    T2 = on.fk(q2)
    assert len(on._cache) == 1  # only q2's pose: q1's answers are gone
    assert _same_bits(T2, off.fk(q2)) and not np.array_equal(T1, T2)
    q1b = q1.copy()
    q1b[0] = np.nextafter(q1b[0], np.inf)  # one ulp is another configuration
    assert _same_bits(on.fk(q1b), off.fk(q1b))
    assert _same_bits(on.fk(q1), T1)  # and back: recomputed, the same bits
    zero, negzero = np.zeros(on.n), np.full(on.n, -0.0)  # equal values, different bytes
    on.fk(zero)
    assert _same_bits(on.rpy(negzero), off.rpy(negzero))
    assert len(on._cache) == 1


def test_the_configuration_is_keyed_by_value_not_by_array(pair):
    on, off = pair
    q, qd = _states(on, 1, seed=3)[0]
    q_mut = q.copy()
    on.fk(q_mut)
    q_mut[1] += 0.3  # the caller changes its array in place: a new configuration
    assert _same_bits(on.fk(q_mut), off.fk(q_mut))
    assert _same_bits(on.fk(list(q)), off.fk(q))  # a list of the same numbers hits the same key


def test_the_drift_keeps_the_last_qd_only(pair):
    on, off = pair
    q, _ = _states(on, 1, seed=5)[0]
    rng = np.random.default_rng(2)
    for _ in range(20):  # a loop over qd at one q stays bounded
        qd = rng.uniform(-1, 1, on.n)
        assert _same_bits(on.frame_jdot_qd(q, qd, "tool"), off.frame_jdot_qd(q, qd, "tool"))
    assert len(on._cache) == 1


def test_returned_arrays_cannot_corrupt_the_cache(pair):
    on, off = pair
    q, qd = _states(on, 1, seed=9)[0]
    got = _calls(on, q, qd, "tool")
    for name, a in got.items():
        assert not a.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            a[...] = 0.0
        with pytest.raises(ValueError):
            a.setflags(write=True)  # a view of a read-only array stays read-only
    fresh = _calls(off, q, qd, "tool")
    for name, a in _calls(on, q, qd, "tool").items():
        assert _same_bits(a, fresh[name]), name
    copy = got["fk"].copy()  # a copy is the caller's own, writable
    copy[0, 3] += 1.0
    assert _same_bits(on.fk(q, "tool"), off.fk(q, "tool"))


def test_the_off_switch_computes_every_call(pair):
    on, off = pair
    q, qd = _states(on, 1, seed=13)[0]
    a, b = off.frame_jacobian(q, "tool"), off.frame_jacobian(q, "tool")
    assert not np.shares_memory(a, b) and a.flags.writeable and _same_bits(a, b)
    a[:] = 0.0  # the caller's own array, as before the cache
    assert _same_bits(b, off.frame_jacobian(q, "tool"))
    assert len(off._cache) == 0
    on.fk(q)
    on.kinematics_cache = False  # switching forgets what the cache held
    assert len(on._cache) == 0 and not on.kinematics_cache
    assert on.fk(q).flags.writeable
    on.kinematics_cache = True
    on.fk(q)
    on.clear_kinematics_cache()
    assert len(on._cache) == 0


def test_bad_input_errors_are_unchanged_by_the_cache(pair):
    from stc.errors import NonFiniteError, RobotModelError, ShapeError

    on, _ = pair
    q = on.q_home.copy()
    on.fk(q)
    with pytest.raises(RobotModelError, match="unknown frame"):
        on.fk(q, "nope")
    with pytest.raises(ShapeError):
        on.fk(q[:-1])
    bad = q.copy()
    bad[0] = np.nan
    with pytest.raises(NonFiniteError):
        on.frame_jacobian(bad, "tool")
    with pytest.raises(NonFiniteError, match="qd"):
        on.frame_jdot_qd(q, np.full(on.n, np.inf), "tool")


def test_other_users_of_data_do_not_reach_the_cache(pair):
    import pinocchio as pin

    on, off = pair
    (q, qd), (q2, _) = _states(on, 2, seed=17)
    on.fk(q, "flange")  # the pass at q
    pin.computeJointJacobians(on.model, on.data, q2)  # dynamics, pink, ... on the public data
    pin.updateFramePlacements(on.model, on.data)
    fresh = _calls(off, q, qd, "tool")  # other calls at q: from the cache's own pass
    for name, a in _calls(on, q, qd, "tool").items():
        assert _same_bits(a, fresh[name]), name
    origins = on.joint_origins(q)  # never cached: data holds q's kinematics after it
    assert _same_bits(origins, off.joint_origins(q))
    assert np.array_equal(on.data.oMi[on.n].translation, off.data.oMi[off.n].translation)
