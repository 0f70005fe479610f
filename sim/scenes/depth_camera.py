"""A fixed virtual depth camera: a pinhole grid of rays cast with ``mujoco.mj_multiRay``.

No rendering: each pixel is one ray from the optical centre, and MuJoCo returns the exact
distance to the first visible geom in the selected geom groups (mujoco-notes: exact surface
points, ~0.5 ms per 3072-ray frame). Depth noise is seeded Gaussian noise added along each ray,
standing in for the Kinect sensors of 002 section 2.1.

Camera frame: MuJoCo's (``x`` right, ``y`` up, looking along ``-z``), so that a MuJoCo camera with
the same pose renders the same view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from stc.errors import ConfigError
from stc.rotations import matrix_quat
from stc.validate import as_finite


@dataclass(frozen=True)
class CameraConfig:
    """Where a camera is and what it looks at (world frame, m)."""

    name: str
    pos: tuple[float, float, float]
    target: tuple[float, float, float]


@dataclass(frozen=True)
class DepthFrame:
    """One frame of a camera: the hit points and what they hit.

    Attributes:
        points: hit points ``(k, 3)``, world frame, with depth noise.
        geom: geom id hit by each point ``(k,)``.
        pixel: flat pixel index (row-major, ``rows x cols``) of each point ``(k,)``.
    """

    points: np.ndarray
    geom: np.ndarray
    pixel: np.ndarray


def look_at(pos, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World-from-camera rotation of a camera at ``pos`` looking at ``target`` (columns x, y, z)."""
    forward = np.asarray(target, dtype=float) - np.asarray(pos, dtype=float)
    forward /= np.linalg.norm(forward)
    x = np.cross(forward, up)
    if np.linalg.norm(x) < 1e-9:  # looking straight along `up`: any right vector will do
        x = np.cross(forward, (1.0, 0.0, 0.0))
    x /= np.linalg.norm(x)
    y = np.cross(x, forward)
    return np.column_stack([x, y, -forward])


class DepthCamera:
    """A fixed pinhole depth camera of ``rows x cols`` rays.

    Args:
        config: name, position and look-at target.
        rows, cols: image size in pixels (rays).
        fovy: vertical field of view, rad; the horizontal one follows from the aspect ratio.
        max_range: rays hitting nothing closer than this return no point, m.
        noise_std: standard deviation of the Gaussian depth noise along each ray, m.
    """

    def __init__(
        self,
        config: CameraConfig,
        rows: int,
        cols: int,
        fovy: float,
        max_range: float,
        noise_std: float,
    ):
        key = f"scene.cameras[{config.name!r}]"
        self.name = config.name
        self.pos = as_finite(f"{key}.pos", config.pos, shape=(3,)).copy()
        target = as_finite(f"{key}.target", config.target, shape=(3,))
        if np.linalg.norm(target - self.pos) < 1e-6:
            raise ConfigError(f"{key}.target", "must differ from the camera position")
        self.R = look_at(self.pos, target)
        self.rows, self.cols, self.fovy = rows, cols, fovy
        self.max_range, self.noise_std = max_range, noise_std
        # pixel centres on the image plane at unit depth, then rotated to world once: the
        # camera is fixed, so a frame costs only the ray cast
        ty = math.tan(fovy / 2.0)
        tx = ty * cols / rows
        v = (1.0 - (np.arange(rows) + 0.5) * 2.0 / rows) * ty  # top row first
        u = ((np.arange(cols) + 0.5) * 2.0 / cols - 1.0) * tx
        uu, vv = np.meshgrid(u, v)
        local = np.column_stack([uu.ravel(), vv.ravel(), -np.ones(uu.size)])
        local /= np.linalg.norm(local, axis=1, keepdims=True)
        self.directions = np.ascontiguousarray(local @ self.R.T)  # (nray, 3), unit, world
        self.nray = rows * cols
        self._vec = self.directions.ravel()
        self._geom = np.empty(self.nray, dtype=np.int32)
        self._dist = np.empty(self.nray)

    @property
    def pose(self) -> np.ndarray:
        """4x4 world-from-camera transform."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.pos
        return T

    @property
    def quat(self) -> np.ndarray:
        """World-from-camera rotation as a quaternion (w, x, y, z), for an MjSpec camera."""
        return matrix_quat(self.R)

    def cast(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        geomgroup: np.ndarray,
        rng: np.random.Generator,
    ) -> DepthFrame:
        """Cast every ray against the geoms of ``geomgroup`` at the present geom poses.

        Uses the geom poses in ``data`` as they are (after ``mj_step`` those of the step just
        taken); it does not call ``mj_kinematics``, so it never changes the plant's state.
        """
        mujoco.mj_multiRay(
            model,
            data,
            self.pos,
            self._vec,
            geomgroup,
            1,  # static geoms too: the robot base is welded to the world
            -1,  # no body excluded
            self._geom,
            self._dist,
            None,  # normals are not needed
            self.nray,
            self.max_range,
        )
        hit = np.flatnonzero(self._geom >= 0)
        depth = self._dist[hit]
        if self.noise_std:
            depth = depth + rng.normal(0.0, self.noise_std, hit.size)
        points = self.pos + depth[:, None] * self.directions[hit]
        return DepthFrame(points, self._geom[hit].copy(), hit)
