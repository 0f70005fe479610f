"""`stc sweep` on Dask: a LocalCluster, a separately started scheduler + worker, resume."""

import csv
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stc.app.cli import main
from stc.errors import ConfigError

BASE = """
[scenario]
name = "empty"
duration_s = 0.1
[scene]
robot = "kr6"
[controller]
offset = [0.0, 0.01, 0.0]
[compare]
closed_loop = []
replay = ["daqp"]
"""

SWEEP = """
base = "base.toml"
[sweep]
mode = "grid"
[sweep.grid]
"controller.Kp" = [1.0, 3.0]
"controller.K3p" = [0.5, -1.0]   # -1 is refused by the controller: a failed point
"""


@pytest.fixture
def sweep_file(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "sweep.toml").write_text(SWEEP)
    return tmp_path / "sweep.toml"


def rows(out):
    with open(out / "sweep.csv") as fh:
        return list(csv.DictReader(fh))


def test_localcluster_sweep_records_failures_and_resumes(sweep_file, tmp_path):
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file), "--allow-partial", "--out", str(out)]) == 0
    table = rows(out)
    assert len(table) == 4
    assert sum(r["status"] == "error" for r in table) == 2  # recorded, the sweep went on
    assert all("controller.K3p" in r["error"] for r in table if r["status"] == "error")
    first = json.loads((out / "sweep.json").read_text())
    assert first["executed"] == 4 and first["reused"] == 0
    # as if killed midway: one finished point lost its result
    victim = next(p for p in (out / "points").iterdir() if (p / "result.json").exists())
    (victim / "result.json").unlink()
    assert main(["sweep", str(sweep_file), "--allow-partial", "--out", str(out)]) == 0
    again = json.loads((out / "sweep.json").read_text())
    assert again["executed"] == 1 and again["reused"] == 3  # only the unfinished point re-ran
    assert [r["id"] for r in rows(out)] == [r["id"] for r in table]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_separately_started_scheduler_gives_the_same_table(sweep_file, tmp_path):
    local = tmp_path / "local"
    assert main(["sweep", str(sweep_file), "--allow-partial", "--out", str(local)]) == 0
    bindir = Path(sys.executable).parent
    dask = shutil.which("dask", path=str(bindir)) or shutil.which("dask")
    if dask is None:
        pytest.skip("the dask command is not installed")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    # the worker must import the code under test, not whatever checkout is installed
    repo = str(Path(__file__).resolve().parents[1])
    pythonpath = os.pathsep.join(p for p in (repo, os.environ.get("PYTHONPATH")) if p)
    quiet["env"] = {**os.environ, "PYTHONPATH": pythonpath}
    sched = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], **quiet
    )
    worker = None
    try:
        time.sleep(2.0)
        worker = subprocess.Popen(
            [dask, "worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"], **quiet
        )
        remote = tmp_path / "remote"
        args = ["sweep", str(sweep_file), "--scheduler", addr, "--allow-partial"]
        assert main([*args, "--out", str(remote)]) == 0
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                p.wait(timeout=20)
    keep = ("id", "controller.Kp", "controller.K3p", "status", "tip_error_rms_m", "replay_max_rel")
    strip = [{k: r[k] for k in keep} for r in rows(remote)]
    assert strip == [{k: r[k] for k in keep} for r in rows(local)]  # runs are deterministic


def test_bad_sweep_files_name_the_key(tmp_path):
    (tmp_path / "s.toml").write_text('base = "missing.toml"\n')
    with pytest.raises(ConfigError, match="base"):
        from stc.app.sweep import load_sweep

        load_sweep(tmp_path / "s.toml")
