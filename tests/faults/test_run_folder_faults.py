"""Faults of the run folder (issue #14): one folder per command, caches keyed by the whole
config, abort reasons kept, signals handled, strict JSON, one file mode, MuJoCo's log inside.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim.record import read_log
from stc.app.cli import main
from stc.app.outdir import LOCK_NAME, locked
from stc.atomic import write_json_atomic

REPO = Path(__file__).resolve().parents[2]
POLISHING = str(REPO / "examples" / "configs" / "polishing_sawyer.toml")
SHORT = ["--set", "compare.closed_loop=[]", "--set", 'compare.replay=["daqp"]']

CONFIG = """
[scenario]
name = "empty"
duration_s = 0.2
[scene]
robot = "kr6"
[controller]
offset = [0.0, 0.02, 0.0]
[compare]
closed_loop = ["cascade:daqp"]
replay = ["daqp"]
"""


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text(CONFIG)
    return str(p)


def strict_json(path: Path):
    """Parse as a strict JSON reader would: NaN and Infinity are not JSON."""

    def refuse(name):
        raise ValueError(f"{path.name}: {name} is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def cli(*args, **kwargs):
    """``stc`` in a separate process, from the repository (its own code)."""
    return subprocess.Popen(
        [sys.executable, "-m", "stc.app.cli", *args],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


# -- 2: one command per --out ---------------------------------------------------------------
def test_a_second_command_on_a_locked_out_fails_at_once_naming_folder_and_pid(config, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with locked(out):  # this process is "the first run"
        second = cli("run", config, "--out", str(out))
        _, err = second.communicate(timeout=120)
    assert second.returncode == 2
    assert "OutputLocked" not in err and str(out) in err and f"process {os.getpid()}" in err
    assert not list(out.glob("*.jsonl")) and not (out / "manifest.json").exists()  # untouched
    # the holder is gone: its lock file stays but blocks nobody (the kernel released the flock)
    assert (out / LOCK_NAME).read_text().strip() == str(os.getpid())
    assert main(["backends", "--out", str(out)]) == 0


# -- 3: caches keyed by the config and the version; a log that is gone is not reused ---------
def test_a_rejected_config_touches_nothing_and_a_rerun_reuses_only_what_has_its_log(
    config, tmp_path, capsys
):
    out = tmp_path / "out"
    assert main(["run", config, "--out", str(out)]) == 0
    log = (out / "pinv.runlog.jsonl").read_bytes()
    assert main(["run", config, "--set", "controller.Kcc=1", "--out", str(out)]) == 2
    assert not list(out.glob("*.interrupted-*"))  # nothing set aside for a config never run
    assert (out / "pinv.runlog.jsonl").read_bytes() == log
    capsys.readouterr()
    assert main(["run", config, "--out", str(out)]) == 0
    assert strict_json(out / "metrics.json")["reused_runs"] == ["pinv", "cascade:daqp"]
    err = capsys.readouterr().err
    assert f"reusing run pinv from {out / 'pinv.metrics.json'}" in err  # said, with the file
    (out / "cascade_daqp.runlog.jsonl").unlink()  # numbers whose log is gone: not current
    assert main(["run", config, "--out", str(out)]) == 0
    assert strict_json(out / "metrics.json")["reused_runs"] == ["pinv"]
    capsys.readouterr()
    assert main(["run", config, "--force", "--out", str(out)]) == 0
    assert strict_json(out / "metrics.json")["reused_runs"] == []
    assert "reusing" not in capsys.readouterr().err


def test_a_replay_is_reused_only_for_its_own_config_and_stc_version(config, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert main(["run", config, "--out", str(out)]) == 0
    replay = strict_json(out / "replay.json")
    assert replay["backends"] == ["daqp"] and replay["config_hash"]
    other = ["--set", 'compare.replay=["nosuch"]', "--out", str(out)]
    assert main(["run", config, *other]) == 2  # refused before the run, twice: never the
    assert main(["run", config, *other]) == 2  # earlier replay shown as this one's
    monkeypatch.setattr("stc.app.run_folder.__version__", "99.0")  # another stc: nothing reused
    assert main(["run", config, "--out", str(out)]) == 0
    assert strict_json(out / "metrics.json")["reused_runs"] == []


# -- 4: the reason of an abort is kept whatever the tick; signals --------------------------
@pytest.mark.parametrize(
    ("override", "reason"),
    [("safety.max_force=0.5", "RunAborted"), ("plant.velocity_gain=1e12", "SimulationDiverged")],
)
def test_an_abort_at_the_first_tick_keeps_its_reason(tmp_path, override, reason, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo's log must land in --out, not here
    out = tmp_path / "out"
    args = ["run", POLISHING, "--set", override, "--set", "scenario.duration_s=0.2", *SHORT]
    assert main([*args, "--out", str(out)]) == 1
    metrics = strict_json(out / "metrics.json")
    manifest = strict_json(out / "manifest.json")
    assert metrics["ticks"] <= 1 and metrics["aborted"].startswith(reason)
    assert manifest["status"] == "aborted" and manifest["metrics"]["aborted"] == metrics["aborted"]
    assert "joints.png" in manifest["plots"] or metrics["ticks"] == 0
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    if reason == "SimulationDiverged":
        assert "unstable" in (out / "mujoco.log").read_text()


@pytest.mark.parametrize("duration", ["0.001", "1e23"])
def test_a_duration_with_no_tick_or_too_many_is_refused_naming_the_key(tmp_path, capsys, duration):
    args = ["run", POLISHING, "--set", f"scenario.duration_s={duration}", *SHORT]
    assert main([*args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "scenario.duration_s" in err and "250000 ticks" in err
    assert not (tmp_path / "out" / "manifest.json").exists()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_close_the_logs_and_write_an_interrupted_manifest(config, tmp_path, sig):
    out = tmp_path / "out"
    run = cli("run", config, "--set", "scenario.duration_s=60", "--out", str(out))
    log = out / "pinv.runlog.jsonl"
    deadline = time.monotonic() + 120
    while not (log.exists() and log.read_text().count("\n") > 3):
        assert run.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    run.send_signal(sig)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 128 + sig
    manifest = strict_json(out / "manifest.json")
    assert manifest["status"] == f"interrupted: {signal.Signals(sig).name}"
    assert read_log(log)[1]  # closed and readable
    assert not (out / "pinv.metrics.json").exists()  # an unfinished run is never reusable


# -- 7: strict JSON, one file mode -----------------------------------------------------------
def test_json_is_strict_and_every_file_gets_the_mode_of_a_plain_open(tmp_path):
    path = write_json_atomic(tmp_path / "m.json", {"a": float("nan"), "b": [float("inf"), 1.5]})
    assert strict_json(path) == {"a": None, "b": [None, 1.5]}
    plain = tmp_path / "plain"
    plain.write_text("")
    assert path.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777
