"""Run logs that survive a crash, and a manifest that is never half-written.

The log is JSON Lines, one record per tick, appended and flushed as the run goes: a crash loses
at most the record being written, and :func:`read_log` skips a torn last line with a warning.
Floats are written with Python's shortest round-trip repr, so a log read back is bitwise the
run's numbers (two runs of one config compare equal byte for byte). The manifest (what ran, with
which versions, the metrics) is written atomically when the run ends.
"""

from __future__ import annotations

import contextlib
import json
import warnings
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from stc.atomic import write_json_atomic

FORMAT = "stc-runlog/1"


class TornRecordWarning(UserWarning):
    """The last line of a log was cut short by a crash and was skipped."""


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


class RunLog:
    """Append-only tick log at ``path`` (``.jsonl``), opened on construction.

    Refuses to overwrite an existing log: earlier runs are never touched by a new one.
    ``space_check`` (if given) is called after every ``check_every`` bytes written: a long run
    must stop cleanly when the disk fills, not only be checked at its start.
    """

    def __init__(
        self,
        path: str | Path,
        header: dict | None = None,
        space_check: Callable[[], None] | None = None,
        check_every: int = 2**20,
    ):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "x", encoding="utf-8")  # noqa: SIM115 - closed in close()
        self._space_check, self._check_every, self._unchecked = space_check, check_every, 0
        self.write({"format": FORMAT, **(header or {})})

    def write(self, record: dict) -> None:
        line = json.dumps(_plain(record), separators=(",", ":"), allow_nan=True) + "\n"
        self._fh.write(line)
        self._fh.flush()
        self._unchecked += len(line)
        if self._space_check is not None and self._unchecked >= self._check_every:
            self._unchecked = 0
            self._space_check()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_log(path: str | Path) -> tuple[dict, list[dict]]:
    """``(header, records)`` of a log; a torn last line is skipped with a warning."""
    lines = Path(path).read_text(encoding="utf-8").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    records = []
    for i, line in enumerate(lines):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as exc:
            if i == len(lines) - 1:
                warnings.warn(
                    f"{path}: last record (line {i + 1}) is torn and was skipped",
                    TornRecordWarning,
                    stacklevel=2,
                )
                break
            raise ValueError(f"{path}: line {i + 1} is corrupt: {exc}") from exc
    if not records or records[0].get("format") != FORMAT:
        raise ValueError(f"{path}: not an {FORMAT} log")
    return records[0], records[1:]


def columns(records: list[dict], key: str) -> np.ndarray:
    """Stack one field of every record into an array (ticks along axis 0)."""
    return np.asarray([r[key] for r in records], dtype=float)


def write_manifest(folder: str | Path, manifest: dict) -> Path:
    """``manifest.json`` in ``folder``, written atomically."""
    return write_json_atomic(Path(folder) / "manifest.json", _plain(manifest))


@contextlib.contextmanager
def mujoco_log(path: Path):
    """MuJoCo's warning log goes to ``path`` for the ``with`` block (not ``MUJOCO_LOG.TXT`` in
    whatever the working directory is); the previous setting is restored after."""
    config = mujoco.MjLogConfig.get()
    previous = config.logfile
    config.logfile = str(path)
    config.set()
    try:
        yield path
    finally:
        config = mujoco.MjLogConfig.get()
        config.logfile = previous
        config.set()
