"""003 in closed loop on the MuJoCo PUMA-560 (shortened runs through ``stc run``)."""

import json
from pathlib import Path

import pytest

from stc.app.cli import main
from stc.papers.p003_tracking.params import TrackingParams

CONFIG = Path(__file__).parent.parent / "examples" / "configs" / "spray_puma560.toml"
P = TrackingParams()
# chattering band of the PCA: one switching of u_PC changes f_PC'' by alpha^2 ||u_SMp|| (eq. 19),
# so phi_PC moves by K_PC alpha^2 ||u_SMp|| per algorithm period T (0.9 mm with 003's values)
PC_BAND = P.K_pc * P.alpha_pc**2 * P.u_pc_norm * (0.005 / P.substeps)


def _run(out, *sets):
    args = [
        "run",
        str(CONFIG),
        "--set",
        "scenario.duration_s=6.0",
        "--set",
        "compare.closed_loop=[]",
    ]
    for s in sets:
        args += ["--set", s]
    assert main([*args, "--out", str(out)]) == 0
    return json.loads((out / "metrics.json").read_text())


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """003's pseudo-code: phi_RR on the sensed qd (the config's default)."""
    out = tmp_path_factory.mktemp("spray")
    return _run(out, 'compare.replay=["daqp"]'), out


@pytest.fixture(scope="module")
def commanded(tmp_path_factory):
    """003's kinematic framework (section 5.1): phi_RR on the commanded qd_d."""
    return _run(
        tmp_path_factory.mktemp("spray_cmd"),
        "compare.replay=[]",
        "controller.rr_velocity=commanded",
    )


def test_the_run_starts_at_003s_configuration(measured):
    m, _ = measured
    assert m["start_offset_rad"] < 1e-12
    assert m["aborted"] == "" and m["unsolved_ticks"] == 0


def test_all_four_pc_planes_become_active_and_p_ref_star_respects_them(measured):
    m, _ = measured
    assert m["active_pc_planes"] == 4  # plane b first at 5.6 s (measured)
    assert 0.0 <= m["pc_max_violation_m"] <= PC_BAND  # measured 0.21 mm, band 0.9 mm


def test_rr_constraints_activate_together_and_are_respected(measured):
    m, _ = measured
    assert m["active_rr_constraints"] >= 4  # measured 6: p2e, p4f, p5f, p6f, q3, or
    assert m["rr_max_simultaneous"] >= 2
    assert m["rr_max_violation_plane_m"] <= 1e-3  # measured 0
    assert m["rr_max_violation_joint"] <= 1e-2  # normalised (003 eq. 38); measured 0
    assert m["rr_max_violation_orient_rad"] <= 1e-2  # measured 0


def test_lambda_dot_reaches_lambda_dot_d_when_no_speed_limit_acts(measured):
    m, _ = measured
    assert m["lambda_dot_free_ticks"] > 20
    assert m["lambda_dot_free_ratio_min"] >= 0.99  # measured 0.995


def test_workspace_speed_stays_within_its_limit_after_the_transient(measured):
    m, _ = measured
    assert m["transient_s"] < 0.3  # the 0.12 m initial error, corrected at K_p = 20 1/s
    assert m["speed_violation_workspace"] <= 0.05  # measured 1.8 % (SAA chattering)
    assert m["tracking_rmse_m"] < 3e-3


def test_joint_speeds_depend_on_which_qd_the_supervisor_reads(measured, commanded):
    """Sensed qd (lagging, held 5 ms): the RRS oscillates and joint speeds exceed 1 rad/s by far
    (003's claim not reproduced); commanded qd_d: within the RRS chattering band."""
    m, c = measured[0], commanded
    assert m["speed_violation_joint"] > 0.3  # measured 0.83 (1.83 rad/s)
    assert c["speed_violation_joint"] <= 0.2  # measured 0.10
    assert c["rr_max_violation_plane_m"] <= 1e-3 and c["active_pc_planes"] == 4


def test_replay_through_a_qp_backend_agrees_with_pinv(measured):
    m, _ = measured
    assert m["replay_max_rel"] <= 1e-8


def test_the_run_writes_003s_figures(measured):
    _, out = measured
    from sim.plots.p003_tracking import plot_tracking

    names = plot_tracking(out, ["pinv"])
    assert len(names) == 7 and all((out / n).stat().st_size > 0 for n in names)
