"""Reference trajectories of a frame's position, for the ``target`` of a config's FrameTask.

Each kind is a small dataclass read from a TOML table (``kind = "circle"`` and its keys, checked
like every config table) and, once the start pose is known, samples ``(p, v, a)`` at a time
``tau`` since the run began: the ``p_ref, pd_ref, pdd_ref`` of 000 eq. (30), exact (analytic
derivatives, no finite differences). Positions are world coordinates; ``offset`` and ``points``
are relative to the start position unless ``absolute``. The orientation target is the start
orientation, or ``rpy`` (roll-pitch-yaw, world, rad) when given.

- ``hold``: a fixed point (the start, ``offset`` from it, or ``position``);
- ``line``: from the start to ``offset`` (or ``to``) in ``duration_s`` after ``start_s``, by a
  minimum-jerk profile (``s = 10 u^3 - 15 u^4 + 6 u^5``: rest to rest, no step in ``v`` or
  ``a``);
- ``circle``: radius ``radius`` in the world plane ``plane`` through the start, centred at
  ``center_offset`` from it (default: ``-radius`` along the plane's first axis, so the circle
  passes the start), one turn per ``period`` from ``start_s`` on (000 section 8.1's reference);
- ``waypoints``: minimum-jerk segments through ``points``, reached at the times ``times``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.errors import ConfigError
from stc.rotations import rpy_to_matrix

PLANES = {"xy": (0, 1), "yz": (1, 2), "zx": (2, 0)}


def _check_vec(key: str, v, size: int = 3) -> None:
    if v and len(v) != size:
        raise ConfigError(key, f"needs {size} values, got {v!r}")


def _min_jerk(u: float) -> tuple[float, float, float]:
    """``s(u)`` and its first two derivatives in ``u`` (clamped to rest outside [0, 1])."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (
        u**3 * (10 - 15 * u + 6 * u * u),
        30 * u * u * (1 - u) ** 2,
        60 * u * (1 - u) * (1 - 2 * u),
    )


@dataclass
class Hold:
    kind: str = "hold"
    offset: list[float] = field(default_factory=list)
    position: list[float] = field(default_factory=list)
    rpy: list[float] = field(default_factory=list)

    def check(self, key: str) -> None:
        _check_vec(f"{key}.offset", self.offset)
        _check_vec(f"{key}.position", self.position)
        if self.offset and self.position:
            raise ConfigError(key, "give offset or position, not both")

    def start(self, p0: np.ndarray) -> None:
        self.p = np.array(self.position, float) if self.position else p0 + self._off()

    def _off(self) -> np.ndarray:
        return np.array(self.offset, float) if self.offset else np.zeros(3)

    def sample(self, tau: float):
        return self.p, np.zeros(3), np.zeros(3)


@dataclass
class Line:
    kind: str = "line"
    offset: list[float] = field(default_factory=list)
    to: list[float] = field(default_factory=list)
    start_s: float = 0.0
    duration_s: float = 1.0
    rpy: list[float] = field(default_factory=list)

    def check(self, key: str) -> None:
        _check_vec(f"{key}.offset", self.offset)
        _check_vec(f"{key}.to", self.to)
        if bool(self.offset) == bool(self.to):
            raise ConfigError(key, "a line needs offset or to (one of them)")
        if not (self.start_s >= 0 and math.isfinite(self.start_s)):
            raise ConfigError(f"{key}.start_s", f"must be >= 0, got {self.start_s!r}")
        if not self.duration_s > 0:
            raise ConfigError(f"{key}.duration_s", f"must be > 0, got {self.duration_s!r}")

    def start(self, p0: np.ndarray) -> None:
        self.a = p0.copy()
        self.b = np.array(self.to, float) if self.to else p0 + np.array(self.offset, float)

    def sample(self, tau: float):
        T = self.duration_s
        s, ds, dds = _min_jerk((tau - self.start_s) / T)
        d = self.b - self.a
        return self.a + s * d, ds / T * d, dds / T**2 * d


@dataclass
class Circle:
    kind: str = "circle"
    radius: float = 0.05
    period: float = 10.0
    start_s: float = 0.0
    plane: str = "xy"
    center_offset: list[float] = field(default_factory=list)
    rpy: list[float] = field(default_factory=list)

    def check(self, key: str) -> None:
        if not self.radius > 0:
            raise ConfigError(f"{key}.radius", f"must be > 0, got {self.radius!r}")
        if not self.period > 0:
            raise ConfigError(f"{key}.period", f"must be > 0, got {self.period!r}")
        if not (self.start_s >= 0 and math.isfinite(self.start_s)):
            raise ConfigError(f"{key}.start_s", f"must be >= 0, got {self.start_s!r}")
        if self.plane not in PLANES:
            raise ConfigError(f"{key}.plane", f"must be one of {list(PLANES)}, got {self.plane!r}")
        _check_vec(f"{key}.center_offset", self.center_offset)

    def start(self, p0: np.ndarray) -> None:
        i, j = PLANES[self.plane]
        off = np.zeros(3)
        if self.center_offset:
            off = np.array(self.center_offset, float)
        else:
            off[i] = -self.radius
        self.c = p0 + off
        self.normal = np.zeros(3)
        self.normal[3 - i - j] = 1.0
        self.ei, self.ej = np.eye(3)[i], np.eye(3)[j]
        r0 = p0 - self.c
        self.height = r0 @ self.normal  # the start's distance from the centre's plane, kept
        self.angle0 = math.atan2(r0 @ self.ej, r0 @ self.ei)

    def sample(self, tau: float):
        w = 2.0 * math.pi / self.period
        a = self.angle0 + w * max(0.0, tau - self.start_s)
        u = self.ei * math.cos(a) + self.ej * math.sin(a)
        du = -self.ei * math.sin(a) + self.ej * math.cos(a)
        p = self.c + self.height * self.normal + self.radius * u
        if tau < self.start_s:
            return p, np.zeros(3), np.zeros(3)
        return p, self.radius * w * du, -self.radius * w * w * u


@dataclass
class Waypoints:
    kind: str = "waypoints"
    points: list[list[float]] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    absolute: bool = False
    rpy: list[float] = field(default_factory=list)

    def check(self, key: str) -> None:
        if not self.points:
            raise ConfigError(f"{key}.points", "needs at least one point")
        for k, p in enumerate(self.points):
            _check_vec(f"{key}.points[{k}]", p)
        if len(self.times) != len(self.points):
            raise ConfigError(
                f"{key}.times", f"needs one time per point ({len(self.points)}), got {self.times!r}"
            )
        prev = 0.0
        for k, t in enumerate(self.times):
            if not (t > prev or (k == 0 and t > 0)):
                raise ConfigError(
                    f"{key}.times[{k}]", f"must increase from > 0, got {self.times!r}"
                )
            prev = t

    def start(self, p0: np.ndarray) -> None:
        pts = np.array(self.points, float)
        self.pts = np.vstack([p0, pts if self.absolute else p0 + pts])
        self.ts = np.concatenate([[0.0], self.times])

    def sample(self, tau: float):
        k = int(np.searchsorted(self.ts, tau, side="right")) - 1
        if k >= len(self.ts) - 1:
            return self.pts[-1], np.zeros(3), np.zeros(3)
        k = max(k, 0)
        T = self.ts[k + 1] - self.ts[k]
        s, ds, dds = _min_jerk((tau - self.ts[k]) / T)
        d = self.pts[k + 1] - self.pts[k]
        return self.pts[k] + s * d, ds / T * d, dds / T**2 * d


KINDS = {"hold": Hold, "line": Line, "circle": Circle, "waypoints": Waypoints}


def trajectory_from_table(table: dict, key: str):
    """The trajectory of a ``target`` table (``kind`` defaults to ``"hold"``), checked."""
    from stc.config import build_dataclass

    if not isinstance(table, dict):
        raise ConfigError(key, f"must be a table with kind = one of {list(KINDS)}, got {table!r}")
    kind = table.get("kind", "hold")
    if kind not in KINDS:
        raise ConfigError(f"{key}.kind", f"unknown trajectory {kind!r}; valid: {list(KINDS)}")
    traj = build_dataclass(KINDS[kind], table, key)
    traj.check(key)
    _check_vec(f"{key}.rpy", traj.rpy)
    return traj


class PoseReference:
    """A trajectory bound to its start pose: ``pose(tau) -> (T, twist, twist_dot)`` for
    :meth:`stc.tasks.FrameTask.set_target` (angular parts zero: a fixed orientation)."""

    def __init__(self, traj, T0: np.ndarray):
        self.traj = traj
        traj.start(np.asarray(T0[:3, 3], float))
        self.R = rpy_to_matrix(np.array(traj.rpy, float)) if traj.rpy else T0[:3, :3].copy()

    def pose(self, tau: float):
        p, v, a = self.traj.sample(tau)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, p
        zero = np.zeros(3)
        return T, np.concatenate([v, zero]), np.concatenate([a, zero])
