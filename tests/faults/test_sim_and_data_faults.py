"""Faults 19-25: MuJoCo divergence, non-finite commands, crashes and what they leave behind."""

import json
import os
import warnings

import numpy as np
import pytest

from sim.loop import run_loop
from sim.plant import Plant, SimulationDiverged
from sim.record import RunLog, TornRecordWarning, read_log, write_manifest
from sim.scenes.base import EmptyScene
from solvers import make_resolver
from stc.app.cli import main
from stc.atomic import write_json_atomic
from stc.controllers.hold_press import HoldPress, HoldPressParams
from stc.errors import NonFiniteError
from stc.measurement import Command

CONFIG = """
[scenario]
name = "empty"
duration_s = 0.3
[scene]
robot = "kr6"
[controller]
offset = [0.0, 0.02, 0.0]
[compare]
closed_loop = ["cascade:daqp"]
replay = ["daqp"]
"""


class Kick(EmptyScene):
    """An empty scene that makes the state explode at a given time (a fault injection)."""

    def __init__(self, robot, at):
        super().__init__(robot)
        self.at = at

    def before_substep(self, model, data):
        if data.time >= self.at:
            data.qvel[1] = 1e14


def test_19_divergence_raises_with_time_and_dof_and_the_reset_state_is_never_logged(tmp_path):
    plant = Plant(Kick("sawyer", at=0.1))
    ctrl = HoldPress(plant.robot, HoldPressParams(), make_resolver("pinv"), plant.config.Ts)
    path = tmp_path / "log.jsonl"
    with (
        pytest.raises(SimulationDiverged, match=r"at t = 0\.10\d+ s \(dof/index \d+\)"),
        RunLog(path) as log,
    ):
        run_loop(plant, ctrl, 1.0, log)
    _, records = read_log(path)
    assert records and max(r["t"] for r in records) <= 0.1 + 1e-9  # up to the last good sample
    assert all(np.all(np.isfinite(r["q"])) and np.all(np.abs(r["qd"]) < 1e3) for r in records)


def test_20_a_non_finite_command_never_reaches_mujoco():
    plant = Plant(EmptyScene("sawyer"))
    held = plant._q_ref.copy()
    with pytest.raises(NonFiniteError):
        plant.apply(Command("position", np.full(7, np.nan)))
    np.testing.assert_array_equal(plant._q_ref, held)  # the previous command is still held
    plant.step()
    assert np.all(np.isfinite(plant.data.ctrl))  # MuJoCo would zero every control on a NaN


def test_21_a_crash_mid_run_keeps_the_log_so_far_and_earlier_runs_untouched(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(CONFIG)
    first = tmp_path / "first"
    assert main(["run", str(cfg), "--out", str(first)]) == 0
    kept = (first / "pinv.runlog.jsonl").read_bytes()
    plant = Plant(Kick("kr6", at=0.05))  # a second run that crashes, logging elsewhere
    ctrl = HoldPress(plant.robot, HoldPressParams(), make_resolver("pinv"), plant.config.Ts)
    with pytest.raises(SimulationDiverged), RunLog(tmp_path / "second.jsonl") as log:
        run_loop(plant, ctrl, 1.0, log)
    assert read_log(tmp_path / "second.jsonl")[1]  # readable, with the ticks before the crash
    assert (first / "pinv.runlog.jsonl").read_bytes() == kept


def test_22_a_crash_while_writing_results_never_leaves_a_half_written_file(tmp_path):
    write_manifest(tmp_path, {"status": "finished", "metrics": {"a": 1.0}})
    good = (tmp_path / "manifest.json").read_text()
    with pytest.raises(TypeError):
        write_json_atomic(tmp_path / "manifest.json", {"status": object()})  # fails mid-way
    assert (tmp_path / "manifest.json").read_text() == good
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_23_a_torn_last_record_is_skipped_with_a_warning(tmp_path):
    p = tmp_path / "log.jsonl"
    with RunLog(p) as log:
        for k in range(3):
            log.write({"t": 0.01 * k, "q": [0.1, 0.2]})
    p.write_bytes(p.read_bytes()[:-9])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, records = read_log(p)
    assert len(records) == 2 and any(issubclass(w.category, TornRecordWarning) for w in caught)


def test_24_an_interrupted_run_reruns_only_what_did_not_finish(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out)]) == 0
    (out / "cascade_daqp.metrics.json").unlink()  # as if killed during the comparison run
    pinv_log = (out / "pinv.runlog.jsonl").read_bytes()
    assert main(["run", str(cfg), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["reused_runs"] == ["pinv"]  # not redone
    assert metrics["cascade:daqp/rerun"] is True  # flagged
    assert (out / "cascade_daqp.runlog.jsonl.interrupted-1").exists()  # set aside, not lost
    assert (out / "pinv.runlog.jsonl").read_bytes() == pinv_log


def test_25_unwritable_or_full_output_is_refused_before_the_run(tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["backends", "--out", str(blocker / "out")]) == 2
    assert "not writable" in capsys.readouterr().err
    monkeypatch.setenv("STC_MIN_FREE_MB", str(10**12))  # more than any disk holds
    assert main(["backends", "--out", str(tmp_path / "out")]) == 2
    assert "MiB free, a run needs" in capsys.readouterr().err
    assert not (tmp_path / "out" / "backends.json").exists()
