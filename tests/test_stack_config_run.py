"""The example stacks in closed loop on the plant: the Panda (and the UR5) pressing 10 N on the
surface scene while tracing a circle; `stc equiv --config` replaying every tick."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from stc.app.cli import main
from stc.config import load_config

CONFIGS = Path(__file__).resolve().parent.parent / "examples" / "configs"
SHORT = ["compare.closed_loop=[]", 'compare.replay=["daqp"]']


def _robots_installed() -> bool:
    from stc.errors import MissingExtra
    from stc.robots.example_robots import urdf_path

    try:
        urdf_path("panda")
    except MissingExtra:
        return False
    return True


needs_robots = pytest.mark.skipif(not _robots_installed(), reason="example-robot-data missing")


@needs_robots
def test_panda_stack_presses_10_N_and_traces_the_circle(tmp_path):
    from stc.app.experiment import run_experiment

    cfg = load_config(CONFIGS / "stack_panda.toml", [*SHORT, "scenario.duration_s=4.0"])
    m = run_experiment(cfg, tmp_path)
    assert m["ticks"] == 200 and m["unsolved_ticks"] == 0 and not m["aborted"]
    assert m["contact_lost_s"] == 0.0 and m["first_contact_s"] < 1.0
    assert abs(m["force_final_N"] - (-10.0)) < 0.5  # settled at the target: within the band
    assert m["tracking_rmse_m"] < 0.005  # the circle has run a sixth of a turn
    assert m["replay_max_rel"] < 1e-9


@needs_robots
def test_ur5_config_differs_from_the_panda_only_in_robot_and_frames():
    panda = load_config(CONFIGS / "stack_panda.toml")
    ur5 = load_config(CONFIGS / "stack_ur5.toml")
    assert panda.robot != ur5.robot
    for table in ("scenario", "resolver", "compare", "equiv", "safety"):
        assert getattr(panda, table) == getattr(ur5, table), table
    assert panda.plant == ur5.plant and panda.controller == ur5.controller

    def no_frames(stack):
        return [[{k: v for k, v in t.items() if k != "frame"} for t in lv["task"]]
                for lv in stack["level"]]  # fmt: skip

    assert no_frames(panda.stack) == no_frames(ur5.stack)


@needs_robots
def test_ur5_stack_runs(tmp_path):
    from stc.app.experiment import run_experiment

    cfg = load_config(CONFIGS / "stack_ur5.toml", [*SHORT, "scenario.duration_s=3.0"])
    m = run_experiment(cfg, tmp_path)
    assert m["unsolved_ticks"] == 0 and not m["aborted"]
    assert abs(m["force_final_N"] - (-10.0)) < 1.0
    assert m["replay_max_rel"] < 1e-9


@needs_robots
def test_equiv_config_replays_every_tick(tmp_path, capsys):
    args = ["equiv", "--config", str(CONFIGS / "stack_panda.toml"), "--backend", "daqp"]
    args += ["--backend", "quadprog", "--set", "scenario.duration_s=1.0", "--out", str(tmp_path)]
    assert main(args) == 0
    # the replays show their progress too (minutes with inequality rows): one step per resolver
    err = capsys.readouterr().err
    assert "replay: 3/3" in err and "cascade:quadprog" in err, err
    data = json.loads((tmp_path / "equiv.json").read_text())
    assert data["closed_loop"]["ticks"] == 50 and data["tolerance"] == 1e-9
    assert set(data["backends"]) == {"cascade:daqp", "cascade:quadprog"}
    for entry in data["backends"].values():
        assert entry["draws"] == 50 and entry["failures"] == 0 and entry["max_rel"] < 1e-9
    # a tolerance nothing can meet fails with the exit code of `stc equiv`
    code = main([*args[:-2], "--tolerance", "0", "--out", str(tmp_path / "strict")])
    assert code == 1


def test_bench_config_times_the_stack_and_the_peers(tmp_path):
    from stc.app.bench.stack import run_stack_bench

    frame = {"type": "FrameTask", "frame": "tool", "kp": 25.0, "kd": 10.0}
    frame["target"] = {"kind": "circle", "radius": 0.03, "period": 2.0}
    cfg = load_config(
        {
            "scenario": {"name": "empty", "controller": "stack", "duration_s": 1.0},
            "robot": {"name": "sawyer", "options": {"tool_length": 0.032}},
            "plant": {"Ts": 0.01, "timestep": 0.001},
            "stack": {
                "level": [
                    {"task": [frame]},
                    {"task": [{"type": "PostureTask", "kp": 1.0, "kd": 2.0}]},
                ]
            },
        }
    )
    data = run_stack_bench(cfg, tmp_path, quick=True)
    saved = json.loads((tmp_path / "bench.json").read_text())
    assert saved["config"] == data["config"] and data["config"]["levels"] == 2
    solves = {c["resolver"]: c for c in data["cases"] if c["name"] == "solve_stack"}
    ticks = {c["resolver"]: c for c in data["cases"] if c["name"] == "tick_stack"}
    assert "pinv:jacobi" in solves and "cascade:daqp" in solves
    assert all(c["max_rel_vs_recorded"] < 1e-9 for c in solves.values())
    assert {"pinv", "cascade:daqp"} <= set(ticks)
    assert all(c["median_us"] > 0 and c["ticks"] == 100 for c in ticks.values())
    # whole ticks: stc's with Python and compiled rows (the compiled rows equal to the Python
    # ones on every recorded tick), and the peers'; no timing asserted
    whole = {t["name"]: t for t in data["ticks"]}
    stc = {f"stc {c}tick {r}" for c in ("", "compiled ") for r in ("pinv", "cascade:daqp-c")}
    assert stc | {"stc set_targets"} <= set(whole)
    assert all({"median_us", "p99_us", "max_us"} <= set(t) for t in whole.values())
    rows = data["compiled_rows"]
    assert rows["checks"] == 100 and rows["failures"] == 0 and rows["max_rel_vs_python"] < 1e-9
    assert saved["compiled_rows"] == rows
    peers = {p["name"] for p in data["peers"]}
    try:
        import mink  # noqa: F401
        import pink  # noqa: F401
    except ImportError:
        return
    assert peers == {"pink.solve_ik", "mink.solve_ik"} and data["peers_skipped"] == ""
    assert {"pink tick", "mink tick"} <= set(whole)
    assert set(data["tick_ratios"]["pink tick"]) == stc | {"stc compiled tick pinv unchecked"}
    assert all(r["median"] > 0 for r in data["tick_ratios"]["pink tick"].values())


def test_bench_config_names_why_a_stack_has_no_peers(tmp_path):
    from stc.app.bench.stack import peer_expressible
    from stc.app.build import build_closed_loop

    cfg = load_config(CONFIGS / "stack_panda.toml") if _robots_installed() else None
    if cfg is None:
        pytest.skip("example-robot-data missing")
    controller = build_closed_loop(cfg, cfg.resolver)[1]
    ok, why = peer_expressible(controller)
    assert not ok and "ForceTask" in why


@needs_robots
def test_equiv_config_replays_inequality_rows_and_skips_the_backends_without_them(tmp_path):
    # the Panda stack with joint limits posed for the next sample (inequality rows at every
    # tick): daqp replays them, the compiled daqp-c (equality rows only) is reported skipped
    text = (CONFIGS / "stack_panda.toml").read_text()
    text += (
        '\n[[stack.level]]\n[[stack.level.task]]\ntype = "JointLimitTask"\nmargin = 0.2\n'
        'gain = 1.0\nswitching = "discrete"\n'
    )
    cfg = tmp_path / "discrete.toml"
    cfg.write_text(text)
    args = ["equiv", "--config", str(cfg), "--backend", "daqp", "--backend", "daqp-c"]
    args += ["--set", "scenario.duration_s=0.5", "--out", str(tmp_path / "out")]
    assert main(args) == 0
    data = json.loads((tmp_path / "out" / "equiv.json").read_text())
    assert data["backends"]["cascade:daqp-c"] == {"skipped": "capabilities: no inequality_rows"}
    daqp = data["backends"]["cascade:daqp"]
    assert daqp["draws"] == 25 and daqp["failures"] == 0 and daqp["max_rel"] < 1e-9


def test_a_compare_run_that_cannot_take_the_config_is_named(tmp_path, capsys):
    # 003 in discrete switching poses inequality rows; its QP-native compare run cannot: the
    # error names the compare entry, before anything is run or written
    args = ["run", str(CONFIGS / "spray_puma560.toml"), "--set", "controller.switching=discrete"]
    assert main([*args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "compare.closed_loop[1]" in err and "'cascade:daqp:native'" in err, err
    out = tmp_path / "out"
    assert not out.exists() or {p.name for p in out.iterdir()} <= {".stc.lock"}
