"""Paper 003's spray-painting cell: a PUMA-560, the flower path on a canvas, and the plane limits.

Frame: 003's (footnote 6), z along joint 1 and the origin at shoulder height, so the scene asks
for ``get_robot("puma560", base_at_shoulder=True)``; the tracked point is the robot's tool point,
0.45 m beyond the wrist centre on the gun axis (nozzle 0.2 m + stand-off 0.25 m, 003 section 7.3
ix). The canvas is the vertical plane of the path (003 eq. 40), ``x = 0.7818``: with the gun
along the canvas normal the nozzle is then at the 0.25 m stand-off from it.

Everything added is visual only (``contype = conaffinity = 0``, geom group 3): the canvas, the
path-conditioning planes a-d (003 eq. 32-35) and the redundancy-resolution planes e, f (003 eq.
36-37) as plane geoms whose z axis is the gradient of their constraint (the side where
``sigma > 0``), the path as small sites, and a nozzle site with a gun capsule on the tool.

003 drives 5 joints: the 6th turns about the gun axis and cannot move the tracked point (003
section 7). The model keeps all six joints; a controller for 003 holds joint 6 still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.model import ArmSpec
from sim.scenes import register_scene
from stc.errors import ConfigError
from stc.papers.p003_tracking.params import FLOWER_AMPLITUDE, FLOWER_CENTRE
from stc.robots.puma560 import NOZZLE
from stc.rotations import frame_quat

VISUAL_GROUP = 3
_PC_PLANES = ("plane_a", "plane_b", "plane_c", "plane_d")
ACTIVE_JOINTS = 5  # 003 section 7: joint 6 does not move the tracked point

# 003 eq. (40): centre and petal amplitude of the flower, m (defined once, with the controller)
(FLOWER_X, FLOWER_Y, FLOWER_Z), FLOWER_AMP = FLOWER_CENTRE, FLOWER_AMPLITUDE


def flower_path(lam, lam_dot=1.0, lam_ddot=0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference of 003 eq. (40) and its time derivatives along ``lambda(t)``.

    ``p(lam) = [x0, y0 + a sin(4 lam) cos(lam - pi/8), z0 + a sin(4 lam) sin(lam - pi/8)]``, an
    eight-petal flower in the plane ``x = x0``, ``lam`` in ``[0, 2 pi]``. 003's SAA sets the rate
    ``lam_dot`` (eq. 15, 1 rad/s when no limit is active), so with the defaults ``lam = t``.

    Args:
        lam: path parameter, rad (a scalar or a 1-D array).
        lam_dot: its rate, rad/s (a scalar or shaped like ``lam``).
        lam_ddot: its acceleration, rad/s^2 (a scalar or shaped like ``lam``).

    Returns:
        ``(p, pd, pdd)`` in m, m/s, m/s^2, each ``(3,)`` (or ``(k, 3)`` for ``k`` values).
    """
    lam = np.asarray(lam, dtype=float)
    s, c4 = np.sin(4.0 * lam), np.cos(4.0 * lam)
    phi = lam - math.pi / 8.0
    u = np.stack([np.cos(phi), np.sin(phi)], axis=-1)  # radial direction of the petal
    du = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)  # du/dlam; d2u/dlam2 = -u
    r, dr, ddr = FLOWER_AMP * s, 4.0 * FLOWER_AMP * c4, -16.0 * FLOWER_AMP * s
    yz = np.array([FLOWER_Y, FLOWER_Z]) + r[..., None] * u
    dyz = dr[..., None] * u + r[..., None] * du  # dp/dlam
    ddyz = (ddr - r)[..., None] * u + 2.0 * dr[..., None] * du  # d2p/dlam2
    zero = np.zeros(lam.shape + (1,))
    p = np.concatenate([zero + FLOWER_X, yz], axis=-1)
    dp = np.concatenate([zero, dyz], axis=-1)
    ddp = np.concatenate([zero, ddyz], axis=-1)
    ld = np.asarray(lam_dot, dtype=float)[..., None]
    ldd = np.asarray(lam_ddot, dtype=float)[..., None]
    return p, dp * ld, ddp * ld**2 + dp * ldd  # chain rule in t


@dataclass
class SprayConfig:
    """``[scene]`` of the spray cell: 003 section 7.3 x-xi values as defaults (m)."""

    canvas_x: float = FLOWER_X  # the path plane, 003 eq. (40)
    canvas_half_size: tuple[float, float] = (0.45, 0.4)  # half width (y), half height (z)
    y_a: float = 0.07  # path-conditioning planes, 003 eq. (32)-(35)
    y_b: float = -0.37
    z_c: float = 0.177
    z_d: float = -0.123
    y_e: float = 0.01  # link end-point planes, 003 eq. (36)-(37)
    y_f: float = -0.26
    path_markers: int = 96  # sites along the flower (0: none)

    def validate(self) -> SprayConfig:
        """Check every key; raise ``ConfigError("scene.<key>", ...)`` on the first bad one."""
        for key in ("canvas_x", "y_a", "y_b", "z_c", "z_d", "y_e", "y_f"):
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise ConfigError(f"scene.{key}", f"must be a finite number, got {v!r}")
        if not self.canvas_x > 0:
            raise ConfigError("scene.canvas_x", f"must be > 0 (ahead), got {self.canvas_x!r}")
        hs = self.canvas_half_size
        if not (len(hs) == 2 and all(isinstance(v, int | float) and v > 0 for v in hs)):
            raise ConfigError("scene.canvas_half_size", f"must be two lengths > 0, got {hs!r}")
        for lo, hi in (("y_b", "y_a"), ("z_d", "z_c"), ("y_f", "y_e")):
            if not getattr(self, lo) < getattr(self, hi):
                raise ConfigError(
                    f"scene.{lo}",
                    f"must be < {hi} = {getattr(self, hi)!r}, got {getattr(self, lo)!r}",
                )
        if not (isinstance(self.path_markers, int) and self.path_markers >= 0):
            raise ConfigError(
                "scene.path_markers", f"must be an integer >= 0, got {self.path_markers!r}"
            )
        return self


@register_scene("spray", config=SprayConfig)
class SprayScene:
    """The cell of 003 for :class:`sim.plant.Plant` (the Scene protocol of ``sim.scenes.base``).

    ``extras``: ``p_true`` (3, m) the tracked point; ``canvas_distance_true`` (1, m) its distance in
    front of the canvas (0 on the canvas); ``beta_true`` (1, rad) the angle between the gun axis
    and the canvas normal (003 eq. 39).
    """

    name = "spray"
    robot = "puma560"
    robot_options = {"base_at_shoulder": True}  # 003 footnote 6

    def __init__(self, config: SprayConfig | None = None):
        self.config = (config or SprayConfig()).validate()

    def planes(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each plane's ``(point, normal)``; the normal is the gradient of its ``sigma``."""
        c = self.config
        ex, ey, ez = np.eye(3)
        return {
            "canvas": (np.array([c.canvas_x, FLOWER_Y, FLOWER_Z]), -ex),  # faces the robot
            "plane_a": (np.array([c.canvas_x, c.y_a, FLOWER_Z]), ey),  # 003 eq. (32)
            "plane_b": (np.array([c.canvas_x, c.y_b, FLOWER_Z]), -ey),  # 003 eq. (33)
            "plane_c": (np.array([c.canvas_x, FLOWER_Y, c.z_c]), ez),  # 003 eq. (34)
            "plane_d": (np.array([c.canvas_x, FLOWER_Y, c.z_d]), -ez),  # 003 eq. (35)
            "plane_e": (np.array([0.25, c.y_e, 0.0]), ey),  # 003 eq. (36)
            "plane_f": (np.array([0.25, c.y_f, 0.0]), -ey),  # 003 eq. (37)
        }

    def build(self, arm: ArmSpec) -> None:
        """Add the canvas, the planes, the path markers and the gun (all visual only)."""
        c, world = self.config, arm.spec.worldbody
        hw, hh = c.canvas_half_size
        ex, ey, ez = np.eye(3)
        # (in-plane x axis, half sizes) per plane: the PC planes reach 0.2 m out of the canvas
        # towards the robot, the RR planes span the robot (0.75 m either side of x = 0.25)
        shapes = {
            "canvas": (ez, (hh, hw)),
            "plane_a": (ex, (0.2, hh)),
            "plane_b": (ex, (0.2, hh)),
            "plane_c": (ex, (0.2, hw)),
            "plane_d": (ex, (0.2, hw)),
            "plane_e": (ex, (0.75, 0.9)),
            "plane_f": (ex, (0.75, 0.9)),
        }
        for name, (point, normal) in self.planes().items():
            xaxis, (sx, sy) = shapes[name]
            centre = point.copy()
            if name in _PC_PLANES:  # in front of the canvas, where the gun is
                centre[0] -= 0.2
            world.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_PLANE,
                pos=centre,
                quat=frame_quat(normal, xaxis),
                size=[sx, sy, 0.05],
                contype=0,
                conaffinity=0,
                group=VISUAL_GROUP,
                rgba=[0.95, 0.95, 0.9, 1.0] if name == "canvas" else [0.9, 0.3, 0.2, 0.25],
            )
        if c.path_markers:
            lam = np.linspace(0.0, 2.0 * math.pi, c.path_markers, endpoint=False)
            for i, p in enumerate(flower_path(lam)[0]):
                world.add_site(name=f"path{i}", pos=p, size=[0.003, 0, 0], group=VISUAL_GROUP)
        tool = arm.spec.body(arm.tool_body)  # its frame is the wrist centre (d6 = 0)
        tool.add_site(name="nozzle", pos=[0, 0, NOZZLE], size=[0.005, 0, 0])
        tool.add_geom(
            name="gun",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, 0, 0, NOZZLE],
            size=[0.015, 0, 0],
            contype=0,
            conaffinity=0,
            mass=0,
            group=VISUAL_GROUP,
        )
        self._tip_name = arm.tip_site

    def bind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Look up the tracked-point site."""
        self._tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, self._tip_name)

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Nothing moves in this cell."""

    def extras(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """Truth for metrics: tracked point, its distance from the canvas, gun tilt."""
        p = data.site_xpos[self._tip].copy()
        axis = data.site_xmat[self._tip].reshape(3, 3)[:, 2]  # the gun axis (tool z)
        beta = math.acos(min(1.0, max(-1.0, float(axis[0]))))  # 003 eq. (39): vs +x, into it
        return {
            "p_true": p,
            "canvas_distance_true": np.array([self.config.canvas_x - p[0]]),
            "beta_true": np.array([beta]),
        }
