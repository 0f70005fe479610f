"""000's pose vector and analytic Jacobian from one kinematics pass, compiled.

The tool's roll-pitch-yaw come from its quaternion (000 section 7 pseudo-code, the reading of
:func:`stc.rotations.quat_to_rpy`) and the analytic Jacobian is ``J = T J_n`` with
``T = diag(I, M^-1) diag(R, R)`` (000 pseudo-code, Jacobian function, line 9). A control tick
needs both; in numpy they were a dozen small calls (most of a tick's kinematics), here one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from stc.rotations import rate_inverse_into, rpy_from_quat_into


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
