"""003's constraint functions and gradients: canvas planes (PC) and C-space limits (RR).

Path conditioning (003 eq. (32)-(35)), on the modified reference ``p_ref*``:
``sigma_a = y - y_a``, ``sigma_b = -(y - y_b)``, ``sigma_c = z - z_c``, ``sigma_d = -(z - z_d)``.

Redundancy resolution, on the configuration ``q`` of the five driven joints:

- link end-points between two vertical planes (003 eq. (36)-(37)), ``sigma = y_i - y_e`` and
  ``sigma = -(y_i - y_f)`` for the end-points ``p_1 ... p_6`` of the six moving links;
- joint limits (003 eq. (38)), ``sigma = -1 + |q_norm,i|``, ``q_norm = (q - q_mid) / (dq_max / 2)``;
- tool orientation (003 eq. (39)), ``sigma = beta - beta_max``, ``beta`` the angle between the gun
  axis and the canvas normal.

End-points (a reading, docs/reproduction_003.md): ``p_1 ... p_4`` are the origins of DH frames
1-4 (shoulder, elbow, forearm offset, wrist centre); the toolbox's frames 5 and 6 sit at the wrist
centre too, so ``p_5`` is the flange, 56 mm out along the gun axis (200 mm nozzle distance minus
the 144 mm tool length, 003 section 7.3 ix), and ``p_6`` the nozzle. ``p_1`` never moves and
``p_5`` lies between ``p_4`` and ``p_6``, as 003's footnote 7 says of its points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stc.errors import ConfigError
from stc.robot import Robot
from stc.tasks.geometry import PC_GRAD, pc_sigma  # 003 eq. (32)-(35), shared with stc.tasks

__all__ = ["PC_GRAD", "LINK_POINTS", "PC_NAMES", "TickKinematics", "link_points", "pc_sigma"]
__all__ += ["rr_approach", "rr_names", "tick_kinematics"]

PC_NAMES = ("a", "b", "c", "d")
LINK_POINTS = 6


def rr_names(joints: int) -> tuple[str, ...]:
    """Names of the RR rows in order: planes e, planes f, joint limits, orientation."""
    pts = range(1, LINK_POINTS + 1)
    return (
        *(f"p{i}e" for i in pts),
        *(f"p{i}f" for i in pts),
        *(f"q{i}" for i in range(1, joints + 1)),
        "or",
    )


@dataclass
class TickKinematics:
    """Everything 003's algorithms need from ``q`` (held for one robot period).

    Attributes:
        p: the tracked point ``l(q)``, m.
        J: its position Jacobian over the driven joints, ``(3, n)``.
        points: link end-points ``p_1 ... p_6``, ``(6, 3)``, m.
        beta: gun-axis angle to the canvas normal, rad.
        sigma_rr: RR constraint values in the order of :func:`rr_names`.
        grad_rr: their gradients with respect to ``q``, one row each.
        q_norm: normalised joint positions (003 eq. (38)).
    """

    p: np.ndarray
    J: np.ndarray
    points: np.ndarray
    beta: float
    sigma_rr: np.ndarray
    grad_rr: np.ndarray
    q_norm: np.ndarray


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross costs ~17 us a call here, 20x this)."""
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1], axis=-1)


JACOBIANS = ("dh", "model")


def link_points(
    robot: Robot,
    q: np.ndarray,
    n: int,
    flange: float,
    nozzle: float,
    jacobians: str | None = None,
):
    """End-points ``p_1 ... p_6`` and their position Jacobians over the first ``n`` joints.

    ``jacobians="dh"`` (the default for a DH robot, the reproduction's arithmetic): a point
    ``x`` carried by link ``k`` moves with joints ``j <= k`` as ``z_j x (x - o_j)`` (revolute
    joints turning about their frame's z axis; ``z_j, o_j`` the joint's axis and origin).
    ``"model"`` (the default for a robot from a model file, whatever its joint axes): the
    robot's Jacobians, of the joint frames for ``p_1 ... p_4`` and of the tool frame moved to
    ``p_5``, ``p_6`` (``v_x = v_tool + omega x (x - p_tool)``). On the PUMA-560 the two agree
    to a few 1e-16 (tests/test_tracking.py).
    """
    if jacobians is None:
        jacobians = "dh" if robot.dh is not None else "model"
    if jacobians not in JACOBIANS:
        raise ConfigError("jacobians", f"must be one of {JACOBIANS}, got {jacobians!r}")
    T = robot.fk(q)
    gun = T[:3, 2]  # the tool z axis: the gun axis (003 section 7)
    origins = robot.joint_origins(q)  # runs the kinematics: DH frame origins 0..n
    wrist = origins[4]
    pts = np.array([*origins[1:5], wrist + flange * gun, wrist + nozzle * gun])
    if jacobians == "model":
        return pts, _model_jacobians(robot, q, n, pts, T[:3, 3])
    axes = np.array([robot.data.oMi[j].rotation[:, 2] for j in range(1, robot.n + 1)])
    joint_pos = np.array([robot.data.oMi[j].translation for j in range(1, robot.n + 1)])
    carrier = np.array([1, 2, 3, 4, robot.n, robot.n])  # the link that carries each point
    moves = np.arange(n)[None, :] < carrier[:, None]  # joint j moves point i
    cols = _cross(axes[None, :n], pts[:, None] - joint_pos[None, :n])  # (points, joints, 3)
    jac = np.where(moves[..., None], cols, 0.0).transpose(0, 2, 1)
    return pts, jac


def _model_jacobians(robot: Robot, q, n: int, pts: np.ndarray, p_tool: np.ndarray):
    """``(6, 3, n)``: the joint frames' Jacobians (``p_1 ... p_4`` are the origins of joints
    2-5) and the tool's shifted to the gun-axis points ``p_5``, ``p_6``."""
    jac = np.empty((len(pts), 3, n))
    for i, joint in enumerate(robot.joint_names[1:5]):
        jac[i] = robot.frame_jacobian(q, joint, "world")[:3, :n]
    J_tool = robot.frame_jacobian(q, "tool", "world")[:, :n]
    for i in (4, 5):  # omega x (x - p_tool), column by column
        jac[i] = J_tool[:3] + _cross(J_tool[3:].T, pts[i] - p_tool).T
    return jac


def tick_kinematics(robot: Robot, q_full: np.ndarray, P) -> TickKinematics:
    """Evaluate the tracked point, its Jacobian and every RR constraint at ``q_full``.

    Args:
        robot: the PUMA-560 (six joints; the first ``len(P.q_mid)`` are driven).
        q_full: all joint positions, rad.
        P: the controller parameters (:class:`stc.papers.p003_tracking.controller.TrackingParams`).
    """
    n = len(P.q_mid)
    q = q_full[:n]
    pts, jac = link_points(robot, q_full, n, P.flange_distance, P.nozzle_distance)
    Jw = robot.jacobian(q_full, "world")  # the tracked point (the robot's tool point)
    J = Jw[:3, :n]
    T = robot.fk(q_full)
    p, z = T[:3, 3].copy(), T[:3, 2].copy()
    normal = np.asarray(P.canvas_normal, dtype=float)
    beta = math.acos(min(1.0, max(-1.0, float(z @ normal))))
    s_e = pts[:, 1] - P.y_e  # 003 eq. (36)
    s_f = -(pts[:, 1] - P.y_f)  # 003 eq. (37)
    half = 0.5 * np.asarray(P.dq_max)
    q_norm = (q - np.asarray(P.q_mid)) / half
    s_q = -1.0 + np.abs(q_norm)  # 003 eq. (38)
    s_or = beta - P.beta_max  # 003 eq. (39)
    g_e, g_f = jac[:, 1, :], -jac[:, 1, :]
    g_q = np.diag(np.sign(q_norm) / half)
    # d(cos beta)/dt = w . (z x normal), so grad beta = -Jw^T (z x normal) / sin beta; beta = 0
    # (gun on the normal) has no direction, and there the constraint is far from active
    zn = _cross(z, normal)
    s = float(np.linalg.norm(zn))
    g_or = -(Jw[3:, :n].T @ zn) / s if s > 1e-9 else np.zeros(n)
    sigma = np.concatenate([s_e, s_f, s_q, [s_or]])
    grad = np.vstack([g_e, g_f, g_q, g_or[None, :]])
    return TickKinematics(p, J, pts, beta, sigma, grad, q_norm)


def rr_approach(P) -> np.ndarray:
    """``K_RR,i`` per RR row (003 section 7.3 iv): planes and joints, then orientation."""
    n = len(P.q_mid)
    return np.concatenate(
        [np.full(2 * LINK_POINTS, P.K_rr_plane), np.full(n, P.K_rr_joint), [P.K_rr_or]]
    )
