"""Faults 26-28, randomised: finite inputs give finite commands, joints stay inside their limits,
and the choice of backend never moves a higher level."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solvers import available_backends, make_resolver
from solvers.draws import PROFILES, draw_hierarchy
from stc.errors import RunAborted
from stc.measurement import Command, Measurement
from stc.papers.p000_polishing.controller import SurfaceTreatment, SurfaceTreatmentParams
from stc.robots import get_robot
from stc.safety import SafetyConfig, SafetyMonitor

ROBOT = get_robot("sawyer", tool_length=0.032)
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dq=st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7),
    qd=st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7),
    wrench=st.lists(finite, min_size=6, max_size=6),
    ticks=st.integers(1, 4),
)
def test_26_finite_inputs_never_produce_a_non_finite_command(dq, qd, wrench, ticks):
    c = SurfaceTreatment(ROBOT, SurfaceTreatmentParams(), make_resolver("pinv"), 0.02)
    q = np.clip(ROBOT.q_home + np.array(dq), ROBOT.lower, ROBOT.upper)
    m = Measurement(0.0, q, np.array(qd), wrench=np.array(wrench))
    c.reset(m)
    for k in range(ticks):
        try:
            cmd = c.step(Measurement(0.02 * (k + 1), q, np.array(qd), wrench=np.array(wrench)))
        except RunAborted:  # a singular configuration: the paper's safe abort, not a command
            return
        assert np.all(np.isfinite(cmd.value))  # Command itself refuses NaN: this is the contract


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    mode=st.sampled_from(["velocity", "position"]),
    scale=st.floats(0.1, 100.0),
)
def test_27_random_states_near_limits_never_leave_them_after_integration(seed, mode, scale):
    rng = np.random.default_rng(seed)
    robot = get_robot("kr6")
    safety = SafetyMonitor(robot, SafetyConfig(), 0.01)
    side = rng.random(robot.n) < 0.5  # start within 0.05 rad of one limit or the other
    q = np.where(side, robot.upper - rng.uniform(0.011, 0.05, robot.n),
                 robot.lower + rng.uniform(0.011, 0.05, robot.n))  # fmt: skip
    qd = np.zeros(robot.n)
    for _ in range(30):
        m = Measurement(0.0, q, qd)
        want = scale * rng.standard_normal(robot.n)
        cmd = Command(
            mode,
            want if mode == "velocity" else q + want * 0.01,
            None if mode == "velocity" else want,
        )
        out = safety.limit(cmd, m)
        qd = out.value if mode == "velocity" else out.qd_ff
        q = q + 0.01 * qd  # what an ideal servo does with the command in one period
        assert np.all(q <= robot.upper) and np.all(q >= robot.lower)
        if mode == "position":
            assert np.all(out.value <= robot.upper) and np.all(out.value >= robot.lower)


BACKENDS = [b for b in available_backends() if not b.startswith("qpsolvers:")]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    profile=st.sampled_from(PROFILES),
    pair=st.lists(st.sampled_from(BACKENDS), min_size=2, max_size=2),
)
def test_28_the_backend_never_changes_a_higher_levels_residual(seed, profile, pair):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    a, b = (make_resolver("cascade", backend=name).solve(h) for name in pair)
    assert a.found and b.found
    scale = max(1.0, float(np.linalg.norm(a.x)))
    np.testing.assert_allclose(b.level_residuals[0], a.level_residuals[0], atol=1e-9 * scale)
