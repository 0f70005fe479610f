"""The ``--out`` folder of a command: checked, locked for the whole command, watched for space.

Two commands writing one folder would mix their results (the second renames the first's open
log, the first then reads the other's partial log), so every command that writes into ``--out``
holds an exclusive ``flock`` on ``--out/.stc.lock`` until it ends. The kernel releases a flock
when its holder dies, however it dies, so a lock left by a killed process never blocks: only a
live holder does, and the error names its pid (written into the lock file).
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import shutil
from pathlib import Path

from stc.errors import ConfigError, OutOfSpace, OutputLocked, OutputNotWritable

#: refuse to start (or go on) with less free space than this under --out (a 40 s 000 run
#: writes ~10 MiB)
MIN_FREE_MB = 50.0
LOCK_NAME = ".stc.lock"


def min_free_mb() -> float:
    """The bound: ``STC_MIN_FREE_MB`` if set (a finite number >= 0), else :data:`MIN_FREE_MB`."""
    raw = os.environ.get("STC_MIN_FREE_MB")
    if raw is None:
        return MIN_FREE_MB
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):  # NaN would turn every check off
        raise ConfigError("STC_MIN_FREE_MB", f"must be a finite number of MiB >= 0, got {raw!r}")
    return value


def check_free_space(out: Path, need_mb: float | None = None) -> None:
    """Raise :class:`OutOfSpace` when ``out`` has less than ``need_mb`` MiB free."""
    need_mb = min_free_mb() if need_mb is None else need_mb
    free_mb = shutil.disk_usage(out).free / 2**20
    if free_mb < need_mb:
        raise OutOfSpace(
            f"--out {str(out)!r}: {free_mb:.0f} MiB free, a run needs {need_mb:.0f} MiB "
            "(set STC_MIN_FREE_MB to change the bound)"
        )


def out_dir(path: str) -> Path:
    """The output folder, created and checked writable and roomy before any work starts."""
    if not str(path).strip():
        raise ConfigError("--out", f"needs a folder, got {path!r}")
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".stc-write-probe"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputNotWritable(f"--out {str(out)!r}: not writable ({exc.strerror})") from exc
    check_free_space(out)
    return out


@contextlib.contextmanager
def locked(out: Path):
    """Hold the exclusive lock of ``out`` for the ``with`` block; :class:`OutputLocked` if taken."""
    fd = os.open(out / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            text = os.pread(fd, 32, 0).decode(errors="replace").strip()
            raise OutputLocked(str(out), int(text) if text.isdigit() else None) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield out
    finally:
        os.close(fd)  # releases the flock; the file stays (removing it would race a new holder)
