"""001 without MuJoCo: force mapping (eq. 1-6, 3), the law (eq. 18, 22-24), the ODE plant."""

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.grinding_model import GrindingModelParams, GrindingODE, PassGeometry, simulate_passes
from stc.errors import ConfigError
from stc.measurement import Measurement
from stc.papers.p001_belt_grinding.controller import BeltGrindingParams
from stc.papers.p001_belt_grinding.force_mapping import (
    estimate_theta,
    normal_force,
    sensor_frame_trace,
    sensor_reading,
)
from stc.papers.p001_belt_grinding.law import (
    CURVED_GAINS,
    PLANE_GAINS,
    LawSettings,
    SlidingModeILC,
    StateVariableFilter,
)
from stc.papers.p001_belt_grinding.pass_metrics import pass_stats, summarize
from stc.papers.p001_belt_grinding.passes import PassPlan

Ts = 1e-3
PROFILE = ((-0.1, 0.0), (-0.05, 0.0008), (0.0, 0.0), (0.05, 0.0006), (0.1, 0.0))


# -- force mapping ------------------------------------------------------------------------------
@pytest.mark.parametrize("theta", [0.0, math.radians(10.0), math.radians(-25.0)])
def test_eq6_inverts_the_sensor_of_eq1_when_ft_is_fn_over_eta(theta):
    fn = 20.0
    fx = sensor_reading(fn, fn / 2.5, theta)  # eq. (1) with eq. (4)
    assert normal_force(fx, theta) == pytest.approx(fn, rel=1e-12)
    if theta:  # the sensor alone (theta taken as 0) is off by the factor of eq. (5)
        assert abs(fx - fn) > 0.01 * fn


def test_eq3_recovers_the_sensor_angle_from_a_noisy_probe_trace():
    theta = math.radians(10.0)
    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 0.1, 2001)  # the probe moves along a horizontal surface (world x)
    pts = np.column_stack([x, np.zeros_like(x), 0.7 + 1e-6 * rng.normal(size=x.size)])
    axis = np.array([-math.sin(theta), 0.0, math.cos(theta)])  # the belt scene's sensor axis
    tangent = np.array([math.cos(theta), 0.0, math.sin(theta)])
    est, cycles = estimate_theta(sensor_frame_trace(pts, axis, tangent), cycle=100)
    assert est == pytest.approx(theta, abs=math.radians(0.1))
    assert cycles.size == 20


def test_bad_angles_and_short_traces_are_config_errors():
    with pytest.raises(ConfigError, match="controller.theta"):
        normal_force(10.0, math.radians(80.0))  # cos - sin / 2.5 < 0
    with pytest.raises(ConfigError, match="probe"):
        estimate_theta(np.zeros((50, 2)), cycle=100)


# -- the law --------------------------------------------------------------------------------------
def test_state_variable_filter_gives_the_derivatives_of_a_smooth_signal():
    f = StateVariableFilter(5.0, 1.0, Ts)
    t = np.arange(0, 3.0, Ts)
    u = 2.0 * t**2  # u' = 4 t, u'' = 4
    for ui in u:
        y, yd, ydd = f.update(ui)
    lag = 2 * 1.0 / (2 * math.pi * 5.0)  # a critically damped filter lags a ramp by 2 zeta / w
    assert ydd == pytest.approx(4.0, rel=1e-3)
    assert yd == pytest.approx(4.0 * (t[-1] - lag), rel=2e-3)


def _drive(law: SlidingModeILC, forces) -> list[float]:
    law.begin_pass()
    out = [law.step(k, f) for k, f in enumerate(forces)]
    law.end_pass()
    return out


def test_learned_term_is_stored_per_sample_and_grows_by_gamma_abs_edot():
    law = SlidingModeILC(PLANE_GAINS, LawSettings(), Ts, 600)
    forces = 20.0 + 5.0 * np.sin(np.linspace(0.0, 6.0, 600)) + 5.0  # contact from the start
    _drive(law, forces)
    first = law.memory.stored.copy()
    edot = []
    law.begin_pass()
    for k, f in enumerate(forces):
        law.step(k, f)
        edot.append(law.info["edot_i"])
    law.end_pass()
    # 001 eq. (24): sigma_i = sigma_{i-1} + gamma |de_i/dt|, the same input both passes
    np.testing.assert_allclose(law.memory.stored, 2.0 * first, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(first, PLANE_GAINS.gamma * np.abs(edot), rtol=1e-9, atol=1e-15)
    assert first.max() > 0


def test_stored_reading_makes_iteration_0_the_non_iterative_law():
    forces = np.concatenate([np.zeros(100), np.linspace(0, 30, 300), np.full(600, 24.0)])
    learn = SlidingModeILC(CURVED_GAINS, LawSettings(learning=True), Ts, 1000)
    base = SlidingModeILC(CURVED_GAINS, LawSettings(learning=False), Ts, 1000)
    assert _drive(learn, forces) == _drive(base, forces)  # sigma_{-1} = 0
    updated = SlidingModeILC(CURVED_GAINS, LawSettings(learned_term="updated"), Ts, 1000)
    assert _drive(updated, forces) != _drive(base, forces)  # eq. (22) as printed: gamma edot


def test_increment_reading_integrates_and_absolute_is_proportional():
    settings = LawSettings(learning=False)
    inc = SlidingModeILC(PLANE_GAINS, settings, Ts, 1000)
    ab = SlidingModeILC(PLANE_GAINS, dataclasses.replace(settings, offset="absolute"), Ts, 1000)
    f = np.full(600, 10.0)  # a constant 10 N shortfall from the first sample on
    a, b = _drive(inc, f), _drive(ab, f)
    step = PLANE_GAINS.k_p * PLANE_GAINS.lam * 10.0 * 1e-3  # eq. (22) with e_i = lambda 10 N
    assert b[-1] == pytest.approx(step, rel=0.01)  # absolute: one step, held
    assert a[-1] - a[-101] == pytest.approx(step, rel=0.01)  # increment: one per output
    assert len(set(np.round(a, 12))) == 6  # the output changes every 100 ms only


@pytest.mark.parametrize(
    "key, value", [("offset", "relative"), ("learned_term", "next"), ("filter_hz", 0.0)]
)
def test_bad_law_settings_name_the_key(key, value):
    with pytest.raises(ConfigError, match=f"controller.law.{key}"):
        LawSettings(**{key: value})


def test_workpiece_auto_reads_the_scene_flag_or_asks_for_a_choice():
    P = BeltGrindingParams(workpiece="auto")
    m = Measurement(0.0, np.zeros(6), np.zeros(6), extras={"workpiece_curved": [1.0]})
    assert P.gains_for(m) == ("curved", P.curved)
    with pytest.raises(ConfigError, match="controller.workpiece"):
        P.gains_for(Measurement(0.0, np.zeros(6), np.zeros(6)))
    with pytest.raises(ConfigError, match="controller.path.normal"):
        PassPlan(normal=[1.0, 0.0, 0.0])  # along the feed
    with pytest.raises(ConfigError, match="controller.workpiece"):
        BeltGrindingParams(workpiece="sphere")


# -- the ODE plant of eq. (14) -------------------------------------------------------------------
def test_ode_static_force_is_the_series_stiffness_of_mount_and_arm():
    p = GrindingModelParams(noise_std=0.0)
    plant = GrindingODE(p, Ts)
    plant.reset(0.001)
    for _ in range(3000):
        f = plant.step(0.001, 0.0)
    k = 1.0 / (1.0 / p.k + 1.0 / p.k_s + 1.0 / p.contact_stiffness)
    assert f == pytest.approx(k * 0.001, rel=1e-3)


def _passes(workpiece, learning, offset="increment", passes=4):
    gains = PLANE_GAINS if workpiece == "plane" else CURVED_GAINS
    law = SlidingModeILC(gains, LawSettings(learning=learning, offset=offset), Ts, 2500)
    geom = PassGeometry(profile=PROFILE if workpiece == "curved" else None)
    stats, _ = simulate_passes(
        law, GrindingODE(GrindingModelParams(), Ts), geom, 0.001, 2.5, passes, 1.0
    )
    return summarize(stats)


@pytest.mark.parametrize("workpiece", ["plane", "curved"])
def test_learning_lowers_the_mean_error_pass_after_pass_on_the_ode(workpiece):
    learn, base = _passes(workpiece, True), _passes(workpiece, False)
    assert learn["mean_monotone"], learn["mean_abs_error_N"]
    assert learn["reduction_mean_pct"] > 5.0  # measured 9.8 % (plane), 9.7 % (curved)
    assert abs(base["reduction_mean_pct"]) < 3.0  # the same passes without learning: no trend


def test_absolute_reading_leaves_the_steady_error_of_a_proportional_law():
    ab, inc = _passes("plane", False, "absolute", passes=1), _passes("plane", False, passes=1)
    assert ab["mean_abs_error_N"][0] > 1.5  # measured 2.4 N: k_p lambda K = 0.48 loop gain
    assert inc["mean_abs_error_N"][0] < 0.7 * ab["mean_abs_error_N"][0]  # measured 1.45 N


def test_pass_stats_are_the_papers_figures():
    s = pass_stats(np.array([18.0, 22.0, 21.0, 19.0]), 20.0, steady_from=2)
    assert (s["mean"], s["p2p"]) == (1.5, 2.0)
    assert s["var"] == pytest.approx(s["std"] ** 2)
    summary = summarize([{"mean": 2.0, "std": 1.0, "var": 1.0, "p2p": 4.0}] * 2)
    assert summary["reduction_mean_pct"] == 0.0 and summary["mean_monotone"]


def test_the_ode_example_runs_its_readings_briefly(tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    import grinding_ode

    args = ["--variants", "paper,absolute", "--workpieces", "plane", "--passes", "2"]
    args += ["--grind-s", "1.5", "--out", str(tmp_path), "--quiet"]
    assert grinding_ode.main(args) == 0
    cases = json.loads((tmp_path / "results.json").read_text())["cases"]
    assert set(cases) == {
        f"plane/{v}/{m}" for v in ("paper", "absolute") for m in ("learning", "baseline")
    }
    assert (tmp_path / "plane" / "passes_force.png").stat().st_size > 0
