"""`stc run`: metrics, logs, plots and manifest; determinism; a crash keeps the log so far."""

import json

import numpy as np
import pytest

from sim.loop import run_loop
from sim.plant import Plant
from sim.record import RunLog, read_log
from sim.scenes.base import EmptyScene
from solvers import make_resolver
from stc.app.cli import main
from stc.controllers.hold_press import HoldPress, HoldPressParams
from stc.errors import NonFiniteError
from stc.measurement import Command

CONFIG = """
[scenario]
name = "empty"
duration_s = 0.6
[scene]
robot = "kr6"
[controller]
offset = [0.0, 0.03, -0.03]
[compare]
closed_loop = ["cascade:daqp"]
replay = ["daqp", "quadprog"]
"""


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text(CONFIG)
    return p


def test_run_writes_metrics_logs_plots_and_manifest(tmp_path, config):
    out = tmp_path / "out"
    assert main(["run", str(config), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "empty"
    assert metrics["resolver"] == "pinv" and metrics["backend"] == "none"
    assert metrics["ticks"] == 30
    assert metrics["replay_max_rel"] <= 1e-8  # tick replay through daqp and quadprog
    # the closed-loop cascade run lands on the same trajectory
    assert abs(metrics["cascade:daqp/tip_error_rms_m"] - metrics["tip_error_rms_m"]) < 1e-9
    for name in ("joints.png", "solve_time.png", "tip_error.png", "pinv.runlog.jsonl"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "manifest.json").read_text())["status"] == "finished"


def test_two_runs_of_one_config_write_identical_logs(tmp_path, config):
    for name in ("a", "b"):
        assert (
            main(
                [
                    "run",
                    str(config),
                    "--set",
                    "compare.closed_loop=[]",
                    "--out",
                    str(tmp_path / name),
                ]
            )
            == 0
        )
    a = (tmp_path / "a" / "pinv.runlog.jsonl").read_bytes()
    b = (tmp_path / "b" / "pinv.runlog.jsonl").read_bytes()
    assert a == b


def test_unknown_scene_and_controller_keys_are_named(tmp_path, config, capsys):
    assert main(["run", str(config), "--set", "scenario.name=kitchen", "--out", str(tmp_path)]) == 2
    assert "scenario.name" in capsys.readouterr().err
    assert main(["run", str(config), "--set", "controller.gain=3", "--out", str(tmp_path)]) == 2
    assert "controller.gain" in capsys.readouterr().err


class NanAfter(HoldPress):
    """HoldPress whose command turns non-finite after a few ticks (an injected fault)."""

    def __init__(self, *args, after=5):
        super().__init__(*args)
        self.count, self.after = 0, after

    def step(self, m):
        cmd = super().step(m)
        self.count += 1
        if self.count > self.after:
            value = cmd.value.copy()
            value[2] = np.nan
            return Command("position", value, cmd.qd_ff)
        return cmd


def test_nan_command_raises_typed_error_and_the_log_stays_readable(tmp_path):
    plant = Plant(EmptyScene("sawyer"))
    ctrl = NanAfter(plant.robot, HoldPressParams(), make_resolver("pinv"), plant.config.Ts)
    path = tmp_path / "log.jsonl"
    with pytest.raises(NonFiniteError, match=r"command.value.*\(2,\)"), RunLog(path) as log:
        run_loop(plant, ctrl, 1.0, log)
    _, records = read_log(path)
    assert len(records) == 5  # every tick before the fault, none after
