"""A short 000 run writes the tick log it wrote before: the layout and refactors change no number.

The golden log (``tests/data/golden_polishing.runlog.jsonl``, 0.3 s of the example config with
no comparison runs) was written by this same command. Floats from numba, Pinocchio and MuJoCo
may differ in the last bits on another CPU or library build, so the golden file carries a
fingerprint of where it was written (CPU model name, a hash of the CPU flags, and the versions
of numpy, numba, pinocchio and mujoco): when the fingerprint matches, the log must be identical
byte for byte; when it does not, every line must have the same keys and every number must agree
to 1e-12 (relative to the larger of 1 and its magnitude).

To rewrite the golden copy after an intended change of the numbers:
``STC_WRITE_GOLDEN=1 pytest tests/test_golden_tick_log.py``.
"""

import hashlib
import json
import os
import platform
from pathlib import Path

import pytest

from stc.app.cli import main

ROOT = Path(__file__).parent.parent
CONFIG = ROOT / "examples" / "configs" / "polishing_sawyer.toml"
GOLDEN = Path(__file__).parent / "data" / "golden_polishing.runlog.jsonl"
FINGERPRINT = Path(__file__).parent / "data" / "golden_polishing.fingerprint.json"
TOL = 1e-12


def fingerprint() -> dict:
    """Where a log was written: the CPU, and the libraries whose floats it holds."""
    import mujoco
    import numba
    import numpy
    import pinocchio

    info = {}
    try:  # the first processor's entries; every core of a machine has the same
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            info.setdefault(key.strip(), value.strip())
    except OSError:  # not Linux: the processor string is all there is
        pass
    model, flags = info.get("model name", platform.processor()), info.get("flags", "")
    return {
        "cpu": model,
        "flags_sha256": hashlib.sha256(" ".join(sorted(flags.split())).encode()).hexdigest(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "pinocchio": pinocchio.__version__,
        "mujoco": mujoco.__version__,
    }


def close(a, b, where: str) -> None:
    """``a`` equals ``b`` in structure and to TOL in every number."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and a.keys() == b.keys(), where
        for k in b:
            close(a[k], b[k], f"{where}.{k}")
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            close(x, y, f"{where}[{i}]")
    elif isinstance(b, float) and not isinstance(b, bool):
        assert isinstance(a, int | float), where
        assert abs(a - b) <= TOL * max(1.0, abs(b)), f"{where}: {a!r} != {b!r}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.fixture(scope="module")
def tick_log(tmp_path_factory) -> bytes:
    out = tmp_path_factory.mktemp("golden")
    args = [
        "run",
        str(CONFIG),
        "--set", "scenario.duration_s=0.3",
        "--set", "compare.closed_loop=[]",
        "--set", "compare.replay=[]",
        "--set", "plant.engine=python",  # the reference engine (the "c" one: test_plant_engine)
        "--out", str(out),
    ]  # fmt: skip
    assert main(args) == 0
    (log,) = out.glob("*.runlog.jsonl")
    return log.read_bytes()


def test_the_tick_log_of_a_short_polishing_run_is_the_golden_one(tick_log):
    if os.environ.get("STC_WRITE_GOLDEN"):
        GOLDEN.write_bytes(tick_log)
        FINGERPRINT.write_text(json.dumps(fingerprint(), indent=1) + "\n")
    golden = GOLDEN.read_bytes()
    if json.loads(FINGERPRINT.read_text()) == fingerprint():
        assert tick_log == golden, "same CPU and libraries: the tick log must be byte-identical"
        return
    ours, theirs = tick_log.decode().splitlines(), golden.decode().splitlines()
    assert len(ours) == len(theirs), "a different number of ticks"
    for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        close(json.loads(a), json.loads(b), f"line {i + 1}")
