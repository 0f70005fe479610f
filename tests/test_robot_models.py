"""Robots from URDF and MJCF models: any frame, Pinocchio vs the CasADi twin vs finite differences.

Parametrized over (robot, frame) as mink's ``test_jacobians.py``: the Panda and the UR5 of
example-robot-data (skipped when it is not installed), an MJCF arm written here (hinges about
aligned and unaligned axes, a slide joint, a site tip), a URDF with a prismatic joint, and a DH
arm's non-tool frames (whose twin is the placement product, not the DH product).
"""

from __future__ import annotations

import importlib.metadata
import math
import xml.etree.ElementTree as ET

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from stc.errors import MissingExtra, NonFiniteError, RobotModelError, ShapeError
from stc.robot import Robot
from stc.robots import example_robots, get_robot, model_robot_names

try:
    importlib.metadata.distribution("example-robot-data")
    HAS_ERD = True
except importlib.metadata.PackageNotFoundError:
    HAS_ERD = False
needs_erd = pytest.mark.skipif(
    not HAS_ERD, reason="example-robot-data is not installed (pip install 'stc[robots]')"
)

N_CONFIGS = 8
H = 1e-4  # five-point stencil: truncation ~H^4, round-off ~1e-16 / H
TOL = 1e-9

MJCF_ARM = """<mujoco model="mjcf_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" mass="1"/>
      <body name="link2" pos="0 0 0.3" quat="0.9238795 0.3826834 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-1.5 1.5" actuatorfrcrange="-20 20"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03" mass="1"/>
        <body name="link3" pos="0.25 0 0" euler="0.3 0.2 0.1">
          <joint name="j3" type="hinge" axis="0.6 0.8 0"/>
          <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
          <body name="slider" pos="0.2 0 0">
            <joint name="j4" type="slide" axis="1 0 0" range="0 0.1"/>
            <geom type="box" size="0.02 0.02 0.02" mass="0.2"/>
            <body name="wrist" pos="0.05 0 0" euler="0 0.4 0">
              <joint name="j5" type="hinge" axis="1 0 0" range="-3 3"/>
              <geom type="sphere" size="0.02" mass="0.1"/>
              <site name="tip" pos="0.05 0.01 0" euler="0.1 0 0.2"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

PRISMATIC_URDF = """<robot name="prismatic_arm">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="1.5"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="l1"/><child link="l2"/><origin xyz="0.1 0 0" rpy="0.2 0.3 0"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-0.1" upper="0.3" effort="200" velocity="0.25"/>
  </joint>
  <joint name="wrist" type="continuous">
    <parent link="l2"/><child link="l3"/><origin xyz="0 0 0.15" rpy="0 -0.5 0.1"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="l3"/><child link="tip"/><origin xyz="0.05 0 0.02"/>
  </joint>
</robot>
"""


def _urdf(name: str, joints: str) -> str:
    """A URDF whose links l0..ln are chained by ``joints`` (each parent l{i}, child l{i+1})."""
    count = joints.count("<joint ")
    links = "".join(f'<link name="l{i}"/>' for i in range(count + 1))
    return f'<robot name="{name}">{links}{joints}</robot>'


def _joint(i: int, kind: str, limit: str = "", axis: str = "0 0 1") -> str:
    return (
        f'<joint name="q{i}" type="{kind}"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.1"/><axis xyz="{axis}"/>{limit}</joint>'
    )


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    (d / "arm.xml").write_text(MJCF_ARM)
    (d / "prismatic.urdf").write_text(PRISMATIC_URDF)
    return d


def _tool(z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [0.01, 0.0, z]
    return T


BUILDERS = {
    "panda": lambda d: get_robot("panda", tool=_tool(0.1034)),
    "ur5": lambda d: get_robot("ur5"),
    "mjcf_arm": lambda d: Robot.from_mjcf(d / "arm.xml", tip="tip", tool=_tool(0.03)),
    "prismatic": lambda d: get_robot(str(d / "prismatic.urdf"), tip="tip"),
    "sawyer": lambda d: get_robot("sawyer", tool_length=0.032),
}
FRAMES = {
    "panda": ("tool", "flange", "panda_link4", "panda_hand_tcp", "panda_leftfinger"),
    "ur5": ("tool", "wrist_2_link", "shoulder_lift_joint", "base_link"),
    "mjcf_arm": ("tool", "tip", "link2", "j3", "slider"),
    "prismatic": ("tool", "l2", "slide"),
    "sawyer": ("flange", "right_j3"),
}
CASES = [
    pytest.param(
        name, frame, id=f"{name}-{frame}", marks=[needs_erd] if name in ("panda", "ur5") else []
    )
    for name, frames in FRAMES.items()
    for frame in frames
]


@pytest.fixture(scope="module")
def robots(model_dir):
    cache: dict[str, Robot] = {}

    def get(name: str) -> Robot:
        if name not in cache:
            cache[name] = BUILDERS[name](model_dir)
        return cache[name]

    return get


def _configs(robot: Robot) -> list[np.ndarray]:
    rng = np.random.default_rng(20261216 + robot.n)
    return [robot.random_configuration(rng, margin=0.05) for _ in range(N_CONFIGS)]


def _five_point(f, h: float = H):
    """d/ds f(s) at s = 0, fourth order."""
    return (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)


def _fd_jacobian(robot: Robot, q: np.ndarray, frame: str, local: bool) -> np.ndarray:
    T0 = robot.frame_pose(q, frame)
    R0 = T0[:3, :3]
    J = np.zeros((6, robot.n))
    for i in range(robot.n):
        e = np.eye(robot.n)[i]

        def twist(s, e=e):
            T = robot.frame_pose(q + s * e, frame)
            if local:  # body axes: R0^T dp, log(R0^T R)
                return np.r_[R0.T @ (T[:3, 3] - T0[:3, 3]), pin.log3(R0.T @ T[:3, :3])]
            return np.r_[T[:3, 3] - T0[:3, 3], pin.log3(T[:3, :3] @ R0.T)]

        J[:, i] = _five_point(twist)
    return J


def _err(a, b) -> float:
    return float(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)).max())


@pytest.mark.parametrize(("name", "frame"), CASES)
def test_pose_pinocchio_vs_casadi(robots, name, frame):
    robot = robots(name)
    sym = robot.symbolic(frame)
    for q in _configs(robot):
        T = robot.frame_pose(q, frame)
        assert _err(sym.fk(q), T) < TOL
        assert _err(sym.position(q).full().ravel(), robot.position(q, frame)) < TOL
        np.testing.assert_array_equal(T, robot.fk(q, frame))


@pytest.mark.parametrize(("name", "frame"), CASES)
def test_world_and_local_jacobians(robots, name, frame):
    robot = robots(name)
    sym = robot.symbolic(frame)
    for q in _configs(robot):
        Jw, Jl = robot.frame_jacobian(q, frame), robot.frame_jacobian(q, frame, "local")
        R = robot.frame_pose(q, frame)[:3, :3]
        Jw_sym = sym.jacobian(q).full()
        assert _err(Jw_sym, Jw) < TOL
        assert _err(np.kron(np.eye(2), R.T) @ Jw_sym, Jl) < TOL  # the twin's local Jacobian
        assert _err(_fd_jacobian(robot, q, frame, local=False), Jw) < TOL
        assert _err(_fd_jacobian(robot, q, frame, local=True), Jl) < TOL


@pytest.mark.parametrize(("name", "frame"), CASES)
def test_analytic_jacobian(robots, name, frame):
    robot = robots(name)
    sym = robot.symbolic(frame)
    checked = 0
    for q in _configs(robot):
        if abs(math.cos(robot.rpy(q, frame)[1])) < 0.2:  # near gimbal lock the rates blow up
            continue
        Ja = robot.analytic_jacobian(q, frame)
        assert _err(sym.analytic_jacobian(q), Ja) < TOL
        assert _err(sym.rpy(q).full().ravel(), robot.rpy(q, frame)) < TOL
        p0 = robot.pose(q, frame)
        fd = np.zeros_like(Ja)
        for i in range(robot.n):
            e = np.eye(robot.n)[i]

            def dpose(s, e=e, q=q, p0=p0):
                d = robot.pose(q + s * e, frame) - p0
                d[3:] = (d[3:] + np.pi) % (2 * np.pi) - np.pi  # angles wrap at +-pi
                return d

            fd[:, i] = _five_point(dpose)
        assert _err(fd, Ja) < TOL
        Jn, Ja2, pose = robot.frame_state(q, frame)
        np.testing.assert_array_equal(Ja2, Ja)
        np.testing.assert_array_equal(Jn, robot.frame_jacobian(q, frame, "local"))
        np.testing.assert_array_equal(pose, p0)
        checked += 1
    assert checked >= N_CONFIGS // 2


@pytest.mark.parametrize(("name", "frame"), CASES)
def test_jdot_qd(robots, name, frame):
    """Pinocchio's classical acceleration vs d/ds J(q + s qd) qd and CasADi's jtimes."""
    robot = robots(name)
    q_sx, qd_sx = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    v = ca.mtimes(robot.symbolic(frame).jacobian(q_sx), qd_sx)
    jdot_sym = ca.Function("jdot", [q_sx, qd_sx], [ca.jtimes(v, q_sx, qd_sx)])
    rng = np.random.default_rng(7)
    for q in _configs(robot):
        qd = rng.uniform(-1.0, 1.0, robot.n)
        a = robot.frame_jdot_qd(q, qd, frame)
        fd = _five_point(lambda s, q=q, qd=qd: robot.frame_jacobian(q + s * qd, frame) @ qd)
        assert _err(fd, a) < TOL
        assert _err(jdot_sym(q, qd).full().ravel(), a) < TOL
    assert _err(robot.frame_jdot_qd(q, np.zeros(robot.n), frame), np.zeros(6)) == 0.0


def test_mjcf_arm_matches_mujoco(robots, model_dir):
    """Pinocchio's reading of the MJCF file against MuJoCo's own kinematics."""
    robot = robots("mjcf_arm")
    m = mujoco.MjModel.from_xml_path(str(model_dir / "arm.xml"))
    d = mujoco.MjData(m)
    assert robot.joint_names == tuple(m.joint(i).name for i in range(m.njnt))
    for q in _configs(robot):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        T = robot.frame_pose(q, "tip")
        assert _err(T[:3, 3], d.site("tip").xpos) < 1e-12
        assert _err(T[:3, :3], d.site("tip").xmat.reshape(3, 3)) < 1e-9
        assert _err(robot.frame_pose(q, "link3")[:3, 3], d.body("link3").xpos) < 1e-12
        assert _err(robot.fk(q, "tool"), T @ _tool(0.03)) < 1e-12


def test_prismatic_and_continuous_joints(robots):
    robot = robots("prismatic")
    assert robot.joint_names == ("turn", "slide", "wrist") and robot.n == 3
    assert robot.model.nq == robot.model.nv == 3  # the continuous joint is one angle
    q = np.array([0.4, 0.1, -0.7])
    axis = robot.frame_pose(q, "slide")[:3, :3] @ np.array([0.6, 0.0, 0.8])
    J = robot.frame_jacobian(q, "tool")
    np.testing.assert_allclose(J[:, 1], np.r_[axis, 0, 0, 0], atol=1e-15)
    dq = np.array([0.0, 0.05, 0.0])
    np.testing.assert_allclose(robot.position(q + dq) - robot.position(q), 0.05 * axis, atol=1e-15)
    # continuous wrist: unlimited, 2 pi periodic, sampled in [-pi, pi]
    assert robot.lower[2] == -np.inf and robot.upper[2] == np.inf
    np.testing.assert_allclose(robot.fk(q + [0, 0, 2 * np.pi]), robot.fk(q), atol=1e-12)
    samples = np.array([robot.random_configuration(np.random.default_rng(k)) for k in range(50)])
    assert np.all(np.abs(samples[:, 2]) <= np.pi)


@needs_erd
def test_panda_limits_are_the_urdf_ones(robots):
    """Limits against the URDF read with ElementTree; the fingers are locked, off the chain."""
    robot = robots("panda")
    root = ET.parse(example_robots.urdf_path("panda")).getroot()
    limits = {j.get("name"): j.find("limit") for j in root.iter("joint")}
    for i, name in enumerate(robot.joint_names):
        lim = limits[name]
        assert robot.lower[i] == float(lim.get("lower"))
        assert robot.upper[i] == float(lim.get("upper"))
        assert robot.velocity[i] == float(lim.get("velocity"))
        assert robot.effort[i] == float(lim.get("effort"))
    assert robot.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert "panda_leftfinger" in robot.frames and robot.limit_notes == ()
    np.testing.assert_array_equal(robot.model.velocityLimit, robot.velocity)


def test_limits_absent_zero_infinite(tmp_path):
    joints = "".join(
        [
            _joint(0, "continuous"),  # no <limit>: unlimited, no velocity or effort limit
            _joint(1, "revolute", '<limit lower="-1" upper="1" effort="0" velocity="0"/>'),
            _joint(2, "continuous", '<limit effort="3" velocity="4"/>', axis="0 1 0"),
            _joint(3, "prismatic", '<limit lower="0" upper="0.2" effort="9" velocity="0.1"/>'),
        ]
    )
    path = tmp_path / "limits.urdf"
    path.write_text(_urdf("limits", joints))
    r = Robot.from_urdf(path, tip="l4")
    np.testing.assert_array_equal(r.lower, [-np.inf, -1, -np.inf, 0])
    np.testing.assert_array_equal(r.upper, [np.inf, 1, np.inf, 0.2])
    np.testing.assert_array_equal(r.velocity, [np.inf, np.inf, 4, 0.1])
    np.testing.assert_array_equal(r.effort, [np.inf, np.inf, 3, 9])
    assert r.limit_notes == (
        "q1: velocity limit 0 read as none (inf)",
        "q1: effort limit 0 read as none (inf)",
    )
    np.testing.assert_array_equal(r.q_home, [0, 0, 0, 0.1])  # mid-range, 0 where unlimited


def test_mjcf_limits(robots):
    r = robots("mjcf_arm")
    np.testing.assert_array_equal(r.lower, [-2, -1.5, -np.inf, 0, -3])
    np.testing.assert_array_equal(r.upper, [2, 1.5, np.inf, 0.1, 3])
    assert np.all(r.velocity == np.inf)  # MJCF has no velocity limits
    np.testing.assert_array_equal(r.effort, [np.inf, 20, np.inf, np.inf, np.inf])


@pytest.mark.parametrize(
    ("limit", "match"),
    [
        ('<limit lower="0" upper="0" effort="1" velocity="1"/>', r"'q1'.*empty.*reads as 0, 0"),
        ('<limit lower="1" upper="-1" effort="1" velocity="1"/>', r"'q1'.*inverted"),
        ('<limit lower="-1" upper="1" effort="1"/>', r"<limit> of joint 'q1' has no velocity"),
        ("", r"joint 'q1' \(revolute\) has no <limit>"),
    ],
)
def test_bad_limits_name_joint_and_file(tmp_path, limit, match):
    path = tmp_path / "bad.urdf"
    ok = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
    path.write_text(_urdf("bad", _joint(0, "revolute", ok) + _joint(1, "revolute", limit)))
    with pytest.raises(RobotModelError, match=match) as info:
        Robot.from_urdf(path, tip="l2")
    assert str(path) in str(info.value)


def test_errors_name_frame_and_file(robots, model_dir, tmp_path):
    r = robots("mjcf_arm")
    with pytest.raises(RobotModelError, match=r"unknown frame 'elbow'.*tool, flange.*link2"):
        r.frame_pose(r.q_home, "elbow")
    with pytest.raises(RobotModelError, match="unknown frame"):
        r.frame_jdot_qd(r.q_home, np.zeros(r.n), "elbow")
    with pytest.raises(RobotModelError, match="valid: world, local"):
        r.frame_jacobian(r.q_home, "tip", reference="tool")
    with pytest.raises(ShapeError):
        r.frame_jdot_qd(r.q_home, np.zeros(r.n + 1), "tip")
    with pytest.raises(NonFiniteError):
        r.frame_jacobian(np.full(r.n, np.nan), "tip")
    path = model_dir / "arm.xml"
    with pytest.raises(RobotModelError, match=rf"unknown tip frame 'hand' in '{path}'.*link3"):
        Robot.from_mjcf(path, tip="hand")
    with pytest.raises(RobotModelError, match="not found"):
        Robot.from_urdf(tmp_path / "missing.urdf", tip="x")
    (tmp_path / "junk.urdf").write_text("<robot")
    with pytest.raises(RobotModelError, match="junk.urdf.*not a valid URDF"):
        Robot.from_urdf(tmp_path / "junk.urdf", tip="x")
    with pytest.raises(RobotModelError, match="needs tip=FRAME"):
        get_robot(str(path))
    with pytest.raises(RobotModelError, match=r"sawyer, kr6, puma560, panda, ur3, ur5, ur10"):
        get_robot("arm")
    with pytest.raises(RobotModelError, match="base frame 'slider' is not on the chain"):
        Robot.from_mjcf(path, tip="link2", base="slider")
    for base in (np.eye(3), np.diag([1.0, 1.0, -1.0, 1.0])):  # not 4x4, a reflection
        with pytest.raises(RobotModelError, match="rigid 4x4 transform"):
            Robot.from_mjcf(path, tip="tip", base=base)


def test_base_transform_and_base_frame(model_dir):
    path = model_dir / "arm.xml"
    B = np.array([[0.0, -1, 0, 0.5], [1, 0, 0, -0.2], [0, 0, 1, 0.8], [0, 0, 0, 1]])
    plain, moved = Robot.from_mjcf(path, tip="tip"), Robot.from_mjcf(path, tip="tip", base=B)
    on_link2 = Robot.from_mjcf(path, tip="tip", base="link2")  # j1, j2 above it are locked
    assert on_link2.joint_names == ("j3", "j4", "j5")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = plain.random_configuration(rng)
        np.testing.assert_allclose(moved.fk(q), B @ plain.fk(q), atol=1e-12)
        q0 = np.r_[0.0, 0.0, q[2:]]
        rel = np.linalg.inv(plain.fk(q0, "link2")) @ plain.fk(q0)
        np.testing.assert_allclose(on_link2.fk(q[2:]), rel, atol=1e-12)
        sym = moved.symbolic()
        np.testing.assert_allclose(np.array(sym.fk(q)), moved.fk(q), atol=1e-12)


def test_missing_example_robot_data_is_a_missing_extra(monkeypatch, tmp_path):
    def absent(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", absent)
    monkeypatch.setattr(example_robots.sys, "prefix", str(tmp_path))
    with pytest.raises(MissingExtra, match=r"'panda'.*pip install 'stc\[robots\]'"):
        get_robot("panda")
    assert issubclass(MissingExtra, ImportError)


@needs_erd
@pytest.mark.parametrize("name", model_robot_names())
def test_example_robots_home(name):
    r = get_robot(name)
    assert r.n == (7 if name == "panda" else 6)
    assert np.all((r.lower <= r.q_home) & (r.q_home <= r.upper))
    assert abs(np.cos(r.rpy(r.q_home)[1])) > 0.1  # home is away from RPY gimbal lock
    T = r.fk(r.q_home)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-9)  # the tool points down
    np.testing.assert_array_equal(r.fk(r.q_home, "flange"), T)  # no tool: tool = flange
    Jn, J, p = r.tool_state(r.q_home)
    np.testing.assert_array_equal(Jn, r.jacobian(r.q_home, "tool"))
    np.testing.assert_array_equal(J, r.analytic_jacobian(r.q_home))
    np.testing.assert_array_equal(p, r.pose(r.q_home))


@needs_erd
def test_ur5_tip_and_frames(robots):
    r = robots("ur5")
    q = r.q_home
    np.testing.assert_array_equal(r.fk(q), r.frame_pose(q, "tool0"))
    assert r.frames[:2] == ("tool", "flange") and "wrist_3_link" in r.frames
    assert len(r.joint_origins(q)) == r.n + 1
