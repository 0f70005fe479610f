"""The answers of a robot's kinematics calls at its last configuration, kept for the tick.

A control tick asks the robot for the same kinematics several times: each task of a stack
computes its own frame's pose, Jacobians and drift, and the controller's log asks again. Each
answer is a pure function of the configuration (and of ``qd`` for the drift), of the frame and
of the axes; :class:`KinematicsCache` keeps the arrays the calls computed, keyed on the exact
bytes of ``q`` (so ``-0.0`` and ``0.0`` are different configurations, as they may be for the
arithmetic) and on what else the call takes. An answer from the cache is therefore bitwise the
answer the call would compute again.

Bounds and safety:

- one configuration at a time: a call at another ``q`` empties the cache first, so it holds at
  most one entry per (call, frame, axes); the drift keeps the last ``qd`` only;
- kept arrays are read-only and handed out as read-only views (numpy raises on a write, and a
  view's flag cannot be set writable again), so no caller can change what another reads;
- the cache cannot see the model change: after editing ``Robot.model`` in place, call
  ``Robot.clear_kinematics_cache()``. The cache never reads ``Robot.data``, so other users of
  ``data`` (dynamics, pink) do not affect it, and a cache hit does not update ``data``;
- no locking: like the Pinocchio ``Data`` the robot shares between its calls, a cache belongs
  to one thread at a time. A call does not call back into the robot before it stores its
  answer, so there is no reentrancy to guard.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class KinematicsCache:
    """Answers at one configuration (module docstring). ``enabled`` False keeps nothing."""

    __slots__ = ("enabled", "passed", "_q", "_entries")

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self._q: bytes | None = None
        self._entries: dict[Hashable, object] = {}
        self.passed = False  # the owner's Data holds the kinematics at _q

    def enable(self, on: bool) -> None:
        """Switch the cache on or off (either way, forget what it holds)."""
        self.enabled = on
        self.clear()

    def clear(self) -> None:
        self._q, self._entries, self.passed = None, {}, False

    def at(self, q: np.ndarray) -> dict | None:
        """The entries of the configuration ``q`` (a validated float64 array), emptied first
        when ``q`` is not the last configuration; ``None`` when the cache is off."""
        if not self.enabled:
            return None
        key = q.tobytes()
        if key != self._q:
            self._q, self._entries, self.passed = key, {}, False
        return self._entries

    def __len__(self) -> int:
        return len(self._entries)


def get(entries: dict | None, key: Hashable):
    """A read-only view of the kept array (or tuple of arrays) under ``key``, or None."""
    if entries is None:
        return None
    hit = entries.get(key)
    if hit is None:
        return None
    if type(hit) is tuple:
        return tuple(a.view() for a in hit)
    return hit.view()


def keep(entries: dict | None, key: Hashable, value):
    """Store ``value`` (an array or a tuple of arrays, owned by the caller's call) read-only
    under ``key`` and return it as :func:`get` would; ``value`` as it is when ``entries`` is
    None (the cache off)."""
    if entries is None:
        return value
    if type(value) is tuple:
        entries[key] = tuple(_frozen(a) for a in value)
    else:
        entries[key] = _frozen(value)
    return get(entries, key)
