"""The user's own MJCF file as the plant's arm (``PlantConfig.arm = "mjcf"``).

For a robot read with ``Robot.from_mjcf`` (or ``get_robot("arm.xml", tip=...)``): the bodies,
geoms (meshes, collisions), inertias, joint ranges, armature and damping are the file's, as
MuJoCo itself reads them, instead of being rebuilt from the Pinocchio model
(``sim.model_pinocchio``). What stc changes, each change listed in ``ArmSpec.notes``:

- the simulation options the plant relies on (``sim.arm.plant_options``: timestep, implicitfast,
  elliptic cone, no silent reset) replace the file's;
- joints off the robot's chain are deleted (welded where the file puts them at ``qpos = 0``),
  as Pinocchio locks them at their neutral value;
- the file's actuators, sensors and keyframes are removed (the plant drives one torque motor per
  chain joint and reads its own F/T sensor), and so are its tendons and equality constraints
  (couplings the ``Robot`` does not model, which would make the two arms differ); body
  ``gravcomp`` is set to 0 (the plant's servo compensates gravity itself; twice otherwise);
- a non-identity ``robot.base`` puts the file's top-level bodies in a frame at that pose;
- stc **always adds its tool body** (``sim.arm.add_tool``) at the robot's ``"flange"`` frame,
  inside the body of the last chain joint: the F/T site must sit between the flange and the
  tool, whose mass is tared. The file's own end effector stays part of the last link. Where
  the file already uses the names ``tool``, ``ft`` or ``tip``, stc's get the prefix ``stc_``
  (``ArmSpec`` carries the names the plant and the scenes use).

The result is checked: the arm's joints must be the model's first degrees of freedom, in the
robot's order, and MuJoCo's ``tip`` and ``ft`` sites must equal Pinocchio's ``tool`` and
``flange`` frames to ``KINEMATICS_TOL`` at random configurations; otherwise ``RobotModelError``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.arm import ArmSpec, ToolGeometry, add_tool, plant_options, pose
from stc.errors import RobotModelError
from stc.robot import Robot

#: largest difference (m, and rotation-matrix entries) between MuJoCo's sites and Pinocchio's
#: frames accepted for a user's file; both read the same numbers, so anything above is a
#: disagreement of the two parsers, not round-off
KINEMATICS_TOL = 1e-9


def mjcf_arm_spec(
    robot: Robot, tool: ToolGeometry | None = None, timestep: float = 1e-3
) -> ArmSpec:
    """The robot's MJCF file with stc's options, motors and tool (the module docstring)."""
    source = robot.source
    if source is None or not source.lower().endswith(".xml"):
        raise RobotModelError(
            f"robot {robot.name!r}: plant.arm = 'mjcf' needs a robot read from an MJCF file "
            f"(Robot.from_mjcf), got source {source!r}; use plant.arm = 'build'"
        )
    try:
        spec = mujoco.MjSpec.from_file(source)
    except ValueError as exc:
        raise RobotModelError(
            f"robot {robot.name!r}: MuJoCo cannot read {source!r}: {exc}"
        ) from exc
    plant_options(spec, timestep)
    taken = {e.name for e in (*spec.bodies, *spec.sites, *spec.geoms)}
    prefix = "stc_" if taken & {"tool", "ft", "tip"} else ""
    arm = ArmSpec(
        spec,
        robot,
        tool or ToolGeometry(),
        tool_body=f"{prefix}tool",
        tip_geom=f"{prefix}tip",
        ft_site=f"{prefix}ft",
        tip_site=f"{prefix}tip",
    )
    chain = set(robot.joint_names)
    missing = sorted(chain - {j.name for j in spec.joints})
    if missing:
        raise RobotModelError(f"robot {robot.name!r}: joints {missing} are not in {source!r}")
    locked = [j for j in spec.joints if j.name not in chain]
    locked_names = {j.name for j in locked}
    removed = [*spec.actuators, *spec.sensors, *spec.keys, *spec.tendons, *spec.equalities]
    for element in [*locked, *removed]:
        spec.delete(element)
    if locked_names:
        arm.notes.append(f"joints off the chain welded: {sorted(locked_names)}")
    if removed:
        arm.notes.append(
            f"removed {len(removed)} actuators, sensors, keyframes, tendons, equalities"
        )
    for body in spec.bodies:
        if body.gravcomp:
            arm.notes.append(f"{body.name}: gravcomp {body.gravcomp} set to 0 (the servo's)")
            body.gravcomp = 0.0
    if not np.allclose(robot.base, np.eye(4), rtol=0, atol=0):
        pos, quat = pose(robot.base)
        frame = spec.worldbody.add_frame(pos=pos, quat=quat)
        for body in spec.worldbody.bodies:
            body.set_frame(frame)
    by_joint = {j.name: j.parent for j in spec.joints}
    last = by_joint[robot.joint_names[-1]]
    for i, jname in enumerate(robot.joint_names):
        arm.spec.add_actuator(name=f"motor{i + 1}", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        arm.joints.append(jname)
        arm.actuators.append(f"motor{i + 1}")
    add_tool(arm, last, _flange_in_body(arm, last.name))
    _check(arm)
    return arm


def _flange_in_body(arm: ArmSpec, body: str) -> np.ndarray:
    """The flange in the frame of MuJoCo's ``body``, from both models at ``q = q_home``."""
    model, robot = arm.compile(), arm.robot
    _check_joints(arm, model)
    data = mujoco.MjData(model)
    data.qpos[: robot.n] = robot.q_home
    mujoco.mj_kinematics(model, data)
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    T_body = np.eye(4)
    T_body[:3, :3], T_body[:3, 3] = data.xmat[b].reshape(3, 3), data.xpos[b]
    return np.linalg.inv(T_body) @ robot.frame_pose(robot.q_home, "flange")


def _check_joints(arm: ArmSpec, model: mujoco.MjModel) -> None:
    robot = arm.robot
    names = [model.joint(j).name for j in range(model.njnt)]
    kinds = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
    one_dof = all(model.jnt_type[j] in kinds for j in range(model.njnt))
    if names[: robot.n] != list(robot.joint_names) or model.nv != robot.n or not one_dof:
        raise RobotModelError(
            f"robot {robot.name!r}: the MuJoCo joints of {robot.source!r} are {names}; the plant "
            f"needs exactly the chain {list(robot.joint_names)}, in order, as hinges or slides"
        )


def _check(arm: ArmSpec) -> None:
    """MuJoCo's tip and F/T sites against Pinocchio's frames at random configurations."""
    model, robot = arm.compile(), arm.robot
    _check_joints(arm, model)
    data = mujoco.MjData(model)
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, arm.tip_site)
    ft = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, arm.ft_site)
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(20):
        q = robot.random_configuration(rng)
        data.qpos[: robot.n] = q
        mujoco.mj_kinematics(model, data)
        for site, frame in ((tip, "tool"), (ft, "flange")):
            T = robot.frame_pose(q, frame)
            R = data.site_xmat[site].reshape(3, 3)
            worst = max(worst, np.abs(data.site_xpos[site] - T[:3, 3]).max())
            worst = max(worst, np.abs(R - T[:3, :3]).max())
    if worst > KINEMATICS_TOL:
        raise RobotModelError(
            f"robot {robot.name!r}: MuJoCo's reading of {robot.source!r} differs from "
            f"Pinocchio's by {worst:.3g} (> {KINEMATICS_TOL}) at the tool; plant.arm = 'build' "
            "builds the arm from the Pinocchio model instead"
        )
