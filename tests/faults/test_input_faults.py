"""Faults 1-7: bad input and config are typed errors that name the field, never silently fixed."""

import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.scenes.base import EmptyScene
from solvers import make_resolver
from solvers.qp import BACKENDS, make_backend
from stc.config import load_config
from stc.errors import (
    ConfigError,
    NonFiniteError,
    RobotModelError,
    ShapeError,
    SolverNotFound,
)
from stc.gains import GainParams
from stc.hierarchy import Task
from stc.measurement import Command, Measurement
from stc.papers.p000_polishing.controller import SurfaceTreatmentParams
from stc.robot import DHRow, Robot
from stc.robots import get_robot


def test_01_non_finite_input_names_field_and_index():
    A = np.ones((3, 7))
    A[2, 5] = np.inf
    with pytest.raises(
        NonFiniteError, match=r"task 'force'\.A: non-finite value inf at index \(2, 5\)"
    ):
        Task(A, np.zeros(3), "force")
    with pytest.raises(NonFiniteError, match=r"measurement\.wrench.*\(4,\)"):
        Measurement(0.0, np.zeros(7), np.zeros(7), wrench=[0, 0, -15, 0, np.nan, 0])
    with pytest.raises(NonFiniteError, match=r"command\.value.*\(1,\)"):
        Command("velocity", [0.0, np.nan])
    # scalar parameters (a gain, a reference radius) are config values: named by their key
    with pytest.raises(ConfigError, match="gains.u_plus"):
        GainParams(u_plus=float("nan"))
    with pytest.raises(ConfigError, match="controller.radius"):
        SurfaceTreatmentParams(radius=float("nan"))


def test_02_wrong_shapes_give_expected_and_actual():
    with pytest.raises(ShapeError, match=r"expected shape \(2\), got \(3,\)"):
        Task(np.ones((2, 7)), np.ones(3), "track")
    with pytest.raises(ShapeError, match=r"measurement\.qd: expected shape \(7\), got \(6,\)"):
        Measurement(0.0, np.zeros(7), np.zeros(6))
    plant = Plant(EmptyScene("kr6"))
    with pytest.raises(Exception, match=r"expected shape \(6,\), got \(7,\)"):
        plant.apply(Command("velocity", np.zeros(7)))


def test_03_inverted_or_non_positive_limits_are_errors_never_swapped():
    dh = [DHRow(0, 0.1, 0, 0)] * 2
    with pytest.raises(
        RobotModelError, match=r"limits of joint2 are inverted.*lower=1\.0.*upper=-1\.0"
    ):
        Robot("r", dh, [-1, 1.0], [1, -1.0], [1, 1], [0, 0])
    with pytest.raises(RobotModelError, match="velocity limit of joint1 must be > 0"):
        Robot("r", dh, [-1, -1], [1, 1], [0, 1], [0, 0])
    with pytest.raises(ConfigError, match="plant.Ts"):
        PlantConfig(Ts=0.0).validate()
    with pytest.raises(ConfigError, match="gains.mu"):
        GainParams(mu=-0.02)


def test_04_unknown_keys_and_wrong_types_name_the_key():
    with pytest.raises(ConfigError, match="'resolver.metod'.*unknown key"):
        load_config({"resolver": {"metod": "pinv"}})
    with pytest.raises(ConfigError, match="'resolver.rtol'.*must be a number"):
        load_config({"resolver": {"rtol": "1e-2"}})


def test_05_unknown_or_missing_backend_lists_what_is_available(monkeypatch):
    with pytest.raises(SolverNotFound, match="available here: .*daqp"):
        make_resolver("cascade", backend="cplex")
    import solvers.qp as qp

    monkeypatch.setattr(qp, "_probe", lambda name: None)  # as on a machine without the package
    with pytest.raises(SolverNotFound, match=r"not installed here \(pip install piqp\)"):
        make_backend("piqp")
    assert all(entry.pip for entry in BACKENDS.values())


def test_06_unknown_robot_and_frame_list_valid_names():
    with pytest.raises(RobotModelError, match="valid robots: sawyer, kr6, puma560"):
        get_robot("ur42")  # "ur5" is a robot since example-robot-data models (issue #16)
    robot = get_robot("kr6")
    with pytest.raises(RobotModelError, match="tool.*flange"):
        robot.fk(robot.q_home, frame="elbow")


def test_07_start_outside_joint_limits_names_joint_value_and_bounds():
    plant = Plant(EmptyScene("puma560"))
    q = plant.robot.q_home.copy()
    q[4] = 3.0
    with pytest.raises(ConfigError, match=r"plant\.q0.*joint5 = 3\.0 is outside \[-1\.745"):
        plant.reset(q)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_extra_is_named_though_extras_are_checked_at_once(bad):
    extras = {"a": np.zeros(3), "b": np.zeros((2, 2)), "c": np.array([1.0, bad, 0.0])}
    with pytest.raises(NonFiniteError, match=r"measurement\.extras\['c'\].*index \(1,\)"):
        Measurement(t=0.0, q=np.zeros(2), qd=np.zeros(2), extras=extras)
    ok = Measurement(t=0.0, q=np.zeros(2), qd=np.zeros(2), extras={"a": [1, 2], "b": np.ones(2)})
    assert ok.extras["a"].dtype == np.float64  # the slow path still converts a list
