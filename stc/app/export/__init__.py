"""``stc export RUN_DIR --format parquet|csv|mcap``: a run folder's logs for other tools.

The logs of a run folder are its ``<label>.runlog.jsonl`` (one per resolver) and, beside each,
``<label>.timing.jsonl`` (wall-clock solve times, kept out of the tick log so that it stays
reproducible byte for byte). ``parquet`` and ``csv`` write one table per log (``<label>.parquet``,
``<label>.timing.parquet``; :mod:`stc.app.export.table` gives the column naming rule), ``mcap``
one file per label with both logs (``<label>.mcap``; :mod:`stc.app.export.mcap_` gives the topic
table). Every file is written to a temporary name and renamed, so it is complete or absent.

A folder with no tick log, an empty log (no tick: a run aborted before its first), a corrupt log,
and an unknown format are typed errors; a torn last record (a crash mid-write) is skipped with
``read_log``'s warning and the rest exported. A folder whose run is still being written (another
stc command holds its lock) is refused: its logs are not finished.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from sim.record import read_log
from stc.app.export.csv_ import sidecar, sidecar_path, write_csv
from stc.app.export.mcap_ import merge_timing, write_mcap
from stc.app.export.parquet import write_parquet
from stc.app.export.table import to_table
from stc.app.outdir import LOCK_NAME
from stc.atomic import write_text_atomic
from stc.errors import ConfigError, InputValueError

#: the formats of ``stc export``; ``qpbenchmark`` is the cascade's level QPs of the run
#: (:mod:`stc.app.qpbench`), the others the tick logs as tables or MCAP
FORMATS = ("parquet", "csv", "mcap", "qpbenchmark")
RUNLOG, TIMING = ".runlog.jsonl", ".timing.jsonl"


def check_formats(formats: list[str]) -> list[str]:
    """The formats asked for, each known (a :class:`ConfigError` naming ``--format`` if not)."""
    if not formats:
        raise ConfigError("--format", f"needs one of {', '.join(FORMATS)}")
    for f in formats:
        if f not in FORMATS:
            raise ConfigError("--format", f"unknown format {f!r}; known: {', '.join(FORMATS)}")
    return list(dict.fromkeys(formats))


def find_logs(run_dir: Path) -> dict[str, tuple[Path, Path | None]]:
    """``{label stem: (tick log, timing log or None)}`` of a run folder."""
    if not run_dir.is_dir():
        raise InputValueError(f"{str(run_dir)!r} is not a folder (a run folder of 'stc run')")
    logs = {}
    for path in sorted(run_dir.glob(f"*{RUNLOG}")):
        stem = path.name.removesuffix(RUNLOG)
        timing = run_dir / f"{stem}{TIMING}"
        logs[stem] = (path, timing if timing.is_file() else None)
    if not logs:
        raise InputValueError(f"{str(run_dir)!r} holds no run log (*{RUNLOG}): nothing to export")
    return logs


def load(path: Path) -> tuple[dict, list[dict]]:
    """``read_log`` with its errors typed; an empty log (no record) is an error too."""
    try:
        header, records = read_log(path)
    except (ValueError, OSError) as exc:
        raise InputValueError(f"{path}: cannot be exported: {exc}") from exc
    if not records:
        raise InputValueError(f"{path}: the log has no tick (a run stopped before its first)")
    return header, records


@contextlib.contextmanager
def not_being_written(run_dir: Path) -> Iterator[None]:
    """Hold a shared lock on the run folder's lock (if it has one) for the block: a run writing
    there holds it exclusively, so its unfinished logs are refused, and it cannot start midway."""
    try:
        fd = os.open(run_dir / LOCK_NAME, os.O_RDONLY)
    except FileNotFoundError:  # not made by an stc command (or by an older one): nothing to ask
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip()
            raise InputValueError(
                f"{str(run_dir)!r} is being written by process {pid or '?'}: export it when that "
                "command has ended"
            ) from None
        yield
    finally:
        os.close(fd)


@contextlib.contextmanager
def _atomic(path: Path) -> Iterator[Path]:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def export_logs(
    logs: dict[str, tuple[Path, Path | None]], out: Path, formats: list[str]
) -> list[Path]:
    """Write every log in every format into ``out``; returns the files written."""
    written = []
    for stem, (runlog, timing) in logs.items():
        header, records = load(runlog)
        tables = [(stem, to_table(header, records, runlog.name))]
        timing_log = None
        if timing is not None:
            timing_log = load(timing)
            tables.append((f"{stem}.timing", to_table(*timing_log, timing.name)))
        for fmt in formats:
            if fmt == "mcap":
                path = out / f"{stem}.mcap"
                merged = merge_timing(records, timing_log[1] if timing_log else [], runlog.name)
                with _atomic(path) as tmp:
                    write_mcap(header, merged, tmp, runlog.name)
                written.append(path)
                continue
            for name, table in tables:
                path = out / f"{name}.{fmt}"
                with _atomic(path) as tmp:
                    (write_parquet if fmt == "parquet" else write_csv)(table, tmp)
                written.append(path)
                if fmt == "csv":
                    written.append(write_text_atomic(sidecar_path(path), sidecar(table)))
    return written


def default_out(run_dir: str | Path) -> Path:
    """Where the files go without ``--out``: ``RUN_DIR/export``."""
    return Path(run_dir) / "export"


def check(run_dir: str | Path, formats: list[str]) -> tuple[dict, list[str]]:
    """The logs of ``run_dir`` and the formats, checked (typed errors) before anything is made."""
    formats = check_formats(formats)
    return find_logs(Path(run_dir)), formats


def export_run(run_dir: str | Path, out: Path, formats: list[str]) -> list[Path]:
    """Export the run folder ``run_dir`` into the (checked, locked) folder ``out``."""
    logs, formats = check(run_dir, formats)
    run_dir, out = Path(run_dir), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if run_dir.resolve() == out.resolve():  # its lock is ours already
        return export_logs(logs, out, formats)
    with not_being_written(run_dir):
        return export_logs(logs, out, formats)
