"""Files that are either absent or complete: write to a temporary file, then rename.

Every JSON file stc writes (manifest, metrics, replay, sweep, bench, equiv) goes through
:func:`write_json_atomic`, so this is the one place that makes them strict JSON: ``NaN`` and
``Infinity`` are not JSON (most parsers other than Python's reject them), so a non-finite float
is written as ``null`` ("undefined here"). Files get the mode a plain ``open`` would give them
(0666 less the umask), like the run logs beside them, not ``mkstemp``'s private 0600.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

import numpy as np


def _umask() -> int:
    """The process umask, read without changing it where Linux allows (no race with threads)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename.

    A crash mid-write leaves the previous file (or none), never a half-written one.
    """
    return write_atomic(path, lambda fh: fh.write(text), binary=False)


def write_atomic(path: str | Path, write: Callable[[IO], object], binary: bool = True) -> Path:
    """``write(fh)`` into a temporary file beside ``path``, flushed to disk, then renamed over it:
    the file is absent, the old one, or complete (a crash never leaves half of it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # as open() would create it: one mode for every file
        with os.fdopen(fd, "wb" if binary else "w") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def strict_json_value(value):
    """``value`` with numpy scalars and arrays made plain and non-finite floats made ``None``.

    Anything else is left as it is, so that ``json.dumps`` still refuses what it cannot write.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json_value(v) for v in value]
    return value


def dumps_strict(data, **kwargs) -> str:
    """``json.dumps`` of :func:`strict_json_value` with ``allow_nan=False`` (a last guard)."""
    return json.dumps(strict_json_value(data), allow_nan=False, **kwargs)


def write_json_atomic(path: str | Path, data) -> Path:
    """:func:`write_text_atomic` of ``data`` as indented, strict JSON."""
    return write_text_atomic(path, dumps_strict(data, indent=2, sort_keys=False) + "\n")
