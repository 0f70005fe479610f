"""Silence a C library's ``printf`` for the duration of one call.

Some solvers print from C no matter what their verbosity settings say (OSQP 1.x's polishing step
prints "Polishing not needed - no active set detected at optimal point" on every solve in which
no row is active). Python's ``sys.stdout`` does not see those writes, so file descriptor 1 itself
is pointed at ``/dev/null`` and back; that costs a few microseconds, so backends use it only on
the problem shapes where the print can happen.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Callable, Iterator

_fflush: Callable[[None], object] | None
try:  # libc's fflush(NULL) empties the C stdio buffers before fd 1 is restored
    _libc_fflush = ctypes.CDLL(None).fflush
    _libc_fflush.argtypes = [ctypes.c_void_p]
    _fflush = _libc_fflush
except (OSError, AttributeError):  # not a POSIX libc: nothing buffered to flush
    _fflush = None


@contextlib.contextmanager
def c_stdout_silenced() -> Iterator[None]:
    """Redirect fd 1 to ``/dev/null`` inside the block (a no-op if fd 1 cannot be duplicated)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, AttributeError, ValueError):
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        if _fflush is not None:
            _fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
