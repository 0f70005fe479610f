"""The "c" engine's servo gains of a tick in one compiled call (``ActuatorServo.set_gains``).

``sim.plant_engine.ActuatorServo`` turns the computed-torque servo into MuJoCo actuators whose
gains and bias are set once per tick from the state at the tick start (the module docstring of
``sim.plant_engine`` gives the model). Written in numpy that was ~20 small operations, ~23 us a
tick on this VM; here it is one call on views of MuJoCo's own arrays (``MjModel`` and ``MjData``
never move their buffers), the same arithmetic with the products summed in column order.
"""

from __future__ import annotations

import numpy as np
from numba import njit

POSITION, VELOCITY = 0, 1


@njit(cache=True, nogil=True)
def set_gains_into(
    mode: int,
    kp: float,
    kv: float,
    M: np.ndarray,  # (nv, nv) MuJoCo's mass matrix at the tick start (mj_fullM)
    q: np.ndarray,  # (n,) views of qpos, qvel, qfrc_bias, qfrc_gravcomp
    qd: np.ndarray,
    bias: np.ndarray,
    gravcomp: np.ndarray,
    q_ref: np.ndarray,
    qd_ref: np.ndarray,
    r0: float,  # position mode: the mean acceleration map (plant_engine._mean_acceleration_map)
    r1: float,
    coupling: bool,
    damping: np.ndarray,  # (n,) the joints' viscous damping
    act: np.ndarray,  # MjData.act, MjData.ctrl
    ctrl: np.ndarray,
    cpl: np.ndarray,  # int64 (n,): the coupling actuators' ids, and their act addresses
    cpl_adr: np.ndarray,
    dynprm: np.ndarray,  # MjModel.actuator_dynprm, _gainprm, _biasprm (nu, 10)
    gainprm: np.ndarray,
    biasprm: np.ndarray,
) -> None:
    n = q.shape[0]
    acc = np.empty(n)
    for i in range(n):
        ed0 = qd_ref[i] - qd[i]
        acc[i] = r0 * (q_ref[i] - q[i]) + r1 * ed0 if mode == POSITION else kv * ed0
    for i in range(n):
        mii = M[i, i]
        c = 0.0  # the off-diagonal part of (M acc)_i
        if coupling:
            for j in range(n):
                if j != i:
                    c += M[i, j] * acc[j]
        act[cpl_adr[i]] = c
        ctrl[cpl[i]] = c if mode == POSITION else 0.0
        if mode == VELOCITY and kv > 0:
            dynprm[cpl[i], 0] = 1.0 / kv
        kv_m = kv * mii
        gainprm[i, 0] = kp * mii if mode == POSITION else 0.0
        biasprm[i, 0] = kv_m * qd_ref[i] + (bias[i] - gravcomp[i])  # Coriolis; gravity is live
        biasprm[i, 1] = -kp * mii if mode == POSITION else 0.0
        biasprm[i, 2] = -kv_m + damping[i]
