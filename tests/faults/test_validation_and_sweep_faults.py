"""Faults of issue #14 caught before work starts (every object of the job built first; bad
``--out``, ``STC_MIN_FREE_MB``, sweep files), the free-space watch during a run, and sweeps
that must not pass for whole when points failed or their config changed.
"""

import json

import pytest

from stc.app.cli import main
from stc.app.experiment import run_experiment
from stc.app.sweep import load_sweep
from stc.config import load_config
from stc.errors import ConfigError, OutOfSpace

CONFIG = """
[scenario]
name = "empty"
duration_s = 0.2
[scene]
robot = "kr6"
[controller]
offset = [0.0, 0.02, 0.0]
[compare]
closed_loop = []
replay = ["daqp"]
"""

SWEEP = """
base = "base.toml"
[sweep]
mode = "grid"
[sweep.grid]
"controller.K3p" = [0.5, -1.0]   # -1 is refused by the controller: a failed point
[sweep.set]
"scenario.duration_s" = 0.1
"""


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text(CONFIG)
    return str(p)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ('compare.closed_loop=["cascade:nosuch"]', "compare.closed_loop[0]"),
        ('compare.replay=["nosuch"]', "compare.replay"),
        ("resolver.backend=daqp", "resolver.backend"),  # pinv would run and record it
        ("safety.max_forc=3", "safety.max_forc"),
        ("plant.servo=torque", "plant.servo"),
    ],
)
def test_every_object_of_the_job_is_checked_before_anything_is_written(
    config, tmp_path, capsys, override, key
):
    out = tmp_path / "out"
    assert main(["run", config, "--set", override, "--out", str(out)]) == 2
    assert key in capsys.readouterr().err
    written = [p.name for p in out.iterdir()] if out.exists() else []
    assert written in ([], [".stc.lock"])  # no log, no manifest, no run


def test_an_empty_out_and_a_non_number_free_space_bound_are_refused(tmp_path, capsys, monkeypatch):
    assert main(["backends", "--out", ""]) == 2
    assert "'--out'" in capsys.readouterr().err
    monkeypatch.setenv("STC_MIN_FREE_MB", "nan")  # NaN compares false: it turned the check off
    assert main(["backends", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "STC_MIN_FREE_MB" in err and "'nan'" in err
    assert not (tmp_path / "out" / "backends.json").exists()


def test_free_space_is_watched_during_the_run_and_it_stops_cleanly(config, tmp_path, monkeypatch):
    monkeypatch.setattr("stc.app.experiment.SPACE_CHECK_BYTES", 4000)  # a check every few ticks
    monkeypatch.setenv("STC_MIN_FREE_MB", str(10**12))  # "the disk filled" after the start
    out = tmp_path / "out"
    with pytest.raises(OutOfSpace, match="MiB free"):
        run_experiment(load_config(config, ["scenario.duration_s=1.0"]), out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"].startswith("failed: OutOfSpace")
    ticks = (out / "pinv.runlog.jsonl").read_text().count("\n") - 1
    assert 0 < ticks < 50  # stopped early, the log so far kept
    assert not (out / "pinv.metrics.json").exists()


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ('[sweep]\nmode = "random"\nsamples = "ten"\n', "sweep.samples"),
        ('[sweep]\nmode = "random"\nsamples = -3\n', "sweep.samples"),
        ("sweep = 3\n", "sweep"),
        ("[sweep]\ngrid = 3\n", "sweep.grid"),
        ("[sweep]\nset = [1]\n", "sweep.set"),
        ("[sweep\n", "not valid TOML"),
    ],
)
def test_bad_sweep_files_are_typed_errors_naming_the_key(tmp_path, body, key):
    (tmp_path / "base.toml").write_text(CONFIG)
    (tmp_path / "s.toml").write_text('base = "base.toml"\n' + body)
    with pytest.raises(ConfigError, match=key.replace("[", r"\[")):
        load_sweep(tmp_path / "s.toml")


def test_a_sweep_with_failed_points_fails_unless_partial_is_allowed_and_a_changed_config_reruns(
    tmp_path, capsys
):
    (tmp_path / "base.toml").write_text(CONFIG)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    out = tmp_path / "out"
    args = ["sweep", str(tmp_path / "sweep.toml"), "--workers", "1", "--out", str(out)]
    assert main(args) == 1  # one point of two failed: not a result
    assert "controller.K3p" in capsys.readouterr().err  # the failure is printed
    first = json.loads((out / "sweep.json").read_text())
    assert first["failed"] == 1 and first["failures"][0]["params"] == {"controller.K3p": -1.0}
    assert main([*args, "--allow-partial"]) == 0
    assert json.loads((out / "sweep.json").read_text())["reused"] == 2
    (tmp_path / "sweep.toml").write_text(SWEEP.replace("= 0.1", "= 0.2"))  # [sweep.set] changed
    assert main([*args, "--allow-partial"]) == 0
    again = json.loads((out / "sweep.json").read_text())
    assert again["reused"] == 0 and again["executed"] == 2  # no old numbers under a new config
    results = [json.loads(p.read_text()) for p in (out / "points").glob("*/result.json")]
    assert sorted(r["metrics"]["ticks"] for r in results if r["status"] == "ok") == [5, 10]
