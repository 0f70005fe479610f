"""Faults 8-13: rank loss, command limits, joint-limit braking, stale and implausible samples,
and a force over the configured maximum."""

import numpy as np
import pytest

from sim.loop import run_loop
from sim.plant import Plant, PlantConfig
from sim.scenes.base import EmptyScene
from solvers import make_resolver
from stc.controllers.hold_press import HoldPress, HoldPressParams
from stc.errors import RunAborted
from stc.measurement import Command, Measurement
from stc.papers.p000_polishing.controller import SurfaceTreatment, SurfaceTreatmentParams
from stc.robots import get_robot
from stc.safety import SafetyConfig, SafetyMonitor


def sample(robot, q=None, t=0.0, qd=None, wrench=None):
    q = robot.q_home if q is None else q
    qd = np.zeros(robot.n) if qd is None else qd
    return Measurement(t, q, qd, wrench=wrench)


def test_08_level1_rank_loss_aborts_with_the_smallest_singular_value():
    robot = get_robot("sawyer", tool_length=0.032)
    c = SurfaceTreatment(robot, SurfaceTreatmentParams(), make_resolver("pinv"), 0.02)
    c.reset(sample(robot, wrench=np.zeros(6)))
    with pytest.raises(
        RunAborted, match=r"lost row rank \(singular values \[.*\].*smallest/largest"
    ):
        c.step(sample(robot, q=np.zeros(robot.n), wrench=np.zeros(6)))


def test_09_velocity_and_acceleration_beyond_limits_are_limited_and_recorded():
    robot = get_robot("kr6")
    safety = SafetyMonitor(robot, SafetyConfig(max_acceleration=10.0), 0.01)
    m = sample(robot)
    cmd = safety.limit(Command("velocity", np.full(robot.n, 50.0)), m)
    assert np.all(np.abs(cmd.value) <= 10.0 * 0.01 + 1e-12)  # acceleration bound first
    assert safety.events["acceleration_limited"] == 1
    for _ in range(200):  # keep asking: the speed climbs to the joint limits, never past them
        cmd = safety.limit(Command("velocity", np.full(robot.n, 50.0)), m)
    assert np.all(cmd.value <= robot.velocity + 1e-12)
    assert safety.events["velocity_limited"] > 0


def test_10_a_joint_heading_fast_into_its_limit_is_braked_within_it():
    plant = Plant(EmptyScene("kr6"), PlantConfig(Ts=0.01, servo="velocity"))
    robot = plant.robot
    q0 = robot.q_home.copy()
    q0[0] = robot.upper[0] - 0.3
    plant.reset(q0)
    safety = SafetyMonitor(robot, SafetyConfig(max_acceleration=20.0), 0.01)

    class Rush:  # drives joint 1 at full speed into its upper limit
        name, info = "rush", {}

        def reset(self, m):
            pass

        def step(self, m):
            v = np.zeros(robot.n)
            v[0] = robot.velocity[0]
            return Command("velocity", v)

    peak = -np.inf
    m = plant.read()
    for _ in range(150):
        m = safety.check(m)
        plant.apply(safety.limit(Rush().step(m), m))
        plant.step()
        m = plant.read()
        peak = max(peak, m.q[0])
    assert peak < robot.upper[0]  # braked inside the limit
    assert safety.events["braked"] > 0


def test_11_stale_samples_brake_then_abort_naming_the_age():
    robot = get_robot("kr6")
    safety = SafetyMonitor(robot, SafetyConfig(watchdog_ticks=3), 0.01)
    m = sample(robot, t=1.0)
    safety.check(m)
    for _ in range(3):  # the same timestamp again: held, and the command brakes to rest
        safety.check(sample(robot, t=1.0))
        assert safety.braking
        cmd = safety.limit(Command("velocity", np.ones(robot.n)), m)
        assert np.all(np.abs(cmd.value) <= 50.0 * 0.01)
    with pytest.raises(RunAborted, match=r"watchdog: no valid sample for 0\.040 s \(4 ticks\)"):
        safety.check(sample(robot, t=1.0))


def test_12_a_measured_joint_jump_is_rejected_as_implausible():
    robot = get_robot("kr6")
    safety = SafetyMonitor(robot, SafetyConfig(max_joint_jump=0.2), 0.01)
    good = safety.check(sample(robot, t=0.0))
    q = robot.q_home.copy()
    q[2] += 0.7
    used = safety.check(sample(robot, q=q, t=0.01))
    assert used is good  # the controller keeps the last plausible sample
    assert safety.events["rejected_samples"] == 1


def test_13_contact_force_over_the_maximum_aborts_naming_the_constraint():
    plant = Plant(EmptyScene("sawyer"))
    safety = SafetyMonitor(plant.robot, SafetyConfig(max_force=60.0), plant.config.Ts)
    ctrl = HoldPress(plant.robot, HoldPressParams(), make_resolver("pinv"), plant.config.Ts)
    spike = Measurement(0.1, plant.robot.q_home, np.zeros(7), wrench=[0, 0, -80.0, 0, 0, 0])
    with pytest.raises(
        RunAborted, match=r"80\.0 N exceeds safety.max_force = 60\.0 N.*'max_force'"
    ):
        safety.check(spike)
    run_loop(plant, ctrl, 0.1, safety=safety)  # the same limit passes a run without contact
