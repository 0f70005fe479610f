"""MuJoCo models of the stc robots, built with ``mujoco.MjSpec``: ``arm_spec`` for any robot.

A robot with a DH table (the papers' arms) is built here; one without (URDF, MJCF, a Pinocchio
model) by ``sim.model_pinocchio``; the options, the ``ArmSpec`` and the tool are ``sim.arm``'s.

Body ``link{i}`` carries joint ``i`` (a hinge about its local z) and sits at the constant part of
DH row ``i-1`` inside its parent, so that MuJoCo's chain is the DH product exactly (mujoco-notes:
1.4e-15). Link inertias are the robot's ``LinkDynamics``, given in DH frame ``i``: they are placed
at the constant transform of row ``i`` inside body ``link{i}``. A tool body hangs at the flange
(``sim.arm.add_tool``) with the F/T site ``ft`` at its origin (the sensor reads what the flange
exerts on the tool) and the site ``tip`` at the robot's tool transform.

The compiled model is kept in memory: ``spec.to_xml()`` keeps only ~6 digits.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.arm import MIN_LINK_MASS, ArmSpec, ToolGeometry, add_tool, new_arm_spec
from sim.arm import pose as _pose
from sim.model_pinocchio import pinocchio_arm_spec
from stc.robot import Robot

__all__ = ["MIN_LINK_MASS", "ArmSpec", "ToolGeometry", "arm_spec"]


def arm_spec(robot: Robot, tool: ToolGeometry | None = None, timestep: float = 1e-3) -> ArmSpec:
    """The robot on a fixed base, motor actuators on every joint, a tool with F/T and tip sites.

    From the DH table if the robot has one; otherwise from its Pinocchio model
    (``sim.model_pinocchio``).

    Actuators are plain torque motors: the plant computes the servo torque (the robot's own
    joint controller) itself, so its bandwidth is a parameter rather than a property of MuJoCo's
    position actuator.
    """
    tool = tool or ToolGeometry()
    if robot.dh is None:  # a URDF / MJCF / Pinocchio robot: bodies from its model
        return pinocchio_arm_spec(robot, tool, timestep)
    arm = new_arm_spec(robot, tool, timestep)
    spec = arm.spec
    pos, quat = _pose(robot.base)
    parent = spec.worldbody.add_body(name="base", pos=pos, quat=quat)
    parent.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.08, 0.02, 0], rgba=[0.3] * 3 + [1])
    placement = np.eye(4)
    for i, (row, jname) in enumerate(zip(robot.dh, robot.joint_names, strict=True)):
        pos, quat = _pose(placement)
        body = parent.add_body(name=f"link{i + 1}", pos=pos, quat=quat)
        joint = body.add_joint(
            name=jname,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[float(robot.lower[i]), float(robot.upper[i])],
        )
        const = row.transform(0.0)
        if robot.dynamics is not None:
            link = robot.dynamics[i]
            joint.armature = link.armature
            joint.damping[0] = link.damping
            ipos = const[:3, :3] @ np.asarray(link.com) + const[:3, 3]
            _, iquat = _pose(const)
            body.mass = max(link.mass, MIN_LINK_MASS)
            body.ipos, body.iquat, body.inertia = ipos, iquat, np.asarray(link.inertia)
            body.explicitinertial = True
        # a visual capsule from the joint to the next frame origin (no collisions with the arm)
        end = const[:3, 3]
        if np.linalg.norm(end) > 1e-6:
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, *end],
                size=[0.03, 0, 0],
                contype=0,
                conaffinity=0,
                rgba=[0.7, 0.7, 0.75, 1],
            )
        spec.add_actuator(name=f"motor{i + 1}", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        arm.joints.append(jname)
        arm.actuators.append(f"motor{i + 1}")
        parent, placement = body, const
    add_tool(arm, parent, placement)
    return arm
