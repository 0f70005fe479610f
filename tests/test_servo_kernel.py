"""The "c" engine's compiled servo gains (sim.servo_kernel) against the same model in numpy."""

import math

import mujoco
import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.plant_engine import _mean_acceleration_map
from sim.scenes import make_scene
from stc.measurement import Command


def _numpy_gains(servo, mode, kp, kv, q_ref, qd_ref, Ts):
    """``ActuatorServo.set_gains`` as numpy (sim.plant_engine's docstring): what it must write."""
    m, d, n = servo.model, servo.data, servo.n
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    M = M[:n, :n]
    mii = np.diag(M).copy()
    coriolis = d.qfrc_bias[:n] - d.qfrc_gravcomp[:n]
    ed0 = qd_ref - d.qvel[:n]
    if mode == "position":
        r = _mean_acceleration_map(kp, kv, m.opt.timestep, round(Ts / m.opt.timestep))
        acc = r[0] * (q_ref - d.qpos[:n]) + r[1] * ed0
    else:
        acc = kv * ed0
    coupling = M @ acc - mii * acc
    return {
        "act": coupling,
        "ctrl": coupling if mode == "position" else np.zeros(n),
        "gain": kp * mii if mode == "position" else np.zeros(n),
        "b0": kv * mii * qd_ref + coriolis,
        "b1": -kp * mii if mode == "position" else np.zeros(n),
        "b2": -kv * mii + m.dof_damping[:n],
    }


@pytest.mark.parametrize("mode", ["position", "velocity"])
def test_compiled_gains_equal_the_numpy_servo_model(mode):
    plant = Plant(make_scene("polishing", {}), PlantConfig(servo=mode, engine="c"))
    servo, m, d, n = plant._servo_c, plant.model, plant.data, plant.n
    rng = np.random.default_rng(1)
    for k in range(8):  # moving: Coriolis and the coupling are not zero
        qd = 0.3 * np.sin(0.5 * k + np.arange(n))
        value = d.qpos[:n] + plant.config.Ts * qd if mode == "position" else qd
        plant.apply(Command(mode, value, qd_ff=qd if mode == "position" else None))
        plant.step()
        q_ref, qd_ref = d.qpos[:n] + rng.normal(0, 1e-3, n), rng.normal(0, 0.2, n)
        kp, kv = (2 * math.pi * 20.0) ** 2, 2 * 2 * math.pi * 20.0
        want = _numpy_gains(servo, mode, kp, kv, q_ref, qd_ref, plant.config.Ts)
        servo.set_gains(mode, kp, kv, q_ref, qd_ref, plant.config.Ts)
        got = {
            "act": d.act[servo._cpl_adr], "ctrl": d.ctrl[servo._cpl],
            "gain": m.actuator_gainprm[:n, 0], "b0": m.actuator_biasprm[:n, 0],
            "b1": m.actuator_biasprm[:n, 1], "b2": m.actuator_biasprm[:n, 2],
        }  # fmt: skip
        for key, value in want.items():
            np.testing.assert_allclose(got[key], value, rtol=1e-12, atol=1e-12, err_msg=key)
        assert np.abs(want["act"]).max() > 1e-3  # the coupling was exercised
        if mode == "velocity":
            np.testing.assert_array_equal(m.actuator_dynprm[servo._cpl, 0], 1.0 / kv)
