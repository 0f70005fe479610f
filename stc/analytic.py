"""000's pose vector and analytic Jacobian from one kinematics pass, compiled.

The tool's roll-pitch-yaw come from its quaternion (000 section 7 pseudo-code, the reading of
:func:`stc.rpy.quat_to_rpy`) and the analytic Jacobian is ``J = T J_n`` with
``T = diag(I, M^-1) diag(R, R)`` (000 pseudo-code, Jacobian function, line 9). A control tick
needs both; in numpy they were a dozen small calls (most of a tick's kinematics), here one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: the pseudo-code's gimbal-lock test on M33 and M23
GIMBAL = 1e-6


@njit(cache=True)
def rpy_from_quat_into(x, y, z, w, out):  # pragma: no cover - compiled
    """Roll-pitch-yaw of the unit quaternion ``(x, y, z, w)`` into ``out[0:3]``."""
    m11, m12, m13 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    m21, m22, m23 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    m33 = 1 - 2 * (x * x + y * y)
    if abs(m33) < GIMBAL and abs(m23) < GIMBAL:  # pitch = +-pi/2: roll and yaw not separable
        out[0] = 0.0
        out[1] = math.atan2(m13, m33)
        out[2] = math.atan2(m21, m22)
        return
    roll = math.atan2(-m23, m33)
    out[0] = roll
    out[1] = math.atan2(m13, math.cos(roll) * m33 - math.sin(roll) * m23)
    out[2] = math.atan2(-m12, m11)


@njit(cache=True)
def rate_inverse_into(roll, pitch, out):  # pragma: no cover - compiled
    """``M^-1`` of ``omega = M d(rpy)/dt`` into ``out`` (3x3); ``det M = cos(pitch)``, so it is
    non-finite at pitch = +-pi/2 (the gimbal lock)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    icp = 1.0 / cp if cp != 0.0 else math.inf
    out[0, 0], out[0, 1], out[0, 2] = 1.0, sr * sp * icp, -cr * sp * icp
    out[1, 0], out[1, 1], out[1, 2] = 0.0, cr, sr
    out[2, 0], out[2, 1], out[2, 2] = 0.0, -sr * icp, cr * icp


@njit(cache=True)
def tool_state_into(R, t, quat, Jn, J, pose):  # pragma: no cover - compiled
    """``pose = [t, rpy]`` and ``J = T J_n`` (module docstring) into the caller's arrays.

    ``quat`` is Pinocchio's ``(x, y, z, w)`` of ``R``; ``Jn`` the tool-frame Jacobian (6 x n).
    """
    n = Jn.shape[1]
    for a in range(3):
        pose[a] = t[a]
    rpy = pose[3:]
    rpy_from_quat_into(quat[0], quat[1], quat[2], quat[3], rpy)
    Minv = np.empty((3, 3))
    rate_inverse_into(rpy[0], rpy[1], Minv)
    w = np.empty(3)
    for c in range(n):
        for a in range(3):  # linear rows: R v; angular rows: M^-1 R w
            acc_v = 0.0
            acc_w = 0.0
            for k in range(3):
                acc_v += R[a, k] * Jn[k, c]
                acc_w += R[a, k] * Jn[3 + k, c]
            J[a, c] = acc_v
            w[a] = acc_w
        for a in range(3):
            J[3 + a, c] = Minv[a, 0] * w[0] + Minv[a, 1] * w[1] + Minv[a, 2] * w[2]
