"""Roll-pitch-yaw angles as 000 uses them: from a quaternion, to a matrix, and their rates."""

from __future__ import annotations

import math

import numpy as np

from stc.analytic import rate_inverse_into, rpy_from_quat_into
from stc.errors import RobotModelError
from stc.validate import as_finite


def _rpy_from_quat(x: float, y: float, z: float, w: float) -> np.ndarray:
    out = np.empty(3)
    rpy_from_quat_into(x, y, z, w, out)  # one compiled definition (stc.analytic)
    return out


def quat_to_rpy(quat) -> np.ndarray:
    """Roll-pitch-yaw from a quaternion ``(x, y, z, w)`` (000 section 7 pseudo-code).

    The pseudo-code prints the diagonal entries ``M11 = 1 - 2(q1^2 + q3^2)`` and
    ``M22 = 1 - 2(q1^2 + q2^2)``; with those ``M`` is not a rotation matrix, so the standard
    ``1 - 2(q2^2 + q3^2)`` and ``1 - 2(q1^2 + q3^2)`` are used. The branches and the 1e-6
    gimbal-lock test are the pseudo-code's. The quaternion is normalised first.
    """
    quat = as_finite("quat", quat, shape=(4,))
    norm = float(np.linalg.norm(quat))
    if norm < 1e-12:
        raise RobotModelError(f"quat: expected a unit quaternion, got {quat!r}")
    return _rpy_from_quat(*(float(v) for v in quat / norm))


def rpy_to_matrix(rpy) -> np.ndarray:
    """Rotation ``Rx(roll) Ry(pitch) Rz(yaw)`` of a roll-pitch-yaw vector."""
    r, p, y = as_finite("rpy", rpy, shape=(3,))
    cr, sr, cp, sp, cy, sy = (f(v) for v in (r, p, y) for f in (math.cos, math.sin))
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rx @ ry @ rz


def rpy_rate_matrix(rpy, inverse: bool = False) -> np.ndarray:
    """``M`` with ``omega = M d(rpy)/dt`` (000 pseudo-code, Jacobian function, line 9).

    With ``inverse=True``, the closed-form ``M^-1`` (``det M = cos(pitch)``): it is non-finite
    at pitch = +-pi/2, the gimbal lock of roll-pitch-yaw.
    """
    r, p = float(rpy[0]), float(rpy[1])
    if inverse:
        out = np.empty((3, 3))
        rate_inverse_into(r, p, out)  # one compiled definition (stc.analytic)
        return out
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    return np.array([[1.0, 0.0, sp], [0.0, cr, -sr * cp], [0.0, sr, cr * cp]])
