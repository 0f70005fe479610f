"""002's machine vision: depth clouds -> registration to the known panel -> pose, ``d`` and ``n``.

002 section 2.1: three Kinects (eye-to-hand) and ICP of the point cloud against the virtual
model of the workpiece give its pose in real time; ``d`` and ``n`` are the distance and the unit
vector from the tool tip to the nearest point of the registered model (section 3.1).

Pipeline, once per camera frame (``rate_hz``, 30 Hz as a Kinect, not every control tick):

1. the three clouds of :meth:`SandingScene.point_clouds` (noise and occlusion by the arm are the
   scene's), stacked in the world frame;
2. robot self-filter: points within ``self_filter_radius`` of the arm's links, as the robot's
   own configuration places them (what a cell does with its robot's joint readings), are
   dropped; the scene's hit labels are never used;
3. point-to-plane ICP (small_gicp ``PLANE_ICP``) of those points against a dense sampling of the
   known panel model, warm-started from the previous estimate (the first frame from the panel's
   nominal place in the cell, ``panel_pos`` / ``panel_rpy``); correspondences farther than
   ``max_correspondence`` are rejected, which also drops what the self-filter missed.

Between frames the pose estimate is held; ``d`` and ``n`` are recomputed every control tick
from it and the present tool tip (the panel moves slowly, the tool does not), with the model's
exact nearest point (:meth:`CurvedPanel.nearest`).

Why small_gicp: it installs from one 0.4 MB wheel with no dependencies. Open3D 0.20 (CPU wheel)
gave the same accuracy on the same clouds (point-to-plane, 0.2-0.4 mm worst vertex error against
0.2-0.5 mm) at a similar cost (6-15 ms against 8-10 ms), but needs the system library libusb-1.0
to import and brings some 50 packages (dash, flask, ipython, ...) with it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.scenes import register_scene
from sim.scenes.panel import CurvedPanel
from sim.scenes.sanding import SandingConfig, SandingScene
from stc.errors import ConfigError, require_extra
from stc.rotations import matrix_quat, rpy_to_matrix

METHODS = ("PLANE_ICP", "ICP", "GICP")


@dataclass
class VisionConfig:
    """``[scene.vision]``: camera rate and registration settings."""

    rate_hz: float = 30.0  # Kinect frame rate
    method: str = "PLANE_ICP"  # small_gicp registration type
    model_spacing: float = 0.003  # m, sampling of the panel model (the registration target)
    self_filter_radius: float = 0.06  # m about each link axis (link capsules are 0.03 m)
    max_correspondence: float = 0.02  # m
    max_iterations: int = 30
    first_iterations: int = 100  # the first frame starts from the nominal pose
    num_neighbors: int = 20  # for the model's normals
    seed: int = 0  # of the model sampling

    def validate(self, key: str = "scene.vision") -> VisionConfig:
        for name in ("rate_hz", "model_spacing", "self_filter_radius", "max_correspondence"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{key}.{name}", f"must be > 0, got {v!r}")
        for name in ("max_iterations", "first_iterations", "num_neighbors"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v > 0):
                raise ConfigError(f"{key}.{name}", f"must be a positive integer, got {v!r}")
        if self.method not in METHODS:
            raise ConfigError(f"{key}.method", f"must be one of {METHODS}, got {self.method!r}")
        return self


def sample_panel(panel: CurvedPanel, spacing: float, seed: int = 0) -> np.ndarray:
    """Points on every face of the panel mesh, one per ``spacing**2`` of area (panel frame)."""
    verts, faces = panel.mesh()
    a, b, c = (verts[faces[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    count = int(math.ceil(area.sum() / spacing**2))
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(faces), count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    return a[idx] + u[:, None] * (b[idx] - a[idx]) + v[:, None] * (c[idx] - a[idx])


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point to the segment ``a``-``b``."""
    ab = b - a
    t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


@dataclass
class Registration:
    """One frame's answer: world-from-panel transform and how well the cloud fitted."""

    T: np.ndarray
    inlier_fraction: float
    iterations: int
    points: int


def _small_gicp():
    """small_gicp, imported where the vision scene is built: it is the ``[vision]`` extra, and
    the scene registry imports this module to learn its name whether or not it is installed."""
    return require_extra("small_gicp", "vision", "the sanding_vision scene")


class PanelRegistration:
    """ICP of world-frame clouds against the known panel model (small_gicp)."""

    def __init__(self, panel: CurvedPanel, config: VisionConfig):
        self.config = config.validate()
        self._icp = _small_gicp()
        model = sample_panel(panel, config.model_spacing, config.seed)
        self.target, self.tree = self._icp.preprocess_points(
            model, downsampling_resolution=config.model_spacing, num_neighbors=config.num_neighbors
        )

    def register(self, points: np.ndarray, T_init: np.ndarray, iterations: int) -> Registration:
        """Align ``points`` (world) to the model starting from ``T_init`` (world-from-panel)."""
        cfg = self.config
        icp = self._icp
        source = icp.PointCloud(np.ascontiguousarray(points, dtype=float))
        if cfg.method == "GICP":
            icp.estimate_covariances(source, num_neighbors=cfg.num_neighbors)
        result = icp.align(
            self.target,
            source,
            self.tree,
            init_T_target_source=np.linalg.inv(T_init),  # panel-from-world
            registration_type=cfg.method,
            max_correspondence_distance=cfg.max_correspondence,
            max_iterations=iterations,
            rotation_epsilon=1e-6,
            translation_epsilon=1e-7,
            num_threads=1,  # deterministic: two runs of one config log the same numbers
        )
        T = np.linalg.inv(result.T_target_source)
        frac = result.num_inliers / max(len(points), 1)
        return Registration(T, float(frac), int(result.iterations), len(points))


@dataclass
class VisionSandingConfig(SandingConfig):
    """``[scene]`` of ``sanding_vision``: the sanding cell plus ``[scene.vision]``."""

    vision: VisionConfig = field(default_factory=VisionConfig)

    def validate(self) -> VisionSandingConfig:
        super().validate()
        self.vision.validate()
        return self


@register_scene("sanding_vision", config=VisionSandingConfig)
class VisionSanding(SandingScene):
    """The sanding cell with 002's vision in the loop: extras ``d_vision``, ``n_vision``,
    ``panel_pose_vision`` (7: position, quaternion w x y z) and ``vision_inliers`` (fraction of
    the last frame's points matched), besides the scene's truths.

    ``frame_ms`` keeps the wall time of each frame (scan + filter + registration); it is not in
    the extras, so that two runs of one config log the same numbers.
    """

    name = "sanding_vision"

    def __init__(self, config: VisionSandingConfig | None = None):
        super().__init__(config or VisionSandingConfig())
        self.registration = PanelRegistration(self.panel, self.config.vision)
        self.T_nominal = np.eye(4)
        self.T_nominal[:3, :3] = rpy_to_matrix(self.config.panel_rpy)
        self.T_nominal[:3, 3] = self.config.panel_pos
        self.frame_ms: list[float] = []
        self._forget()

    def _forget(self) -> None:
        self.T_est, self.last = self.T_nominal.copy(), None
        self._frame_index, self._last_t = -1, -math.inf

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        super().bind(model, data)
        names = ["base", *(f"link{i}" for i in range(1, 7)), self._tool_name]
        self._chain = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        self._forget()

    def frame(self, model: mujoco.MjModel, data: mujoco.MjData) -> Registration:
        """Scan, self-filter and register one frame; updates the pose estimate."""
        t0 = time.perf_counter()
        points = np.vstack(self.point_clouds(model, data))
        chain = [data.xpos[b] for b in self._chain] + [data.site_xpos[self._tip]]
        near = np.zeros(len(points), dtype=bool)
        for a, b in zip(chain[:-1], chain[1:], strict=True):
            near |= segment_distance(points, a, b) < self.config.vision.self_filter_radius
        first = self.last is None
        iters = self.config.vision.first_iterations if first else self.config.vision.max_iterations
        self.last = self.registration.register(points[~near], self.T_est, iters)
        self.T_est = self.last.T
        self.frame_ms.append((time.perf_counter() - t0) * 1e3)
        return self.last

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        out = super().extras(model, data)
        t = data.time
        if t < self._last_t:  # the plant was reset: start again from the nominal pose
            self._forget()
        self._last_t = t
        k = math.floor(t * self.config.vision.rate_hz + 1e-9)
        if k > self._frame_index:  # a new camera frame is due
            self._frame_index = k
            self.frame(model, data)
        R, o = self.T_est[:3, :3], self.T_est[:3, 3]
        d, _, n = self.panel.nearest(R.T @ (data.site_xpos[self._tip] - o))
        out["d_vision"] = np.array([d])
        out["n_vision"] = R @ n
        out["panel_pose_vision"] = np.concatenate([o, matrix_quat(R)])
        out["vision_inliers"] = np.array([self.last.inlier_fraction])
        return out
