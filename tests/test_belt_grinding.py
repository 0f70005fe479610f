"""001 in closed loop on the MuJoCo belt cell: short runs of the probe and three passes."""

import json
import math
from pathlib import Path

import pytest

from sim.plots.p001_belt_grinding import plot_grinding
from stc.app.cli import main

CONFIG = Path(__file__).parent.parent / "examples" / "configs" / "grinding_belt.toml"
# 60 mm passes (2.4 s of grind), a short lead-in and return: 0.5 s + 3.5 s per pass
SHORT = [
    "controller.passes=3",
    "controller.path.pass_to_m=-0.06",
    "controller.path.lead_in_s=0.5",
    "controller.path.return_s=0.5",
    "controller.steady_after_s=1.0",
    "compare.closed_loop=[]",
    'compare.replay=["daqp"]',
]
PROBE = ["scenario.duration_s=14.5"]  # the probe and 3 passes
NO_PROBE = ["controller.probe=false", "controller.theta=0.1745", "scenario.duration_s=11.0"]


def _run(tmp_path_factory, workpiece: str, extra=()):
    out = tmp_path_factory.mktemp(f"belt_{workpiece}")
    sets = [f"scene.workpiece={workpiece}", f"controller.workpiece={workpiece}", *SHORT, *extra]
    args = ["run", str(CONFIG), *[a for s in sets for a in ("--set", s)], "--out", str(out)]
    assert main(args) == 0
    return json.loads((out / "metrics.json").read_text()), out


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    return _run(tmp_path_factory, "plane", PROBE)


@pytest.fixture(scope="module")
def curved(tmp_path_factory):  # theta as the probe finds it (to 0.3 deg): saves the probe
    return _run(tmp_path_factory, "curved", NO_PROBE)


@pytest.mark.parametrize("run", ["plane", "curved"])
def test_mean_force_error_falls_pass_after_pass(run, request):
    m, _ = request.getfixturevalue(run)
    means = m["mean_abs_error_N"]
    assert len(means) == m["passes"] == 3
    assert m["mean_monotone"], means
    # measured: plane 1.45 -> 1.38 N (5 %), curved 2.69 -> 2.53 N (6 %) over two iterations
    assert means[-1] < 0.98 * means[0]
    assert m["true_mean_abs_error_N"][-1] < m["true_mean_abs_error_N"][0]  # also the true force
    for key in ("reduction_mean_pct", "reduction_std_pct", "reduction_var_pct"):
        assert math.isfinite(m[key])
    assert m["contact_lost_ticks"] == 0 and m["offset_saturated"] == 0


def test_probe_estimates_theta_and_eq6_recovers_the_normal_force(plane):
    m, _ = plane
    assert abs(m["theta_error_deg"]) < 1.0  # 001: "less than 5 deg"; measured 0.28 deg
    assert abs(m["mapping_error_mean_pct"]) < 2.0  # measured 0.5 %
    assert m["mapping_error_rms_N"] < 1.0  # noise 0.1 N and the tool's inertia at the entry


def test_the_resolvers_agree_tick_by_tick(plane):
    m, _ = plane
    assert m["replay_max_rel"] <= 1e-8
    assert m["unsolved_ticks"] == 0


def test_the_pass_figures_are_drawn(curved):
    _, out = curved
    names = plot_grinding(out, ["pinv"])
    assert set(names) == {"passes_force.png", "passes_error_stats.png", "passes_offset.png"}
    for name in names:
        assert (out / name).stat().st_size > 10_000
