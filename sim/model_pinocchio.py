"""MuJoCo arms from a robot's Pinocchio model: URDF, MJCF or ``Robot.from_pinocchio`` (no DH).

One MuJoCo body ``link{i}`` per Pinocchio joint ``i`` of the chain, at that joint's placement in
its parent (``model.jointPlacements``, the base transform folded into the first ones), carrying a
hinge (revolute joint) or a slide (prismatic) whose axis is the joint's motion subspace in its
own frame, so that MuJoCo's chain is Pinocchio's forward kinematics. Each body has the joint's
inertia from the model (``model.inertias``: mass, COM, 3x3 tensor about the COM, joint-frame
axes), diagonalised into principal axes; Pinocchio has already merged into it the links that
hang rigidly from the joint, including those of **locked** joints (``serial_chain`` reduces the
model with ``buildReducedModel``), so locked joints are welded in MuJoCo as they are in the
robot. Position limits become joint ranges (none where unlimited), the model's armature and
damping those of the MuJoCo joint. The tool body with the F/T site ``ft`` and the ``tip`` site
hangs at the robot's ``"flange"`` frame, as in the DH path (``sim.arm.add_tool``).

Floor: MuJoCo's compiler rejects a moving body whose mass or any principal inertia is below
``mjMINVAL`` (1e-15), which a URDF link written with zero or absent ``<inertial>`` (a virtual
link between two joints, a frame-only link) has. Such links are raised to ``MIN_LINK_MASS``
(1 g, the DH path's floor) and each principal inertia to ``MIN_LINK_INERTIA`` (1e-6 kg m^2, a
1 g point 3 cm from the axis): small against any physical arm link (the Panda's smallest, 1.2e-3
kg m^2), but large enough that the joint-space inertia stays well conditioned for the plant's
computed-torque servo at a 1 ms step. The floor never lowers anything, so it keeps the triangle
inequality of a physical inertia; an inertia that violates it (or is negative, or not finite)
raises ``RobotModelError`` naming the joint. ``ArmSpec.notes`` lists every floored link.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from sim.arm import MIN_LINK_MASS, ArmSpec, ToolGeometry, add_tool, new_arm_spec, pose
from stc.errors import RobotModelError
from stc.robot import Robot

#: the principal-inertia floor (kg m^2) for links MuJoCo rejects (the module docstring)
MIN_LINK_INERTIA = 1e-6

_HINGE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_SLIDE = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def _joint_axes(model: pin.Model) -> list[np.ndarray]:
    """Motion subspace of each joint in its own frame: ``[linear; angular]`` (6,) per joint."""
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    axes = []
    for j in range(1, model.njoints):
        S = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, model.joints[j].idx_v]
        axes.append(np.asarray(S, dtype=float).copy())
    return axes


def principal_inertia(
    robot: Robot, joint: str, inertia: pin.Inertia
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """``(mass, com, principal quat, principal moments, notes)`` of one body, floored.

    Raises:
        RobotModelError: a negative, non-finite or non-physical (triangle) inertia.
    """
    mass, com = float(inertia.mass), np.asarray(inertia.lever, dtype=float).copy()
    I = np.asarray(inertia.inertia, dtype=float)
    if not (np.isfinite(I).all() and np.isfinite(com).all() and np.isfinite(mass) and mass >= 0):
        raise RobotModelError(
            f"robot {robot.name!r}: inertia of the link of {joint} is not finite or has a "
            f"negative mass: mass={mass!r}, com={com.tolist()}, inertia={I.tolist()}"
        )
    moments, axes = np.linalg.eigh(0.5 * (I + I.T))
    scale = max(float(moments.max()), MIN_LINK_INERTIA)
    a, b, c = moments
    if a < -1e-12 * scale or c > a + b + 1e-9 * scale:
        raise RobotModelError(
            f"robot {robot.name!r}: inertia of the link of {joint} is not physical (principal "
            f"moments {moments.tolist()} must be >= 0 and satisfy the triangle inequality)"
        )
    notes = []
    if mass < MIN_LINK_MASS or moments.min() < MIN_LINK_INERTIA:
        notes.append(
            f"{joint}: link mass {mass!r} kg, principal inertia {moments.tolist()} raised to the "
            f"floor ({MIN_LINK_MASS} kg, {MIN_LINK_INERTIA} kg m^2)"
        )
    if np.linalg.det(axes) < 0:  # a rotation, not a reflection
        axes[:, 0] = -axes[:, 0]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(axes).ravel())
    return max(mass, MIN_LINK_MASS), com, quat, np.maximum(moments, MIN_LINK_INERTIA), notes


def pinocchio_arm_spec(
    robot: Robot, tool: ToolGeometry | None = None, timestep: float = 1e-3
) -> ArmSpec:
    """The robot's Pinocchio chain as MuJoCo bodies (module docstring); same names, sites,
    actuators and options as ``sim.model.arm_spec`` builds from a DH table."""
    arm = new_arm_spec(robot, tool or ToolGeometry(), timestep)
    model = robot.model
    if model.nq != robot.n or model.njoints != robot.n + 1:
        raise RobotModelError(
            f"robot {robot.name!r}: expected a serial chain of {robot.n} one-coordinate joints, "
            f"the model has nq={model.nq}, {model.njoints - 1} joints"
        )
    pos, quat = pose(robot.base)
    base = arm.spec.worldbody.add_body(name="base", pos=pos, quat=quat)
    base.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.06, 0.02, 0], rgba=[0.3] * 3 + [1])
    base_inv = pin.SE3(robot.base).inverse()
    bodies: list[mujoco.MjsBody] = [base]
    flange = model.frames[robot.frame_id("flange")]
    for i, (jname, S) in enumerate(zip(robot.joint_names, _joint_axes(model), strict=True)):
        j = i + 1
        parent = model.parents[j]
        if parent != j - 1:
            raise RobotModelError(f"robot {robot.name!r}: joint {jname} is not on a serial chain")
        M = model.jointPlacements[j]
        M = base_inv * M if parent == 0 else M  # the base body already carries robot.base
        pos, quat = pose(M.homogeneous)
        body = bodies[parent].add_body(name=f"link{j}", pos=pos, quat=quat)
        kind = model.joints[j].shortname()
        if kind in _HINGE:
            jtype, axis = mujoco.mjtJoint.mjJNT_HINGE, S[3:]
        elif kind in _SLIDE:
            jtype, axis = mujoco.mjtJoint.mjJNT_SLIDE, S[:3]
        else:
            raise RobotModelError(f"robot {robot.name!r}: joint {jname} is a {kind}")
        joint = body.add_joint(name=jname, type=jtype, axis=axis / np.linalg.norm(axis))
        lo, hi = float(robot.lower[i]), float(robot.upper[i])
        if np.isfinite(lo) and np.isfinite(hi):
            joint.range = [lo, hi]
        elif np.isfinite(lo) or np.isfinite(hi):
            arm.notes.append(f"{jname}: one-sided range [{lo}, {hi}] left unlimited in MuJoCo")
        joint.armature = float(model.armature[i])
        joint.damping[0] = float(model.damping[i])
        mass, com, iquat, moments, notes = principal_inertia(robot, jname, model.inertias[j])
        body.mass, body.ipos, body.iquat, body.inertia = mass, com, iquat, moments
        body.explicitinertial = True
        arm.notes.extend(notes)
        arm.spec.add_actuator(name=f"motor{j}", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        arm.joints.append(jname)
        arm.actuators.append(f"motor{j}")
        bodies.append(body)
    for j in range(1, model.njoints):  # visual capsules: joint origin -> next joint origin
        end = (
            model.jointPlacements[j + 1].translation
            if j + 1 < model.njoints
            else flange.placement.translation
        )
        if np.linalg.norm(end) > 1e-6:
            bodies[j].add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, *end],
                size=[0.025, 0, 0],
                contype=0,
                conaffinity=0,
                mass=0,
                rgba=[0.7, 0.7, 0.75, 1],
            )
    if flange.parentJoint != robot.n:
        raise RobotModelError(f"robot {robot.name!r}: the flange is not on the last joint")
    add_tool(arm, bodies[-1], flange.placement.homogeneous)
    return arm
