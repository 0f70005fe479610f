"""The plant for a robot without a DH table: URDF / MJCF arms through their Pinocchio model.

The Panda and the UR5 of example-robot-data (skipped when it is not installed), and two small
arms written here: a URDF with massless links, a prismatic joint on an unaligned axis and a
continuous joint; an MJCF arm with unaligned hinges. Checked: MuJoCo's sites against
Pinocchio's frames, the servo at home under gravity, a press on the ``surface`` scene read by
the F/T sensor, the mass/inertia floor, and the errors for bad input.
"""

from __future__ import annotations

import importlib.metadata

import mujoco
import numpy as np
import pytest

from sim.model import MIN_LINK_MASS, arm_spec
from sim.model_mjcf import mjcf_arm_spec
from sim.model_pinocchio import MIN_LINK_INERTIA
from sim.plant import Plant, PlantConfig
from sim.scenes import make_scene
from sim.scenes.base import EmptyScene
from sim.scenes.surface import SurfaceConfig, SurfaceScene
from stc.errors import ConfigError, InputTypeError, RobotModelError
from stc.measurement import Command
from stc.robot import Robot
from stc.robots import get_robot

try:
    importlib.metadata.distribution("example-robot-data")
    HAS_ERD = True
except importlib.metadata.PackageNotFoundError:
    HAS_ERD = False
needs_erd = pytest.mark.skipif(
    not HAS_ERD, reason="example-robot-data is not installed (pip install 'stc[robots]')"
)
ERD = [pytest.param(n, marks=needs_erd) for n in ("panda", "ur5")]

# every link massless (no <inertial>), a prismatic joint on an unaligned axis, a continuous joint
MASSLESS_URDF = """<robot name="massless_arm">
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

MJCF_ARM = """<mujoco model="mjcf_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" mass="1"/>
      <body name="link2" pos="0 0 0.3" quat="0.9238795 0.3826834 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03" mass="1"/>
        <body name="link3" pos="0.25 0 0" euler="0.3 0.2 0.1">
          <joint name="j3" type="hinge" axis="0.6 0.8 0"/>
          <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02" mass="0.5"/>
          <site name="tip" pos="0.05 0.01 0" euler="0.1 0 0.2"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _tool(z: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = z
    return T


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    (d / "massless.urdf").write_text(MASSLESS_URDF)
    (d / "arm.xml").write_text(MJCF_ARM)
    return d


def _robot(name: str, model_dir) -> Robot:
    if name == "massless":
        return get_robot(str(model_dir / "massless.urdf"), tip="tip", tool=_tool(0.03))
    if name == "mjcf":
        return get_robot(str(model_dir / "arm.xml"), tip="tip", tool=_tool(0.02))
    return get_robot(name, tool=_tool(0.05))


def _site(model, name):
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)


@pytest.mark.parametrize("name", [*ERD, "massless", "mjcf"])
def test_sites_are_pinocchio_frames_at_random_configurations(name, model_dir):
    robot = _robot(name, model_dir)
    model = arm_spec(robot).compile()
    data = mujoco.MjData(model)
    tip, ft = _site(model, "tip"), _site(model, "ft")
    rng = np.random.default_rng(17)
    worst = 0.0
    for _ in range(200):
        q = robot.random_configuration(rng)
        data.qpos[: robot.n] = q
        mujoco.mj_kinematics(model, data)
        for site, frame in ((tip, "tool"), (ft, "flange")):
            T = robot.frame_pose(q, frame)
            worst = max(
                worst,
                np.abs(data.site_xpos[site] - T[:3, 3]).max(),
                np.abs(data.site_xmat[site].reshape(3, 3) - T[:3, :3]).max(),
            )
    assert worst < 1e-9, worst


@pytest.mark.parametrize("name", ERD)
def test_link_inertias_are_the_models(name, model_dir):
    """Mass matrix and gravity torques of MuJoCo's arm equal Pinocchio's (tool excluded)."""
    import pinocchio as pin

    robot = _robot(name, model_dir)
    arm = arm_spec(robot)
    assert arm.notes == []  # no floor on these arms
    model = arm.compile()
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "tool")
    model.body_mass[tool], model.body_inertia[tool] = 0.0, 0.0
    model.dof_armature[:] = robot.model.armature
    data = mujoco.MjData(model)
    q = robot.random_configuration(np.random.default_rng(3))
    data.qpos[: robot.n] = q
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    pdata = robot.model.createData()
    assert np.abs(M - pin.crba(robot.model, pdata, q)).max() < 1e-9
    g = pin.computeGeneralizedGravity(robot.model, pdata, q)
    assert np.abs(data.qfrc_bias - g).max() < 1e-9


@pytest.mark.parametrize("name", [*ERD, "massless"])
def test_servo_holds_home_under_gravity(name, model_dir):
    robot = _robot(name, model_dir)
    plant = Plant(EmptyScene(robot))
    assert plant.robot is robot
    assert np.abs(plant.data.qfrc_bias).max() > 0.1  # gravity loads the joints (N m or N)
    for _ in range(50):  # 1 s
        plant.apply(Command("position", robot.q_home))
        plant.step()
    sample = plant.read()
    # measured: 0.0 (computed torque with MuJoCo's own bias cancels gravity exactly at rest)
    assert np.abs(sample.q - robot.q_home).max() < 1e-9
    assert sample.wrench is not None and np.abs(sample.wrench).max() < 1e-9


def _press(plant: Plant, speed: float, periods: int, hold: int):
    """Move the tip along its own axis (into the plate) at ``speed``, then hold (an arm of
    fewer than 6 joints: the tip position only)."""
    robot, Ts = plant.robot, plant.config.Ts
    rows = 6 if robot.n >= 6 else 3
    q = plant.read().q
    for k in range(periods + hold):
        v = np.zeros(rows)
        v[2] = speed if k < periods else 0.0
        qd = np.linalg.pinv(robot.jacobian(q, "tool")[:rows]) @ v
        q = q + Ts * qd
        plant.apply(Command("position", q, qd_ff=qd))
        plant.step()
    return plant.read()


@pytest.mark.parametrize("name", ERD)
def test_press_on_surface_reads_the_plate_force(name, model_dir):
    robot = _robot(name, model_dir)
    scene = SurfaceScene(SurfaceConfig(gap=0.005), robot=robot)
    plant = Plant(scene, PlantConfig(ft_filter_hz=0.0))
    first = plant.read()
    assert first.extras["contact"][0] == 0.0
    assert first.extras["tip_on_plate"] == pytest.approx([0, 0, 0.005], abs=1e-12)
    sample = _press(plant, speed=0.02, periods=20, hold=25)  # 8 mm: ~3 mm into the plate
    e = sample.extras
    k, x, fn = e["plate_stiffness"][0], e["plate_deflection"][0], e["normal_force"][0]
    assert e["contact"][0] == 1.0 and x > 0.002
    assert fn == pytest.approx(k * x, rel=1e-6)  # the plate at rest: contact force = spring
    true = plant.contact_wrench_true()
    assert sample.wrench is not None
    assert np.abs(sample.wrench - true).max() < 1e-6 * fn  # the F/T sensor, tared
    # the plate pushes the tool back along its own axis (-z of the tool frame), by fn
    assert sample.wrench[2] == pytest.approx(-fn, rel=1e-3)
    R = plant.data.site_xmat[plant._ft_site].reshape(3, 3)
    assert R @ sample.wrench[:3] @ e["plate_normal"] == pytest.approx(fn, rel=1e-9)


@pytest.mark.parametrize("name", ["sawyer", "kr6"])
def test_surface_scene_under_a_dh_arm_by_name(name):
    plant = Plant(SurfaceScene(SurfaceConfig(robot=name)), PlantConfig(ft_filter_hz=0.0))
    assert plant.read().extras["tip_on_plate"] == pytest.approx([0, 0, 0.005], abs=1e-12)
    sample = _press(plant, speed=0.02, periods=20, hold=25)
    fn = sample.extras["normal_force"][0]
    assert fn > 5.0 and sample.wrench is not None
    assert sample.wrench[2] == pytest.approx(-fn, rel=1e-3)


@needs_erd
def test_panda_fingers_are_welded_into_its_last_link():
    """The locked fingers and the hand weigh on joint 7: the arm's mass is the URDF's."""
    import xml.etree.ElementTree as ET

    from stc.robots import example_robots

    robot = get_robot("panda")
    model = arm_spec(robot).compile()
    root = ET.parse(example_robots.urdf_path("panda")).getroot()
    masses = {}
    for link in root.iter("link"):
        mass = link.find("inertial/mass")
        if mass is not None:
            masses[link.get("name")] = float(mass.get("value", "nan"))
    moving = sum(m for name, m in masses.items() if name != "panda_link0")  # link0: the base
    links = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"link{i}") for i in range(1, 8)]
    assert model.nv == 7 and sum(model.body_mass[b] for b in links) == pytest.approx(moving, 1e-12)
    assert {"panda_leftfinger", "panda_rightfinger"} <= set(masses)


@needs_erd
def test_surface_scene_by_name_and_config():
    scene = make_scene("surface", {"robot": "ur5", "stiffness": 8000.0})
    assert scene.robot == "ur5"
    plant = Plant(scene)
    assert plant.robot.name == "ur5"
    assert plant.read().extras["plate_stiffness"][0] == 8000.0
    assert Plant(EmptyScene("panda")).robot.n == 7


def test_massless_links_compile_thanks_to_the_floor(model_dir):
    robot = _robot("massless", model_dir)
    arm = arm_spec(robot)
    assert [note.split(":")[0] for note in arm.notes] == ["turn", "slide", "wrist"]
    model = arm.compile()
    for i in range(1, 4):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"link{i}")
        assert model.body_mass[body] == MIN_LINK_MASS
        assert np.all(model.body_inertia[body] == MIN_LINK_INERTIA)
    # without the floor MuJoCo refuses exactly this: a moving body without mass
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="bare", mass=0.0, explicitinertial=True)
    body.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE)
    with pytest.raises(ValueError, match="mjMINVAL"):
        spec.compile()


def test_non_physical_inertia_is_a_typed_error(tmp_path):
    urdf = MASSLESS_URDF.replace(
        '<link name="l1"/>',
        '<link name="l1"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial></link>',
    )
    path = tmp_path / "bad_inertia.urdf"
    path.write_text(urdf)
    robot = Robot.from_urdf(path, tip="tip")
    with pytest.raises(RobotModelError, match=r"turn.*not physical.*triangle"):
        arm_spec(robot)


def test_bad_robots_are_typed_errors(model_dir):
    with pytest.raises(InputTypeError, match="scene.robot.*int"):
        EmptyScene(42)  # type: ignore[arg-type]
    with pytest.raises(InputTypeError, match="scene.robot"):
        SurfaceScene(robot=3.0)  # type: ignore[arg-type]
    with pytest.raises(RobotModelError, match="unknown robot 'nope'; valid robots: sawyer"):
        Plant(EmptyScene("nope"))
    with pytest.raises(RobotModelError, match="needs tip="):
        Plant(EmptyScene(str(model_dir / "massless.urdf")))
    robot = _robot("massless", model_dir)
    with pytest.raises(ConfigError, match="plant.robot_options.*'tool_length'"):
        Plant(EmptyScene(robot), robot_options={"tool_length": 0.1})
    scene = make_scene("surface", {"robot": str(model_dir / "massless.urdf"), "tip": "tip"})
    assert Plant(scene).robot.joint_names == ("turn", "slide", "wrist")
    with pytest.raises(ConfigError, match="scene.tip"):
        SurfaceConfig(tip=3)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="scene.gap"):
        SurfaceConfig(gap=0.0)
    with pytest.raises(ConfigError, match="scene.size"):
        SurfaceConfig(size=(0.3, 0.3))


# an arm with a finger off the chain, the file's own actuators, sensor, keyframe and gravcomp
GRIPPER_MJCF = """<mujoco model="gripper_arm">
  <compiler angle="radian"/>
  <option timestep="0.005"/>
  <worldbody>
    <body name="link1" pos="0 0 0.1" gravcomp="1">
      <joint name="j1" type="hinge" axis="0 0 1" range="-2 2" damping="0.5"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03" mass="1"/>
      <body name="link2" pos="0 0 0.3" quat="0.9238795 0.3826834 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.03" mass="1"/>
        <body name="hand" pos="0.25 0 0" euler="0.3 0.2 0.1">
          <joint name="j3" type="hinge" axis="0.6 0.8 0" range="-3 3"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.02" mass="0.5"/>
          <site name="tip" pos="0.12 0.01 0" euler="0.1 0 0.2"/>
          <body name="finger" pos="0.1 0 0">
            <joint name="finger" type="slide" axis="0 1 0" range="0 0.04"/>
            <geom name="finger" type="box" size="0.01 0.01 0.02" mass="0.05"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="a1" joint="j1" kp="100"/>
    <position name="fa" joint="finger" kp="10"/>
  </actuator>
  <sensor><jointpos joint="j1"/></sensor>
  <keyframe><key name="home" qpos="0 0 0 0"/></keyframe>
</mujoco>
"""


@pytest.fixture
def gripper_robot(tmp_path):
    path = tmp_path / "gripper.xml"
    path.write_text(GRIPPER_MJCF)
    base = np.eye(4)
    base[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    base[:3, 3] = [0.1, -0.2, 0.3]
    q_home = np.array([0.3, 0.5, -0.4])
    return get_robot(str(path), tip="tip", tool=_tool(0.02), base=base, q_home=q_home)


def test_mjcf_option_uses_the_file_with_stc_tool(gripper_robot):
    robot = gripper_robot
    arm = mjcf_arm_spec(robot)
    assert (arm.tip_site, arm.ft_site, arm.tool_body) == ("stc_tip", "stc_ft", "stc_tool")
    assert any("['finger']" in n for n in arm.notes) and any("gravcomp" in n for n in arm.notes)
    model = arm.compile()
    assert model.nv == 3 and model.nu == 3 and model.opt.timestep == 1e-3
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "finger") >= 0  # welded, kept
    assert model.dof_damping[0] == 0.5 and model.nkey == 0 and model.body_gravcomp.max() == 0
    data = mujoco.MjData(model)
    tip = _site(model, arm.tip_site)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = robot.random_configuration(rng)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        T = robot.frame_pose(q, "tool")
        assert np.abs(data.site_xpos[tip] - T[:3, 3]).max() < 1e-9
        assert np.abs(data.site_xmat[tip].reshape(3, 3) - T[:3, :3]).max() < 1e-9


def test_mjcf_option_on_the_plant_holds_and_presses(gripper_robot):
    robot = gripper_robot
    plant = Plant(EmptyScene(robot), PlantConfig(arm="mjcf"))
    for _ in range(50):
        plant.apply(Command("position", robot.q_home))
        plant.step()
    assert np.abs(plant.read().q - robot.q_home).max() < 1e-9
    scene = SurfaceScene(SurfaceConfig(gap=0.005, stiffness=2000.0, damping=60.0), robot=robot)
    plant = Plant(scene, PlantConfig(arm="mjcf", ft_filter_hz=0.0))
    sample = _press(plant, speed=0.02, periods=20, hold=25)
    fn = sample.extras["normal_force"][0]
    assert sample.extras["contact"][0] == 1.0 and fn > 2.0
    assert sample.wrench is not None and sample.wrench[2] == pytest.approx(-fn, rel=1e-3)


def test_mjcf_option_errors(model_dir):
    with pytest.raises(ConfigError, match="plant.arm"):
        PlantConfig(arm="urdf").validate()
    with pytest.raises(RobotModelError, match="needs a robot read from an MJCF file"):
        mjcf_arm_spec(_robot("massless", model_dir))
