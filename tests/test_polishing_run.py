"""000 in closed loop on the MuJoCo sheet, both formulations (a short comparison run)."""

import json
from pathlib import Path

import pytest

from stc.app.cli import main

CONFIG = Path(__file__).parent.parent / "examples" / "configs" / "polishing_sawyer.toml"


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("polishing")
    args = [
        "run",
        str(CONFIG),
        "--set", "scenario.duration_s=6.0",
        "--set", 'compare.replay=["daqp", "quadprog", "proxsuite"]',
        "--out", str(out),
    ]  # fmt: skip
    assert main(args) == 0
    return json.loads((out / "metrics.json").read_text()), out


def test_m5_keeps_contact_and_the_force_on_the_circle(short_run):
    m, _ = short_run
    assert m["contact_lost_s"] == 0.0
    assert m["force_rmse_N"] < 3.0  # measured 0.6-1.2 N on the supported sheet
    assert m["tracking_rmse_m"] < 0.02
    assert m["tilt_rms_rad"] < 0.1


def test_pinv_and_cascade_agree_tick_by_tick_and_in_closed_loop(short_run):
    m, _ = short_run
    assert m["replay_max_rel"] <= 1e-8
    a, b = m["force_rmse_N"], m["cascade:daqp/force_rmse_N"]
    assert abs(a - b) <= 0.05 * a


def test_the_run_writes_the_papers_plots(short_run):
    _, out = short_run
    for name in ("force.png", "phi.png", "gain.png", "manifest.json"):
        assert (out / name).stat().st_size > 0
