"""The two readings of a frame's pose that :class:`stc.tasks.FrameTask` offers, and their rates.

- ``"log"``: the pose is a 4x4 transform, its error ``[p_ref - p; log(R_ref R^T)]`` (world
  axes), its rows the geometric Jacobian ``J_w``, its drift Pinocchio's exact ``Jdot_w qd``.
- ``"rpy"``: the papers' pose vector ``p = [x y z roll pitch yaw]`` (``R = Rx Ry Rz``,
  :mod:`stc.rotations`; 000 section 7, 002 Table 1), its error ``p_ref - p`` with the angles
  wrapped, its rows the analytic Jacobian ``J = diag(I, M^-1) J_w`` (``omega = M d(rpy)/dt``,
  :meth:`stc.robot.Robot.analytic_jacobian`), its exact drift :func:`rpy_drift`.

:class:`PoseDifference` is the backward difference of successive targets in either reading
(000 pseudo-code line 4): ``[dp; log(R_k R_{k-1}^T)] / Ts`` for a transform, ``(p_k - p_{k-1})
/ Ts`` with the angle differences wrapped for a pose vector (002 Table 1, line 8: roll crosses
+-pi when the tool points down).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from stc.filters import BackwardDifference
from stc.robot import Robot
from stc.rotations import rpy_rate_matrix, wrap_angle

ORIENTATIONS = ("log", "rpy")


def rpy_drift(robot: Robot, q: np.ndarray, qd: np.ndarray, frame: str, pose: np.ndarray):
    """``d/dt (J qd) - J qdd`` of the analytic Jacobian of ``frame`` at ``pose`` (its rpy pose).

    Linear rows: the classical acceleration ``Jdot_v qd`` (world). Angular rows: from
    ``d(rpy)/dt = M^-1 omega``, ``d^2(rpy)/dt^2 = M^-1 (omega_dot - Mdot d(rpy)/dt)`` with
    ``omega_dot = J_w qdd + Jdot_w qd``; non-finite at the gimbal lock (pitch = +-pi/2)."""
    drift_w = robot.frame_jdot_qd(q, qd, frame)
    omega = robot.frame_jacobian(q, frame, "world")[3:] @ qd
    Minv = rpy_rate_matrix(pose[3:], inverse=True)
    rd, pd, _ = Minv @ omega  # roll and pitch rates (M does not depend on yaw)
    cr, sr = math.cos(pose[3]), math.sin(pose[3])
    cp, sp = math.cos(pose[4]), math.sin(pose[4])
    Mdot = np.array(  # d/dt of M = [[1, 0, sp], [0, cr, -sr cp], [0, sr, cr cp]]
        [
            [0.0, 0.0, cp * pd],
            [0.0, -sr * rd, -cr * cp * rd + sr * sp * pd],
            [0.0, cr * rd, -sr * cp * rd - cr * sp * pd],
        ]
    )
    return np.concatenate([drift_w[:3], Minv @ (drift_w[3:] - Mdot @ (Minv @ omega))])


def rpy_about(pose: np.ndarray, at: np.ndarray) -> np.ndarray:
    """``pose`` with its angles taken within pi of those of ``at`` (a continuous output)."""
    y = pose.copy()
    y[3:] = at[3:] + wrap_angle(pose[3:] - at[3:])
    return y


class PoseDifference(BackwardDifference):
    """Backward difference of successive targets, a 6-vector rate (module docstring); zero at
    the first sample. ``prev`` is the previous target, as for :class:`BackwardDifference`."""

    def __init__(self, Ts: float, orientation: str):
        super().__init__(Ts)
        self.orientation = orientation

    def update(self, x) -> np.ndarray:
        x = np.array(x, dtype=float)
        if self.prev is None:
            d = np.zeros(6)
        elif self.orientation == "rpy":
            d = x - self.prev
            d[3:] = wrap_angle(d[3:])
            d = d / self.Ts
        else:
            dR = pin.log3(x[:3, :3] @ self.prev[:3, :3].T)  # world axes, as omega
            d = np.concatenate([x[:3, 3] - self.prev[:3, 3], dR]) / self.Ts
        self.prev = x
        return d
