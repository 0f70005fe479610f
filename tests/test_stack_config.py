"""Stacks from a config (stc.stack_config, stc.trajectories, stc.robots.config): every bad key
named in full, trajectories with exact derivatives, the stack controller in closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from stc.config import build_dataclass, load_config
from stc.errors import ConfigError
from stc.robots import get_robot
from stc.robots.config import RobotConfig, robot_source
from stc.stack_config import build_stack
from stc.tasks import ForceTask, FrameTask, PostureTask
from stc.trajectories import PoseReference, trajectory_from_table

SAWYER = get_robot("sawyer", tool_length=0.032)


def stack_of(*levels):
    return {"level": [{"task": list(tasks)} for tasks in levels]}


FRAME = {"type": "FrameTask", "frame": "tool", "kp": 25.0, "kd": 10.0}
POSTURE = {"type": "PostureTask", "kp": 1.0, "kd": 2.0}
FORCE = {"type": "ForceTask", "rows": ["Fz"], "target": -10.0, "gains": {"W": [0.02]}}


def error(table) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        build_stack(table, SAWYER, 0.01)
    return info.value


def test_a_stack_builds_with_levels_in_order():
    cs = build_stack(stack_of([FORCE], [FRAME], [POSTURE]), SAWYER, 0.01)
    kinds = [type(t) for lv in cs.stack.levels for t in lv]
    assert kinds == [ForceTask, FrameTask, PostureTask]
    assert cs.stack["force"].rows.tolist() == [2]


@pytest.mark.parametrize(
    "table, key, listed",
    [
        (stack_of([FRAME], [{"type": "Frametask"}]), "stack.level[1].task[0].type", "PostureTask"),
        (stack_of([FRAME], [{**POSTURE, "kpp": 1}]), "stack.level[1].task[0].kpp", "'kp'"),
        (stack_of([{**FRAME, "frame": "hand"}]), "stack.level[0].task[0].frame", "right_j6"),
        (
            stack_of([{**POSTURE, "target": {"right_j9": 0.1}}]),
            "stack.level[0].task[0].target.right_j9",
            "right_j0",
        ),
        (stack_of([{**POSTURE, "target": "nope"}]), "stack.level[0].task[0].target", "home"),
        (stack_of([{**POSTURE, "kp": [1.0, 2.0]}]), "stack.level[0].task[0].kp", "right_j3"),
        (stack_of([{**FRAME, "kp": -1.0}]), "stack.level[0].task[0].kp", ">= 0"),
        (stack_of([{**FORCE, "gains": {"W": [1, 1]}}]), "stack.level[0].task[0].gains.W", "1"),
        (stack_of([{**FORCE, "gains": {"lw": 1}}]), "stack.level[0].task[0].gains.lw", "law"),
        (stack_of([{**FORCE, "rows": ["Fw"]}]), "stack.level[0].task[0].rows[0]", "Fz"),
        (stack_of([{"type": "FrameTask", "kp": 1, "kd": 1}]), "stack.level[0].task[0].frame", ""),
        (
            stack_of([{**FRAME, "target": {"kind": "spiral"}}]),
            "stack.level[0].task[0].target.kind",
            "circle",
        ),
        (
            stack_of([{**FRAME, "target": {"kind": "circle", "radiuss": 1}}]),
            "stack.level[0].task[0].target.radiuss",
            "radius",
        ),
        (
            stack_of([{**FRAME, "target": {"kind": "circle", "radius": -1}}]),
            "stack.level[0].task[0].target.radius",
            "> 0",
        ),
        (stack_of([POSTURE], [POSTURE]), "stack.level[1].task[0].name", "stack.level[0].task[0]"),
        ({"levels": []}, "stack", "level"),
        ({"level": [{"tasks": []}]}, "stack.level[0].tasks", "task"),
    ],
)
def test_bad_keys_are_named_in_full(table, key, listed):
    exc = error(table)
    assert exc.key == key
    assert listed in str(exc)


def test_posture_targets_by_joint_name_and_posture():
    cs = build_stack(stack_of([{**POSTURE, "target": {"right_j1": 0.5}}]), SAWYER, 0.01)
    expected = SAWYER.q_home.copy()
    expected[1] = 0.5
    np.testing.assert_array_equal(cs.stack["posture"].target, expected)
    cs = build_stack(stack_of([{**POSTURE, "target": "zero"}]), SAWYER, 0.01)
    np.testing.assert_array_equal(cs.stack["posture"].target, np.zeros(7))


@pytest.mark.parametrize(
    "table",
    [
        {"kind": "hold", "offset": [0.0, 0.01, -0.02]},
        {"kind": "line", "offset": [0.1, 0.0, -0.05], "start_s": 0.2, "duration_s": 1.5},
        {"kind": "circle", "radius": 0.05, "period": 3.0, "start_s": 0.3, "plane": "yz"},
        {"kind": "waypoints", "points": [[0.05, 0, 0], [0.05, 0.05, 0]], "times": [1.0, 2.0]},
    ],
)
def test_trajectory_velocity_and_acceleration_are_the_derivatives(table):
    T0 = SAWYER.frame_pose(SAWYER.q_home, "tool")
    ref = PoseReference(trajectory_from_table(table, "t"), T0)
    T, v, a = ref.pose(0.0)
    if table["kind"] == "hold":  # a step to the offset, held
        np.testing.assert_allclose(T[:3, 3], T0[:3, 3] + table["offset"], atol=1e-12)
    else:  # the moving kinds start at the start pose, at rest
        np.testing.assert_allclose(T, T0, atol=1e-12)
        assert not v.any() and not a.any()
    h = 1e-6
    for tau in (0.61, 1.37, 1.9, 2.4):
        p = lambda s: ref.pose(s)[0][:3, 3]  # noqa: E731
        vel = lambda s: ref.pose(s)[1][:3]  # noqa: E731
        np.testing.assert_allclose(
            ref.pose(tau)[1][:3], (p(tau + h) - p(tau - h)) / 2 / h, atol=1e-6
        )
        np.testing.assert_allclose(
            ref.pose(tau)[2][:3], (vel(tau + h) - vel(tau - h)) / 2 / h, atol=1e-5
        )


def test_line_and_circle_geometry():
    p0 = np.array([0.4, 0.1, 0.3])
    line = trajectory_from_table({"kind": "line", "to": [0.5, 0.1, 0.2], "duration_s": 2.0}, "t")
    line.start(p0)
    np.testing.assert_allclose(line.sample(5.0)[0], [0.5, 0.1, 0.2])
    circle = trajectory_from_table({"kind": "circle", "radius": 0.05, "period": 4.0}, "t")
    circle.start(p0)
    for tau in np.linspace(0, 4, 9):
        p = circle.sample(tau)[0]
        assert np.linalg.norm(p - circle.c) == pytest.approx(0.05)
        assert p[2] == pytest.approx(p0[2])
    np.testing.assert_allclose(circle.sample(2.0)[0], p0 + [-0.1, 0, 0], atol=1e-12)


def test_robot_config_sources():
    with pytest.raises(ConfigError, match="exactly one"):
        build_dataclass(RobotConfig, {"name": "sawyer", "urdf": "a.urdf"}, "robot")
    with pytest.raises(ConfigError) as info:
        build_dataclass(RobotConfig, {"urdf": "a.urdf"}, "robot")
    assert info.value.key == "robot.tip"
    with pytest.raises(ConfigError) as info:
        build_dataclass(RobotConfig, {"nme": "sawyer"}, "robot")
    assert info.value.key == "robot.nme"
    cfg = build_dataclass(RobotConfig, {"package": "example-robot-data:ur5"}, "robot")
    assert robot_source(cfg) == ("ur5", {})
    with pytest.raises(ConfigError, match="example-robot-data:panda"):
        robot_source(build_dataclass(RobotConfig, {"package": "example-robot-data:ur7"}, "robot"))
    with pytest.raises(ConfigError) as info:
        load_config({"robot": {"name": "sawyer", "mjcf": "x.xml"}})
    assert info.value.key == "robot"


def test_stack_table_needs_the_stack_controller():
    from stc.app.build import preflight

    cfg = load_config(
        {"scenario": {"name": "empty", "controller": "hold_press"}, "stack": stack_of([POSTURE])}
    )
    with pytest.raises(ConfigError) as info:
        preflight(cfg)
    assert info.value.key == "stack"


def test_stack_controller_tracks_a_circle_and_replays(tmp_path):
    from stc.app.experiment import run_experiment

    circle = {"kind": "circle", "radius": 0.03, "period": 2.0, "start_s": 0.2}
    cfg = load_config(
        {
            "scenario": {"name": "empty", "controller": "stack", "duration_s": 1.0},
            "robot": {"name": "sawyer", "options": {"tool_length": 0.032}},
            "plant": {"Ts": 0.01, "timestep": 0.001},
            "compare": {"closed_loop": [], "replay": ["daqp", "quadprog"]},
            "stack": stack_of(
                [{"type": "JointLimitTask", "margin": 0.2, "gain": 2.0}],
                [{**FRAME, "target": circle}],
                [POSTURE],
            ),
        }
    )
    m = run_experiment(cfg, tmp_path)
    assert m["ticks"] == 100 and m["unsolved_ticks"] == 0
    assert m["tracking_rmse_m"] < 0.01  # 3 cm circle, 2 s a turn, started from rest
    assert m["replay_max_rel"] < 1e-9
    assert "path_xy.png" in (tmp_path / "manifest.json").read_text()


def test_overrides_reach_into_arrays_of_tables():
    data = {"scenario": {"controller": "stack"}, "stack": stack_of([FRAME], [POSTURE])}
    cfg = load_config(data, ["stack.level[1].task[0].kp=4.0", "stack.level[0].task[0].kd=3"])
    assert cfg.stack["level"][1]["task"][0]["kp"] == 4.0
    assert cfg.stack["level"][0]["task"][0]["kd"] == 3
    with pytest.raises(ConfigError, match="has 2 entries") as info:
        load_config(data, ["stack.level[2].task[0].kp=1"])
    assert info.value.key == "stack.level[2].task[0].kp"


def test_docs_page_lists_every_task_with_its_parameters():
    import re
    from pathlib import Path

    from stc.stack_config import TASK_TYPES, _parameters
    from stc.trajectories import KINDS

    text = (Path(__file__).resolve().parents[1] / "docs" / "stack-config.md").read_text()
    for name, cls in TASK_TYPES.items():
        row = re.search(rf"^\| `{name}` \| (.*?) \|", text, flags=re.M)
        assert row, f"docs/stack-config.md has no row for {name}"
        documented = set(re.findall(r"`(\w+)`", row.group(1)))
        assert documented == set(_parameters(cls)), name
    for kind, cls in KINDS.items():
        row = re.search(rf"^\| `{kind}`( \(default\))? \| (.*?) \|", text, flags=re.M)
        assert row, f"docs/stack-config.md has no row for the trajectory {kind}"
        documented = set(re.findall(r"`(\w+)`", row.group(2)))
        assert documented == {f for f in cls.__dataclass_fields__ if f != "kind"}, kind


@pytest.mark.parametrize(
    "table, key, listed",
    [
        ({"name": "sawyr"}, "robot.name", "puma560"),
        ({"name": "sawyer", "options": {"tool_lenght": 0.1}}, "robot.options", "tool_lenght"),
        ({"urdf": "/no/such.urdf", "tip": "a"}, "robot.urdf", "no such file"),
        ({"urdf": "arm.xml", "tip": "a"}, "robot.urdf", ".urdf"),
        ({"package": "no-such-dist:x.urdf", "tip": "a"}, "robot.package", "not installed"),
    ],
)
def test_bad_robot_tables_are_named(table, key, listed):
    from stc.robots.config import build_robot

    with pytest.raises(ConfigError) as info:
        build_robot(build_dataclass(RobotConfig, table, "robot"))
    assert info.value.key == key and listed in str(info.value)


def test_a_package_file_with_its_tip():
    from stc.errors import MissingExtra
    from stc.robots.config import build_robot
    from stc.robots.example_robots import urdf_path

    try:
        urdf_path("ur5")
    except MissingExtra:
        pytest.skip("example-robot-data missing")
    spec = {"package": "example-robot-data:ur_description/urdf/ur5_robot.urdf", "tip": "tool0"}
    robot = build_robot(build_dataclass(RobotConfig, spec, "robot"))
    assert robot.n == 6
    with pytest.raises(ConfigError) as info:
        build_robot(build_dataclass(RobotConfig, {**spec, "tip": "tool9"}, "robot"))
    assert info.value.key == "robot.tip" and "tool0" in str(info.value)


def test_a_velocity_form_stack_commands_the_joint_velocity():
    """Every task in velocity form (003's kinematic control): the answer x is qd, sent as the
    velocity command, or integrated once with command = "position"; a FrameTask 'rpy' is refused."""
    from solvers import make_resolver
    from stc.controllers.stack import StackController, StackParams
    from stc.measurement import Measurement
    from stc.robots import get_robot

    robot = get_robot("sawyer")
    stack = {
        "level": [
            {"task": [{"type": "JointLimitTask", "margin": 0.1, "form": "velocity"}]},
            {"task": [{"type": "FrameTask", "frame": "tool", "kp": 2.0, "form": "velocity",
                       "target": {"kind": "line", "offset": [0.05, 0.0, 0.0], "duration_s": 1.0}}]},
            {"task": [{"type": "PostureTask", "kp": 1.0, "kd": 0.0}]},
        ]
    }  # fmt: skip
    with pytest.raises(Exception, match="form"):  # the posture is in acceleration form
        StackController(robot, StackParams(), make_resolver("pinv"), 0.01, stack=stack)
    stack["level"].pop()
    m = Measurement(0.0, robot.q_home.copy(), np.zeros(robot.n))
    for command in ("velocity", "position"):
        c = StackController(robot, StackParams(command=command), make_resolver("pinv"), 0.01, stack)
        c.reset(m)
        m1 = Measurement(0.3, robot.q_home.copy(), np.zeros(robot.n))
        cmd = c.step(m1)
        frame = c.stack["tool"]
        qd = make_resolver("pinv").solve(c.stack.hierarchy(robot, m1)).x
        assert cmd.mode == command and np.abs(qd).max() > 0
        if command == "velocity":
            np.testing.assert_array_equal(cmd.value, qd)
        else:
            np.testing.assert_allclose(cmd.value, robot.q_home + 0.01 * qd, rtol=0, atol=1e-15)
        J = robot.frame_jacobian(m1.q, "tool", "world")
        np.testing.assert_allclose(J @ qd, frame.compute(robot, m1).b, atol=1e-9)
    bad = {"level": [{"task": [{"type": "FrameTask", "frame": "tool", "kp": 1.0, "kd": 1.0,
                                "orientation": "rpy"}]}]}  # fmt: skip
    with pytest.raises(ConfigError, match="orientation"):
        StackController(robot, StackParams(), make_resolver("pinv"), 0.01, stack=bad)


def test_discrete_switching_takes_the_plants_period():
    limits = {"type": "JointLimitTask", "margin": 0.2, "gain": 1.0, "switching": "discrete"}
    cs = build_stack(stack_of([limits], [FRAME], [POSTURE]), SAWYER, 0.004)
    task = cs.stack.levels[0][0]
    assert task.switching == "discrete" and task.Ts == 0.004
    # Ts is the plant's, not a key of the table
    table = stack_of([{**limits, "Ts": 0.01}], [FRAME])
    assert error(table).key == "stack.level[0].task[0].Ts"
