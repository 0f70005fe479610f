"""The plant's "c" engine (sim.plant_engine) against the python one: servo tracking, F/T tare,
scene hooks once per tick, determinism."""

import math

import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.scenes import make_scene
from sim.scenes.base import EmptyScene
from stc.errors import ConfigError
from stc.measurement import Command


def tracking_rms(plant: Plant, servo: str, amp=0.05, hz=1.0, seconds=1.0) -> float:
    """rms of q - q_cmd (position) or qd - qd_cmd (velocity) at the samples, after 0.2 s."""
    q0, Ts, w = plant.robot.q_home.copy(), plant.config.Ts, 2 * math.pi * hz
    errs = []
    for k in range(round(seconds / Ts)):
        t = (k + 1) * Ts
        q_cmd, qd_cmd = q0 + amp * math.sin(w * t), np.full(plant.n, amp * w * math.cos(w * t))
        cmd = Command("position", q_cmd, qd_cmd) if servo == "position" else None
        plant.apply(cmd or Command("velocity", qd_cmd))
        plant.step()
        m = plant.read()
        if t > 0.2:
            errs.append(m.q - q_cmd if servo == "position" else m.qd - qd_cmd)
    return float(np.sqrt(np.mean(np.square(errs))))


# measured (docs/performance.md): python 2.6e-5 rad / 3.9e-3 rad/s, c 1.8e-5 rad / 5.1e-3 rad/s
@pytest.mark.parametrize("servo, bound", [("position", 1e-4), ("velocity", 1e-2)])
def test_c_servo_tracks_a_sine_in_free_space_as_well_as_the_python_one(servo, bound):
    rms = {
        e: tracking_rms(Plant(EmptyScene("sawyer"), PlantConfig(servo=servo, engine=e)), servo)
        for e in ("python", "c")
    }
    assert rms["c"] < bound
    assert rms["c"] < 2.0 * rms["python"]


def test_c_servo_without_the_coupling_actuators_is_worse():
    """The inertial coupling term is what brings the velocity servo to the python one's."""
    plant = Plant(EmptyScene("sawyer"), PlantConfig(servo="velocity", engine="c"))
    plant._servo_c.coupling = False
    assert tracking_rms(plant, "velocity") > 2 * tracking_rms(
        Plant(EmptyScene("sawyer"), PlantConfig(servo="velocity", engine="c")), "velocity"
    )


def test_c_engine_tares_the_tool_and_holds_still_at_rest():
    for engine in ("python", "c"):
        plant = Plant(EmptyScene("kr6"), PlantConfig(engine=engine))
        q0 = plant.robot.q_home
        for _ in range(10):
            plant.apply(Command("velocity", np.zeros(plant.n)))
            plant.step()
        m = plant.read()
        assert np.abs(m.wrench).max() < 1e-3, engine  # N, N m: only the tool's tiny motion
        assert np.abs(m.q - q0).max() < 1e-5, engine


def test_moving_polishing_base_follows_its_path_at_every_substep():
    scene = make_scene("polishing", {"motion_amplitude": [0.01, 0.0, 0.0], "motion_hz": 2.0})
    plant = Plant(scene, PlantConfig(servo="velocity", engine="c"))
    plant.apply(Command("velocity", np.zeros(plant.n)))
    plant.step()
    # the pose of the last substep, taken at t = Ts - timestep
    pos, quat = scene.base_pose(plant.config.Ts - plant.config.timestep)
    np.testing.assert_allclose(plant.data.mocap_pos[0], pos, atol=1e-15)
    np.testing.assert_allclose(plant.data.mocap_quat[0], quat, atol=1e-15)


def polishing_samples(engine: str, ticks: int = 25) -> list[np.ndarray]:
    plant = Plant(make_scene("polishing", {}), PlantConfig(servo="velocity", engine=engine))
    out = []
    for k in range(ticks):
        qd = np.full(plant.n, 0.05 * math.sin(0.3 * k))
        plant.apply(Command("velocity", qd))
        plant.step()
        m = plant.read()
        out.append(np.concatenate([[m.t], m.q, m.qd, m.wrench, *m.extras.values()]))
    return out


def test_c_engine_is_deterministic_bitwise():
    a, b = polishing_samples("c"), polishing_samples("c")
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_engine_names_are_checked():
    with pytest.raises(ConfigError, match="plant.engine"):
        PlantConfig(engine="fortran").validate()


def test_identical_configs_write_bitwise_identical_tick_logs_with_the_c_engine(tmp_path):
    from pathlib import Path

    from stc.app.cli import main

    config = Path(__file__).parent.parent / "examples" / "configs" / "polishing_sawyer.toml"
    logs = []
    for run in ("a", "b"):
        args = ["run", str(config), "--set", "scenario.duration_s=0.2",
                "--set", "compare.closed_loop=[]", "--set", "compare.replay=[]",
                "--set", "plant.engine=c", "--out", str(tmp_path / run)]  # fmt: skip
        assert main(args) == 0
        (log,) = (tmp_path / run).glob("*.runlog.jsonl")
        logs.append(log.read_bytes())
    assert len(logs[0]) > 0 and logs[0] == logs[1]


@pytest.mark.parametrize("engine", ["python", "c"])
def test_jointed_polishing_base_moves_along_its_path_with_its_velocity(engine):
    """scene.base = "joints": the sheet's pose is the mocap path's, and it has the velocity."""
    table = {"motion_amplitude": [0.02, 0.02, 0.005], "motion_hz": 0.5, "tilt_amplitude": 0.15,
             "tilt_hz": 0.5}  # fmt: skip
    scene = make_scene("polishing", {**table, "base": "joints"})
    plant = Plant(scene, PlantConfig(servo="velocity", engine=engine))
    for _ in range(5):
        plant.apply(Command("velocity", np.zeros(plant.n)))
        plant.step()
    d, base = plant.data, scene._base
    t_last = plant.t - plant.config.timestep  # the last step's path point (xpos: before it)
    pos, quat = scene.base_pose(t_last)
    np.testing.assert_allclose(d.xpos[base], pos, atol=1e-9)
    np.testing.assert_allclose(d.xquat[base], quat, atol=1e-9)
    _, v = scene._jointed.state(t_last)  # written before the last step, what contact saw
    dof = plant.model.jnt_dofadr[plant.model.body_jntadr[base]]
    np.testing.assert_allclose(d.qvel[dof : dof + 4], v, atol=1e-7)  # the sheet's push
    assert np.abs(v[:3]).max() > 0.01  # m/s: a real surface velocity


def test_physics_replay_steps_the_run_s_own_states():
    from sim.plant_engine import PhysicsReplay

    plant = Plant(make_scene("polishing", {}), PlantConfig(servo="velocity", engine="c"))
    replay = plant._runner.replay = PhysicsReplay(plant._runner)
    for k in range(15):
        plant.apply(Command("velocity", np.full(plant.n, 0.1 * math.sin(0.3 * k))))
        plant.step()
        # the copy ran the same substeps from the same state: the same state, bitwise
        assert np.array_equal(replay.copy.qpos, plant.data.qpos), k
        assert np.array_equal(replay.copy.qvel, plant.data.qvel), k
    assert replay.steps == 15 * plant.substeps and replay.skipped == 0 and replay.factor > 0
