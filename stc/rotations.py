"""Every rotation helper of stc, once: roll-pitch-yaw, quaternions, angle wrapping.

Convention: roll-pitch-yaw is ``R = Rx(roll) Ry(pitch) Rz(yaw)`` (000's pseudo-code: its rate
matrix ``M`` is the one of this product). Quaternions come in two orders, named in each
function: Pinocchio's ``(x, y, z, w)`` and MuJoCo's ``(w, x, y, z)``.

The formulas were gathered here from the modules that used them, unchanged, so that every
caller computes bit for bit what it did before; two helpers that look alike but round
differently stay two functions (:func:`wrap_angle` is the only merge, of two identical copies).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from stc.errors import RobotModelError
from stc.validate import as_finite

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


# 000's pose vector and analytic Jacobian from one kinematics pass: the tool's roll-pitch-yaw
# from its quaternion (the reading of quat_to_rpy) and J = T J_n, T = diag(I, M^-1) diag(R, R)
# (000 pseudo-code, Jacobian function, line 9). A control tick needs both; in numpy they were a
# dozen small calls (most of a tick's kinematics), here one. It sits in this file, not beside
# the robot, because numba's on-disk cache keys a kernel on its own file only: a kernel calling
# into another file's kernel would keep running a stale copy after that file changed.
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


def rpy_from_quat(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Roll-pitch-yaw of the unit quaternion ``(x, y, z, w)``, unchecked (a control tick's)."""
    out = np.empty(3)
    rpy_from_quat_into(x, y, z, w, out)  # one compiled definition for numpy and numba callers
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
    return rpy_from_quat(*(float(v) for v in quat / norm))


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
        rate_inverse_into(r, p, out)
        return out
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    return np.array([[1.0, 0.0, sp], [0.0, cr, -sr * cp], [0.0, sr, cr * cp]])


def roll_pitch_of(n: np.ndarray) -> np.ndarray:
    """Roll and pitch that point the tool z axis along the unit vector ``n`` (002 Table 1, l. 2).

    With ``R = Rx(roll) Ry(pitch) Rz(yaw)`` the z column is ``[sin p, -sin r cos p,
    cos r cos p]`` whatever the yaw, so ``p = asin(n_x)``, ``r = atan2(-n_y, n_z)``.
    """
    return np.array([math.atan2(-n[1], n[2]), math.asin(max(-1.0, min(1.0, n[0])))])


def is_rigid(T) -> bool:
    """``T`` is a finite 4x4 rigid transform: a proper rotation block (orthonormal to 1e-9,
    ``det > 0``) and the last row ``[0, 0, 0, 1]`` (to rounding)."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.isfinite(T).all() or not np.allclose(T[3], [0, 0, 0, 1]):
        return False
    return is_rotation(T[:3, :3])


def is_rotation(R) -> bool:
    """``R`` is a proper rotation matrix: orthonormal to 1e-9 and ``det > 0``."""
    return bool(np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0)


def wrap_angle(a):
    """Angles to ``[-pi, pi)``: compare angles, not numbers (roll crosses +-pi at home)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def quat_matrix(quat) -> np.ndarray:
    """Rotation matrix of a quaternion ``(w, x, y, z)``, normalised first (MuJoCo's order)."""
    w, x, y, z = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_quat(R) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of a rotation matrix, by MuJoCo's own ``mju_mat2Quat``.

    MuJoCo's conversion, not a formula of ours, so that a pose written into a MuJoCo model is
    the one MuJoCo itself would compute; imported here, not at the top, so that the formulation
    layer does not load MuJoCo for the functions above.
    """
    import mujoco

    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def rpy_quat(rpy) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of a roll-pitch-yaw vector (through :func:`rpy_to_matrix`)."""
    return matrix_quat(rpy_to_matrix(rpy))


def frame_quat(normal, xaxis) -> np.ndarray:
    """Quaternion ``(w, x, y, z)`` of the frame with z along ``normal`` and x along ``xaxis``."""
    z, x = np.asarray(normal, dtype=float), np.asarray(xaxis, dtype=float)
    return matrix_quat(np.column_stack([x, np.cross(z, x), z]))
