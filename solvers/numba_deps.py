"""Invalidate numba's on-disk cache of a kernel when a module it calls into changes.

``@njit(cache=True)`` keys its cache on the source file of the function itself only: a jitted
function imported from another file is compiled *into* the caller, and a later change to that
other file is not seen, so the stale copy keeps running (numba docs, "Cache invalidation fails to
recognize changes in functions defined in a different file"). For the cascade this would be
worse than slow: its kernel runs pinv's Jacobi rotations to take pinv's rank decisions, and a
stale copy could take different ones. :func:`track` records a hash of each dependency's source
next to the kernel's cache index and flushes the index when the hash changes, so that the kernel
is recompiled (once) against the current code.
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path
from types import ModuleType

from stc.errors import InputTypeError


def _fingerprint(modules: tuple[ModuleType, ...]) -> str:
    digest = hashlib.sha256()
    for module in modules:
        if module.__file__ is None:  # a namespace or built-in module: no source to hash
            raise InputTypeError(f"{module.__name__} has no source file to fingerprint")
        digest.update(module.__name__.encode())
        digest.update(Path(module.__file__).read_bytes())
    return digest.hexdigest()


def track(dispatchers, *modules: ModuleType) -> None:
    """Flush the cached compilations of ``dispatchers`` unless ``modules`` are as they were.

    Call it at import of the module that defines the dispatchers, before any of them runs. Any
    problem with the cache directory or numba's internals disables caching for them instead:
    a compilation per process is slow, a stale kernel is wrong.
    """
    from numba.core.caching import NullCache

    try:
        stamp = _fingerprint(modules)
    except OSError:
        stamp = None
    for dispatcher in dispatchers:
        try:
            cache = dispatcher._cache
            if isinstance(cache, NullCache):  # not cached: nothing on disk
                continue
            sidecar = Path(cache._cache_file._index_path).with_suffix(".deps")
            try:
                recorded = sidecar.read_text()
            except OSError:
                recorded = None
            if stamp is None or recorded != stamp:
                cache.flush()
                if stamp is not None:
                    sidecar.write_text(stamp)
        except Exception as exc:  # numba internals moved, or the cache directory is read-only
            _disable(dispatcher, exc)


def _disable(dispatcher, exc: Exception) -> None:
    from numba.core.caching import NullCache

    dispatcher._cache = NullCache()
    warnings.warn(
        f"numba cache of {dispatcher.py_func.__name__} disabled ({exc}); it compiles per process",
        RuntimeWarning,
        stacklevel=3,
    )
