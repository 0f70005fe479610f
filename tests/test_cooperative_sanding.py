"""002 in closed loop on the MuJoCo sanding cell: approach, boundary, cycle, vision (short runs).

The closed-loop runs use the scene's exact ``d``, ``n`` and panel pose (``sensing = "true"``) to
stay short; the vision pipeline is checked on its own against MuJoCo's true pose.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.scenes.sanding import PanelMove
from sim.scenes.sanding_vision import VisionSanding, VisionSandingConfig
from stc.app.cli import main
from stc.errors import ConfigError
from stc.measurement import Command, Measurement
from stc.papers.p002_cooperative_sanding.constraints import (
    approach_constraint,
    boundary_constraint,
    superellipse,
)
from stc.papers.p002_cooperative_sanding.controller import (
    CooperativeSanding,
    CooperativeSandingParams,
)
from stc.papers.p002_cooperative_sanding.cycle import AutomaticCycle, CycleParams
from stc.robots import get_robot
from stc.rotations import quat_matrix, roll_pitch_of, wrap_angle

CONFIGS = Path(__file__).parent.parent / "examples" / "configs"
FAST = ["--set", "scenario.name=sanding", "--set", 'controller.sensing="true"']
NO_COMPARE = ["--set", "compare.closed_loop=[]", "--set", "compare.replay=[]"]


def run(tmp_path_factory, config, *sets):
    out = tmp_path_factory.mktemp(config.split(".")[0])
    args = ["run", str(CONFIGS / config), *FAST, *sets, "--out", str(out)]
    assert main(args) == 0
    return json.loads((out / "metrics.json").read_text()), out


@pytest.fixture(scope="module")
def approach(tmp_path_factory):
    """Experiment 1 from 70 mm (002: 250 mm), so that the tool settles within 15 s."""
    return run(
        tmp_path_factory,
        "sanding_kr6_exp1.toml",
        "--set", "scenario.duration_s=15.0",
        "--set", "scene.panel_pos=[0.5, 0.0, 0.661]",
        "--set", "scene.weights=[{t_start = 0.5}]",
        "--set", "compare.closed_loop=[]",
        "--set", 'compare.replay=["daqp", "quadprog", "proxsuite"]',
    )  # fmt: skip


def test_approach_stops_at_eps_d_within_the_chattering_band(approach):
    m, _ = approach
    P = CooperativeSandingParams()
    assert m["chattering_band"] == pytest.approx(0.01 * P.u1)  # Ts u1+, in phi_d's metres
    assert m["approach_activations"] > 10  # the constraint switched (Fig. 5a, bottom)
    assert abs(m["final_distance_m"] - P.eps_d) <= m["chattering_band"]  # measured 1.4 mm
    assert m["min_distance_m"] > 0.0  # never touched the panel
    # Fig. 5b: d_dot >= -(d - eps_d)/K_d1, within the band Ts u1+ / K_d1 (measured 1.8 mm/s)
    assert m["approach_bound_violation"] <= m["approach_band_mps"]


def test_pinv_and_cascade_agree_tick_by_tick(approach):
    m, _ = approach
    assert m["replay_max_rel"] <= 1e-8
    for backend in ("daqp", "quadprog", "proxsuite"):
        assert m[f"replay_failures:{backend}"] == 0


def test_the_run_writes_the_002_figures(approach):
    from sim.plots.p002_cooperative_sanding import plot_sanding

    _, out = approach
    names = plot_sanding(out, ["pinv"])
    for name in ("approach.png", "approach_phase.png", "boundary.png", "levels.png"):
        assert name in names and (out / name).stat().st_size > 0
    from PIL import Image

    from sim.record import read_log

    # without the per-level breakdown, levels.png has two panels (qdd_c, q_c), none left empty
    if "qdd_levels" not in read_log(out / "pinv.runlog.jsonl")[1][0]:
        assert Image.open(out / "levels.png").size[1] == round(2 * 2.0 * 110)


@pytest.fixture(scope="module")
def boundary(tmp_path_factory):
    """Experiment 2, shortened: up into the top of the superellipse, down, relocation, up."""
    guides = (
        "scene.guides=[{t_start = 0.5, t_end = 3.0, direction = [0, 0, 1], speed = 0.04},"
        " {t_start = 3.5, t_end = 5.0, direction = [0, 0, -1], speed = 0.04},"
        " {t_start = 7.5, t_end = 12.0, direction = [0, 0, 1], speed = 0.04}]"
    )
    move = "scene.panel_moves=[{t_start = 5.5, t_end = 7, pos = [0.5, 0, 0.46], rpy = [0, 0, 0.1]}]"
    return run(
        tmp_path_factory,
        "sanding_kr6_exp2.toml",
        "--set", "scenario.duration_s=12.0",
        "--set", "scene.panel_pos=[0.5, 0.0, 0.42]",
        "--set", guides,
        "--set", move,
        *NO_COMPARE,
    )  # fmt: skip


def test_boundary_stops_the_tool_and_follows_the_relocated_panel(boundary):
    m, out = boundary
    assert m["boundary_activations"] > 5
    # The one-sided SMC bound: phi_b rises above 0 only in a tick without the row, and
    # sigma_b + K_b1 sigma_b_dot = phi_b makes sigma_b a low-pass of it. 002's claim, sigma_b
    # below the band Ts u1+, does not hold under a sustained 10 N pull (measured +0.1;
    # docs/reproduction_002.md); this is the bound that does.
    assert m["sigma_b_max"] <= m["phi_b_max"]
    assert m["sigma_b_max"] < 0.2  # the tool stops within a few mm of the superellipse
    log = [json.loads(x) for x in (out / "pinv.runlog.jsonl").read_text().splitlines()[1:]]
    last = log[-1]  # still pulled up, against the relocated boundary (4 cm higher)
    p = np.array(last["tool_pose"][:3])
    P = CooperativeSandingParams()
    axes = (P.W, P.H, P.M)
    new = np.array(last["x_panel_pose"])
    old_o = np.array([0.5, 0.0, 0.42])
    s_new = superellipse(quat_matrix(new[3:]).T @ (p - new[:3]), P.center, axes, P.m)[0]
    s_old = superellipse(p - old_o, P.center, axes, P.m)[0]
    assert abs(s_new) < 0.2 and s_old > 0.3  # held at the new boundary, far out of the old


@pytest.fixture(scope="module")
def cycle(tmp_path_factory):
    """Experiment 3 up to the end of the interrupted dwell (no relocation, one guidance)."""
    guides = "scene.guides=[{t_start = 9.5, t_end = 12.5, direction = [1, 0, 0], speed = 0.03}]"
    return run(
        tmp_path_factory,
        "sanding_kr6.toml",
        "--set", "scenario.duration_s=24.5",
        "--set", guides,
        "--set", "scene.panel_moves=[]",
        *NO_COMPARE,
    )  # fmt: skip


def test_the_cycle_resumes_the_interrupted_stage(cycle):
    m, out = cycle
    assert m["resumes"] == 1 and m["resume_correct"] == 1.0
    log = [json.loads(x) for x in (out / "pinv.runlog.jsonl").read_text().splitlines()[1:]]
    stage = np.array([r["stage"] for r in log])
    mode = np.array([r["mode"] for r in log])
    manual = np.flatnonzero(mode == 1)
    assert stage[manual[0] - 1] == 2 and stage[manual[-1] + 1] == 2  # in the dwell, both sides
    assert stage[-1] == 3  # the resumed dwell was completed: the retreat has begun
    assert m["dwells"] == 2 and m["dwell_position_error_mm"] < 10.0
    assert m["min_distance_m"] > 0.0


def test_constraint_rows_match_finite_differences():
    robot = get_robot("kr6")
    rng = np.random.default_rng(2)
    q, qd = robot.q_home + rng.normal(0, 0.1, 6), rng.normal(0, 0.2, 6)
    Jv = robot.jacobian(q, "world")[:3]
    n = np.array([0.1, -0.2, -1.0]) / np.linalg.norm([0.1, -0.2, -1.0])
    ap = approach_constraint(0.05, n, Jv, qd, 0.002, 2.5)
    assert ap.phi == pytest.approx(0.002 - 0.05 - 2.5 * (-(n @ Jv @ qd)))  # 002 eq. (10)-(11)
    np.testing.assert_allclose(ap.Lg_phi, 2.5 * n @ Jv)  # eq. (18): d phi / d qd
    R = quat_matrix([0.98, 0.05, -0.1, 0.15])
    o, c, axes = np.array([0.5, 0.0, 0.5]), [0.0, 0.01, 0.02], (0.2, 0.25, 0.35)
    p = robot.position(q)
    bd = boundary_constraint(p, R, o, c, axes, 4.0, Jv, qd, 1.6)
    h = 1e-7  # sigma_b_dot against the derivative of sigma_b along the motion
    s1 = superellipse(R.T @ (robot.position(q + h * qd) - o), c, axes, 4.0)[0]
    s0 = superellipse(R.T @ (robot.position(q - h * qd) - o), c, axes, 4.0)[0]
    assert bd.rate == pytest.approx((s1 - s0) / (2 * h), rel=1e-6)
    assert bd.phi == pytest.approx(bd.value + 1.6 * bd.rate)


def test_the_cycle_keeps_its_stage_and_dwell_across_an_interruption():
    params = CycleParams(targets=[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]], standoff=0.05, dwell_s=2.0)
    cyc = AutomaticCycle(params)
    R, o = np.eye(3), np.zeros(3)
    cyc.start(0.0, np.array([0.0, 0.0, 0.2]), R, o)
    t, stages = 0.0, []
    while cyc.stage != 2:  # fast approach (3 s), slow approach (5 s)
        t += 0.01
        cyc.reference(t, R, o)
        stages.append(cyc.stage)
    assert stages[0] == 0 and t == pytest.approx(8.0, abs=0.02)
    t += 0.5
    cyc.reference(t, R, o)
    cyc.interrupt(t)  # half a second dwelt
    away = np.array([0.02, 0.0, 0.0])
    cyc.start(t + 3.0, away, R, o)  # resumed 3 s later, 2 cm from the target
    assert cyc.stage == 2 and cyc.held == pytest.approx(0.5, abs=0.011)
    ref = cyc.reference(t + 3.0, R, o)
    np.testing.assert_allclose(ref, away)  # the reference starts where the tool is
    cyc.reference(t + 3.0 + 2.0 + 1.45, R, o)  # 2 s back at 1 cm/s, 1.5 s left to dwell
    assert cyc.stage == 2
    cyc.reference(t + 3.0 + 2.0 + 1.55, R, o)
    assert cyc.stage == 3


def test_vision_registers_the_panel_to_a_millimetre_and_tracks_a_relocation():
    move = PanelMove(0.3, 1.0, pos=(0.53, 0.03, 0.53), rpy=(0.0, 0.0, 0.15))
    scene = VisionSanding(VisionSandingConfig(panel_moves=(move,)))
    plant = Plant(scene, PlantConfig(Ts=0.01))
    errors, d_err = [], []
    for _ in range(150):
        plant.apply(Command("position", plant.robot.q_home))
        plant.step()
        ex = plant.read().extras
        errors.append(np.linalg.norm(ex["panel_pose_vision"][:3] - ex["panel_pose"][:3]))
        d_err.append(abs(ex["d_vision"][0] - ex["d_true"][0]))
        assert ex["vision_inliers"][0] > 0.9
    errors, d_err = np.array(errors), np.array(d_err)
    assert errors[-30:].max() < 1e-3  # at rest after the move (002: ~1 mm); measured 0.2 mm
    assert d_err[-30:].max() < 3e-4
    assert len(scene.frame_ms) == pytest.approx(1 + 1.5 * 30, abs=2)  # 30 Hz, not 100 Hz


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"K_d1": 0.0}, "controller.K_d1"),
        ({"m": 1.0}, "controller.m"),
        ({"M3": [10.0] * 5}, "controller.M3"),
        ({"sensing": "lidar"}, "controller.sensing"),
        ({"center": [0.0, math.nan, 0.0]}, "controller.center"),
    ],
)
def test_bad_parameters_name_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        CooperativeSandingParams(**kwargs)
    with pytest.raises(ConfigError, match="controller.cycle.dwell_s"):
        CycleParams(dwell_s=0.0)


class _Recorder:
    """A pinv resolver that keeps the hierarchies it is given."""

    def __init__(self):
        from solvers import make_resolver

        self.inner, self.seen = make_resolver("pinv"), []

    def solve(self, hierarchy):
        self.seen.append(hierarchy)
        return self.inner.solve(hierarchy)


def test_the_rows_are_002s_equations_to_the_last_bit():
    """The controller's rows (from stc.tasks) against 002's equations written out here, as the
    controller wrote them before the task library: automatic operation (eq. (19), (23)) for two
    ticks, so that the backward-differenced rates are not zero, then manual (eq. (22))."""
    robot, P, Ts = get_robot("kr6"), CooperativeSandingParams(sensing="true"), 0.01
    rec = _Recorder()
    ctrl = CooperativeSanding(robot, P, rec, Ts)
    rng = np.random.default_rng(4)
    q, qd = robot.q_home + rng.normal(0, 0.05, 6), rng.normal(0, 0.1, 6)
    panel = np.array([0.5, 0.0, 0.45, 0.99, 0.0, 0.05, 0.1])
    panel[3:] /= np.linalg.norm(panel[3:])
    normals = [np.array([0.05, -0.1, -1.0]), np.array([0.06, -0.08, -1.0])]
    wrenches = [np.zeros(6), np.full(6, 0.01), np.array([0.0, 0.0, -2.0, 0.0, 0.1, 0.0])]
    ms = [
        Measurement(k * Ts, q, qd, wrench=w, extras={
            "d_true": np.array([0.01]), "n_true": n / np.linalg.norm(n), "panel_pose": panel})
        for k, (w, n) in enumerate(zip(wrenches, [*normals, normals[1]], strict=True))
    ]  # fmt: skip
    ctrl.reset(ms[0])
    o_prev = od_prev = None
    for k, m in enumerate(ms):
        ctrl.step(m)
        h = rec.seen[-1]
        mode = "manual" if k == 2 else "automatic"
        assert [lv.name for lv in h.levels] == ["approach+boundary", "orientation", mode]
        J, Jn, pose = robot.analytic_jacobian(q), robot.jacobian(q, "tool"), robot.pose(q)
        pdot, n = J @ qd, m.extras["n_true"]
        ap = approach_constraint(0.01, n, J[:3], qd, P.eps_d, P.K_d1)  # eq. (10)-(11)
        bd = boundary_constraint(pose[:3], quat_matrix(panel[3:]), panel[:3], P.center,
                                 np.array([P.W, P.H, P.M]), P.m, J[:3], qd, P.K_b1)  # fmt: skip
        level1 = h.levels[0].tasks
        assert np.array_equal(level1[0].A[0], ap.Lg_phi)  # eq. (18)
        assert np.array_equal(level1[1].A[0], bd.Lg_phi)
        assert level1[0].switching[0] == float(ap.phi > 0) and level1[1].b[0] == -P.u1
        o_ref = roll_pitch_of(n)  # Table 1, lines 2, 8-9: backward differences, angles wrapped
        od_ref = np.zeros(2) if o_prev is None else wrap_angle(o_ref - o_prev) / Ts
        odd_ref = np.zeros(2) if od_prev is None else (od_ref - od_prev) / Ts
        o_prev, od_prev = o_ref, od_ref
        e_o, ed_o = wrap_angle(o_ref - pose[3:5]), od_ref - pdot[3:5]
        b2 = odd_ref + P.K_d2 * ed_o + P.K_p2 * e_o + np.sign(ed_o + P.K_p2 / P.K_d2 * e_o) * P.u2
        assert np.array_equal(h.levels[1].tasks[0].A, J[3:5])  # eq. (19)
        assert np.array_equal(h.levels[1].tasks[0].b, b2)
        t3 = h.levels[2].tasks[0]
        if k < 2:  # automatic, no targets: the pose held, yaw included (eq. (23))
            p_ref = np.concatenate([pose[:3], o_ref, [pose[5]]])
            e = p_ref - pose
            e[3:] = wrap_angle(e[3:])
            ed = np.concatenate([np.zeros(3), od_ref, [0.0]]) - pdot
            pdd = np.concatenate([np.zeros(3), odd_ref, [0.0]])
            b3 = pdd + P.K_d3 * ed + P.K_p3 * e + np.sign(ed + P.K_p3 / P.K_d3 * e) * P.u3a
            assert np.array_equal(t3.A, J) and np.array_equal(t3.b, b3)
        else:  # manual (eq. (22))
            F, v = m.wrench, np.asarray(P.C3) * (Jn @ qd)
            assert np.array_equal(t3.A, np.asarray(P.M3)[:, None] * Jn)
            assert np.array_equal(t3.b, F - v - np.sign(v - F) * P.u3m)
    assert ctrl.info["mode"] == 1 and ctrl.info["d_dot"] == -ap.rate
