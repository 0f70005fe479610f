"""Paper 002's cooperative sanding cell: a KR6, a movable curved panel, three depth cameras.

- The workpiece (002: a car door) is a :class:`~sim.scenes.panel.CurvedPanel` on a mocap body
  in front of the KR6, below the tool at home (the tool points down). A script of
  :class:`PanelMove` relocates it mid-run (002 experiments 2 and 3).
- Three fixed depth cameras (002 section 2.1: three Kinects, eye-to-hand) see the panel and the
  robot, which occludes part of the view; :meth:`SandingScene.point_clouds` returns their noisy
  clouds. The vision pipeline (registration, ``d`` and ``n``) is not here: the scene only gives
  the raw clouds and the truth to score it against.
- A scripted operator (:mod:`sim.scenes.operator`) pushes, guides, lets go, or places the
  0.175 kg weight of 002's first experiment on the tool.

``extras``: ``panel_pose`` (7: position, quaternion w x y z), ``operator_force_world`` (3, N),
``d_true`` (1, m) and ``n_true`` (3): the exact distance from the tool tip to the panel's outer
face and the unit vector from the tip towards the nearest point (002 section 3.1), from the
analytic surface (:meth:`CurvedPanel.nearest`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.model import ArmSpec
from sim.scenes import register_scene
from sim.scenes.base import mocap_path
from sim.scenes.depth_camera import CameraConfig, DepthCamera, DepthFrame
from sim.scenes.operator import Guide, Operator, Push, Release, Weight, validate_events
from sim.scenes.panel import CurvedPanel
from stc.errors import ConfigError
from stc.robots.kr6 import D_TOOL
from stc.rotations import rpy_quat
from stc.validate import as_finite, require

ROBOT_GROUP = 0  # arm_spec leaves the arm's geoms in MuJoCo's default group
PANEL_GROUP = 2

# Around the default panel (outer-face centre 0.5, 0, 0.55), 1.2-1.45 m away and above it: in
# front, to the left, and behind the robot's shoulder, whose view the arm partly occludes.
DEFAULT_CAMERAS = (
    CameraConfig("front", (1.25, 0.0, 1.45), (0.5, 0.0, 0.55)),
    CameraConfig("left", (0.5, 0.95, 1.45), (0.5, 0.0, 0.55)),
    CameraConfig("back", (-0.25, -0.55, 1.65), (0.5, 0.0, 0.55)),
)


@dataclass(frozen=True)
class PanelMove:
    """Move the panel, from wherever it is at ``t_start``, to a pose reached at ``t_end``.

    The path is a smoothstep in position and a slerp in orientation (someone carrying the door);
    ``rpy`` is roll-pitch-yaw ``Rx Ry Rz`` (stc.rotations), rad.
    """

    t_start: float
    t_end: float
    pos: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class SandingConfig:
    """``[scene]`` of the sanding cell (SI units, angles rad)."""

    panel: CurvedPanel = field(default_factory=CurvedPanel)
    panel_pos: tuple[float, float, float] = (0.5, 0.0, 0.55)  # outer-face centre, world
    panel_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    panel_moves: tuple[PanelMove, ...] = ()
    panel_friction: float = 0.3  # tool-panel sliding friction (a contact pair sets it exactly)
    cameras: tuple[CameraConfig, ...] = DEFAULT_CAMERAS
    camera_rows: int = 48
    camera_cols: int = 64
    camera_fovy: float = math.radians(43.0)  # Kinect v1 (002's sensor): 57 x 43 deg
    camera_range: float = 4.0  # m
    depth_noise_std: float = 1e-3  # m, along each ray
    seed: int = 0
    weights: tuple[Weight, ...] = ()  # the operator's script (sim.scenes.operator), by kind
    pushes: tuple[Push, ...] = ()
    guides: tuple[Guide, ...] = ()
    releases: tuple[Release, ...] = ()
    d_tool: float = D_TOOL  # flange to tool tip, m (002 Table 2)

    def validate(self) -> SandingConfig:
        """Check every key; raise ``ConfigError("scene.<key>", ...)`` on the first bad one."""
        self.panel.validate("scene.panel")
        as_finite("scene.panel_pos", self.panel_pos, shape=(3,))
        as_finite("scene.panel_rpy", self.panel_rpy, shape=(3,))
        t_free = 0.0
        for i, mv in enumerate(self.panel_moves):
            key = f"scene.panel_moves[{i}]"
            if not isinstance(mv, PanelMove):
                raise ConfigError(key, f"must be a PanelMove, got {mv!r}")
            if not (math.isfinite(mv.t_start) and mv.t_start >= t_free):
                raise ConfigError(
                    f"{key}.t_start", f"must be >= {t_free!r} (moves in order), got {mv.t_start!r}"
                )
            if not (math.isfinite(mv.t_end) and mv.t_end >= mv.t_start):
                raise ConfigError(f"{key}.t_end", f"must be >= t_start, got {mv.t_end!r}")
            as_finite(f"{key}.pos", mv.pos, shape=(3,))
            as_finite(f"{key}.rpy", mv.rpy, shape=(3,))
            t_free = mv.t_end
        if not self.cameras:
            raise ConfigError("scene.cameras", "needs at least one camera")
        for i, cam in enumerate(self.cameras):
            if not isinstance(cam, CameraConfig):
                raise ConfigError(f"scene.cameras[{i}]", f"must be a CameraConfig, got {cam!r}")
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ConfigError("scene.cameras", f"camera names must be unique, got {names!r}")
        for key in ("camera_rows", "camera_cols"):
            v = getattr(self, key)
            if not (isinstance(v, int) and v > 0):
                raise ConfigError(f"scene.{key}", f"must be a positive integer, got {v!r}")
        if not (0 < self.camera_fovy < math.pi):
            raise ConfigError("scene.camera_fovy", f"must be in (0, pi), got {self.camera_fovy!r}")
        require(self, "scene", ("camera_range", "d_tool"), strict=True)
        require(self, "scene", ("panel_friction", "depth_noise_std"), strict=False)
        kinds = (("weights", Weight), ("pushes", Push), ("guides", Guide), ("releases", Release))
        for name, cls in kinds:
            validate_events(getattr(self, name), cls, f"scene.{name}")
        return self

    @property
    def operator_events(self) -> tuple:
        """The operator's whole script, every kind."""
        return (*self.weights, *self.pushes, *self.guides, *self.releases)


@register_scene("sanding", config=SandingConfig)
class SandingScene:
    """The cell of 002 for :class:`sim.plant.Plant` (the Scene protocol of ``sim.scenes.base``).

    Attributes:
        robot_options: options of ``get_robot("kr6", ...)`` (the tool length ``d_tool``).
        panel: the panel's shape.
        cameras: the :class:`DepthCamera` s, fixed in the world (``.pose`` 4x4, ``.R``, ``.pos``).
    """

    name = "sanding"
    robot = "kr6"

    def __init__(self, config: SandingConfig | None = None):
        self.config = cfg = (config or SandingConfig()).validate()
        self.robot_options = {"d_tool": cfg.d_tool}
        self.panel = cfg.panel
        optics = (cfg.camera_rows, cfg.camera_cols, cfg.camera_fovy, cfg.camera_range)
        self.cameras = [DepthCamera(c, *optics, cfg.depth_noise_std) for c in cfg.cameras]
        self.geomgroup = np.zeros(6, dtype=np.uint8)
        self.geomgroup[[ROBOT_GROUP, PANEL_GROUP]] = 1  # what the cameras see
        self._pos0 = np.array(cfg.panel_pos, dtype=float)
        self._quat0 = rpy_quat(cfg.panel_rpy)
        self._moves = [
            (mv, np.array(mv.pos, dtype=float), rpy_quat(mv.rpy)) for mv in cfg.panel_moves
        ]

    # -- Scene protocol ----------------------------------------------------------------------
    def build(self, arm: ArmSpec) -> None:
        """Add the panel (mocap body, convex mesh, contact pair with the tip) and the cameras."""
        spec, cfg = arm.spec, self.config
        verts, faces = self.panel.mesh()
        spec.add_mesh(name="panel", uservert=verts.ravel(), userface=faces.ravel())
        body = spec.worldbody.add_body(name="panel", pos=self._pos0, quat=self._quat0, mocap=True)
        body.add_geom(
            name="panel",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname="panel",
            group=PANEL_GROUP,
            contype=0,  # touched only through the explicit pair below
            conaffinity=0,
            rgba=[0.55, 0.6, 0.7, 1.0],
        )
        # an explicit pair fixes the friction (geom frictions combine by max) and, with an
        # elliptic cone and soft friction, keeps a pressed tool sliding (mujoco-notes)
        f = cfg.panel_friction
        spec.add_pair(
            geomname1=arm.tip_geom,
            geomname2="panel",
            condim=3,
            friction=[f, f, 0.005, 1e-4, 1e-4],
            solreffriction=[0.05, 1.0],
        )
        for cam in self.cameras:  # the same views for a renderer (MuJoCo's camera frame)
            spec.worldbody.add_camera(
                name=cam.name, pos=cam.pos, quat=cam.quat, fovy=math.degrees(cam.fovy)
            )
        self._tool_name, self._tip_name = arm.tool_body, arm.tip_site

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Look up ids; start the operator script and the depth-noise generator."""
        self._panel_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "panel")
        self._mocap = int(model.body_mocapid[self._panel_body])
        self._panel_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "panel")
        self._tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self._tool_name)
        self._tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, self._tip_name)
        self.operator = Operator(self.config.operator_events, model.opt.gravity)
        self.rng = np.random.default_rng(self.config.seed)

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Pose the panel and apply the operator's wrench for the step about to be taken."""
        pos, quat = self.panel_pose_at(data.time)
        data.mocap_pos[self._mocap] = pos
        data.mocap_quat[self._mocap] = quat
        data.xfrc_applied[self._tool] = self.operator.wrench(data.time, data.xipos[self._tool])

    def before_tick(self, model: mujoco.MjModel, data: mujoco.MjData, times: np.ndarray):
        """The "c" plant engine's hook (sim.plant_engine): the operator's wrench is taken at the
        tick start and held; the panel follows its script at every substep (poses returned)."""
        self.before_substep(model, data)
        return mocap_path(data, self._mocap, [self.panel_pose_at(t) for t in times])

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """Truth for metrics: panel pose, operator force, exact tip-panel distance and normal."""
        d, _, n = self.true_distance(data)
        return {
            "panel_pose": np.concatenate(
                [data.xpos[self._panel_body], data.xquat[self._panel_body]]
            ),
            "operator_force_world": data.xfrc_applied[self._tool, :3].copy(),
            "d_true": np.array([d]),
            "n_true": n,
        }

    # -- scene readings ----------------------------------------------------------------------
    def panel_pose_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Scripted panel pose at time ``t``: position and quaternion (w, x, y, z)."""
        pos, quat = self._pos0, self._quat0
        for mv, pos1, quat1 in self._moves:
            if t >= mv.t_end:
                pos, quat = pos1, quat1
                continue
            if t > mv.t_start:
                tau = (t - mv.t_start) / (mv.t_end - mv.t_start)
                s = tau * tau * (3.0 - 2.0 * tau)  # smoothstep: starts and stops at rest
                rotvec = np.empty(3)
                mujoco.mju_subQuat(rotvec, quat1, quat)  # quat * exp(rotvec) = quat1
                q = quat.copy()
                mujoco.mju_quatIntegrate(q, rotvec, s)
                pos = pos + s * (pos1 - pos)
                quat = q
            break
        return pos.copy(), quat.copy()

    def true_distance(self, data: mujoco.MjData) -> tuple[float, np.ndarray, np.ndarray]:
        """Exact ``(d, nearest point, n)`` of the tool tip to the panel's outer face, world frame.

        Uses the poses of the step just taken (tip site and panel body from the same kinematics).
        """
        R = data.xmat[self._panel_body].reshape(3, 3)
        o = data.xpos[self._panel_body]
        d, point, n = self.panel.nearest(R.T @ (data.site_xpos[self._tip] - o))
        return d, o + R @ point, R @ n

    def camera_poses(self) -> dict[str, np.ndarray]:
        """World-from-camera 4x4 transform of each camera (MuJoCo frame: looks along -z)."""
        return {cam.name: cam.pose for cam in self.cameras}

    def scan(self, model: mujoco.MjModel, data: mujoco.MjData) -> list[DepthFrame]:
        """One frame of every camera (points, geom hit, pixel index), at the present geom poses."""
        return [cam.cast(model, data, self.geomgroup, self.rng) for cam in self.cameras]

    def point_clouds(self, model: mujoco.MjModel, data: mujoco.MjData) -> list[np.ndarray]:
        """The cameras' noisy clouds ``(k, 3)``, world frame, panel and robot points alike."""
        return [frame.points for frame in self.scan(model, data)]

    def on_panel(self, frame: DepthFrame) -> np.ndarray:
        """Which points of ``frame`` lie on the panel (the rest hit the robot)."""
        return frame.geom == self._panel_geom
