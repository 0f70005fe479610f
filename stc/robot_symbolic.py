"""The kinematics of ``stc.robot`` in CasADi SX, for automatic differentiation and codegen.

The tool of a DH robot is built from the same DH table, base and tool as the Pinocchio model,
so the two are independent implementations of one model (the tests compare them to 1e-9). Any
other frame, and every frame of a robot read from a URDF or MJCF file, is built from the
Pinocchio model's joint placements: the product of each joint's ``placement`` SE3 and its
motion (rotation about, or translation along, its axis), then the frame's placement; the
Jacobian columns are the geometric ``[a x (p - o); a]`` (revolute) and ``[a; 0]`` (prismatic),
not Pinocchio's algorithms (and ``pinocchio.casadi`` is not in this Pinocchio build). The
roll-pitch-yaw angles are
taken straight from the rotation matrix: 000's pseudo-code goes quaternion -> matrix -> angles,
and for a unit quaternion the matrix it rebuilds is the rotation itself.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from stc.robot import DHRow, Robot


@dataclass(frozen=True)
class SymbolicKinematics:
    """``casadi.Function`` s of ``q`` (n,): all dense, one output each.

    Attributes (of the tool, or of the frame given to ``robot.symbolic(frame)``):
        fk: ``q -> (4, 4)`` tool pose in the base frame.
        position: ``q -> (3,)`` tool-tip position.
        jacobian: ``q -> (6, n)`` geometric Jacobian, base-aligned axes at the tool point.
        rpy: ``q -> (3,)`` roll-pitch-yaw, ``R = Rx(roll) Ry(pitch) Rz(yaw)``.
        analytic_jacobian: ``q -> (6, n)`` ``J = T J_n`` of 000 (rows x, y, z, roll, pitch, yaw).
    """

    fk: ca.Function
    position: ca.Function
    jacobian: ca.Function
    rpy: ca.Function
    analytic_jacobian: ca.Function

    def as_dict(self) -> dict[str, ca.Function]:
        """The functions by name."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _dh_sx(row: DHRow, q: ca.SX) -> ca.SX:
    """``Rz(q + offset) Tz(d) Tx(a) Rx(alpha)``; alpha is a constant, so its cos/sin are floats."""
    ct, st = ca.cos(q + row.offset), ca.sin(q + row.offset)
    cal, sal = math.cos(row.alpha), math.sin(row.alpha)
    return ca.vertcat(
        ca.horzcat(ct, -st * cal, st * sal, row.a * ct),
        ca.horzcat(st, ct * cal, -ct * sal, row.a * st),
        ca.horzcat(0, sal, cal, row.d),
        ca.horzcat(0, 0, 0, 1),
    )


def rpy_from_matrix_sx(R: ca.SX) -> ca.SX:
    """Roll-pitch-yaw of a rotation, with the branches of 000's pseudo-code (``if_else``)."""
    locked = ca.logic_and(ca.fabs(R[2, 2]) < 1e-6, ca.fabs(R[1, 2]) < 1e-6)
    roll = ca.atan2(-R[1, 2], R[2, 2])
    pitch = ca.atan2(R[0, 2], ca.cos(roll) * R[2, 2] - ca.sin(roll) * R[1, 2])
    yaw = ca.atan2(-R[0, 1], R[0, 0])
    locked_rpy = ca.vertcat(0, ca.atan2(R[0, 2], R[2, 2]), ca.atan2(R[1, 0], R[1, 1]))
    return ca.if_else(locked, locked_rpy, ca.vertcat(roll, pitch, yaw))


def rpy_rate_inverse_sx(rpy: ca.SX) -> ca.SX:
    """Closed-form ``M^-1`` of ``omega = M d(rpy)/dt`` (``det M = cos(pitch)``)."""
    cr, sr, cp, sp = ca.cos(rpy[0]), ca.sin(rpy[0]), ca.cos(rpy[1]), ca.sin(rpy[1])
    return ca.vertcat(
        ca.horzcat(1, sr * sp / cp, -cr * sp / cp),
        ca.horzcat(0, cr, sr),
        ca.horzcat(0, -sr / cp, cr / cp),
    )


def build_symbolic(robot: Robot, frame: str = "tool") -> SymbolicKinematics:
    """Build the CasADi functions of ``frame`` of ``robot`` (use ``robot.symbolic(frame)``,
    which caches them): the DH product for the tool of a DH robot, else the model's placements."""
    if robot.dh is None or frame != "tool":
        return _from_placements(robot, frame)
    n = robot.n
    q = ca.SX.sym("q", n)
    T = ca.SX(np.asarray(robot.base))
    axes, origins = [], []
    for i, row in enumerate(robot.dh):
        axes.append(T[:3, 2])  # joint i+1 turns about z of DH frame i
        origins.append(T[:3, 3])
        T = ca.mtimes(T, _dh_sx(row, q[i]))
    T = ca.mtimes(T, ca.SX(np.asarray(robot.tool)))
    p = T[:3, 3]
    # Linear rows z_i x (p - o_i) rather than AD of p, so both rows come from one geometric
    # construction; the tests check it against finite differences and Pinocchio anyway.
    lin = ca.horzcat(*[ca.cross(z, p - o) for z, o in zip(axes, origins, strict=True)])
    ang = ca.horzcat(*axes)
    return _functions(re.sub(r"\W", "_", robot.name), q, T, lin, ang)


def _functions(prefix: str, q: ca.SX, T: ca.SX, lin: ca.SX, ang: ca.SX) -> SymbolicKinematics:
    """The five functions from the pose ``T`` and the Jacobian rows (world axes)."""
    p, R = T[:3, 3], T[:3, :3]
    J = ca.vertcat(lin, ang)
    rpy = rpy_from_matrix_sx(R)
    Ja = ca.vertcat(lin, ca.mtimes(rpy_rate_inverse_sx(rpy), ang))
    opts = {"cse": True}  # common subexpressions: smaller graphs and generated C

    def fn(name: str, out: ca.SX) -> ca.Function:
        return ca.Function(f"{prefix}_{name}", [q], [out], ["q"], [name], opts)

    return SymbolicKinematics(
        fk=fn("fk", T),
        position=fn("position", p),
        jacobian=fn("jacobian", J),
        rpy=fn("rpy", rpy),
        analytic_jacobian=fn("analytic_jacobian", Ja),
    )


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_axis(joint) -> tuple[str, np.ndarray]:
    """``("revolute" | "prismatic", unit axis in the joint frame)`` of a 1-DoF joint model."""
    kind = joint.shortname()
    motion = "revolute" if kind.startswith("JointModelR") else "prismatic"
    if kind.endswith("Unaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float)
        return motion, axis / np.linalg.norm(axis)
    return motion, np.array(_AXES[kind[-1]])


def _motion_sx(motion: str, u: np.ndarray, qi: ca.SX) -> ca.SX:
    """4x4 joint motion: rotation by ``qi`` about ``u`` (Rodrigues) or translation ``qi u``."""
    T = ca.SX.eye(4)
    if motion == "revolute":
        K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        T[:3, :3] = ca.cos(qi) * ca.DM.eye(3) + ca.sin(qi) * ca.DM(K)
        T[:3, :3] += (1 - ca.cos(qi)) * ca.DM(np.outer(u, u))
    else:
        T[:3, 3] = qi * ca.DM(u)
    return T


def _from_placements(robot: Robot, frame: str) -> SymbolicKinematics:
    """Frame ``frame`` from the joint placements of ``robot.model`` (any serial robot)."""
    model, n = robot.model, robot.n
    q = ca.SX.sym("q", n)
    oMi = [ca.SX.eye(4)]  # the universe; a base transform is in the root joints' placements
    columns = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        motion, u = _joint_axis(joint)
        M = ca.DM(model.jointPlacements[j].homogeneous)
        T = ca.mtimes(ca.mtimes(oMi[model.parents[j]], M), _motion_sx(motion, u, q[joint.idx_q]))
        oMi.append(T)
        columns.append((motion, ca.mtimes(T[:3, :3], ca.DM(u)), T[:3, 3]))  # world axis, origin
    f = model.frames[robot.frame_id(frame)]
    T = ca.mtimes(oMi[f.parentJoint], ca.DM(f.placement.homogeneous))
    p, support = T[:3, 3], set(model.supports[f.parentJoint])
    zero, lin, ang = ca.SX.zeros(3), [], []
    for j, (motion, a, o) in enumerate(columns, start=1):
        if j not in support:  # a joint after the frame does not move it
            col = (zero, zero)
        else:
            col = (ca.cross(a, p - o), a) if motion == "revolute" else (a, zero)
        lin.append(col[0])
        ang.append(col[1])
    prefix = re.sub(r"\W", "_", robot.name if frame == "tool" else f"{robot.name}_{frame}")
    return _functions(prefix, q, T, ca.horzcat(*lin), ca.horzcat(*ang))
