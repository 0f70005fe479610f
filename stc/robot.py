"""Serial revolute arms from standard DH tables: kinematics with Pinocchio, a numpy reference.

Standard DH: ``T_i = Rz(q_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``. The tool pose is
``base T_1 ... T_n tool``. Orientation is roll-pitch-yaw ``R = Rx(roll) Ry(pitch) Rz(yaw)``
(the convention of 000's pseudo-code: its rate matrix ``M`` is the one of this product), and the
analytic Jacobian is ``J = T J_n`` with ``J_n`` the geometric Jacobian in the tool frame (000
section 7 pseudo-code). The CasADi version of the same kinematics is in ``stc.robot_symbolic``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from stc.errors import RobotModelError
from stc.rotations import rpy_from_quat, tool_state_into
from stc.validate import as_finite

if TYPE_CHECKING:  # CasADi is imported only when the symbolic twin is built
    from stc.robot_symbolic import SymbolicKinematics


@dataclass(frozen=True)
class DHRow:
    """One standard DH row, in the column order of the papers' tables (theta, d, a, alpha).

    Args:
        offset: constant added to the joint angle (theta = q + offset), rad.
        d: translation along the previous z axis, m.
        a: translation along the new x axis, m.
        alpha: rotation about the new x axis, rad.
    """

    offset: float
    d: float
    a: float
    alpha: float

    def transform(self, q: float) -> np.ndarray:
        """Return the 4x4 transform ``Rz(q + offset) Tz(d) Tx(a) Rx(alpha)``."""
        ct, st = math.cos(q + self.offset), math.sin(q + self.offset)
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        return np.array(
            [
                [ct, -st * ca, st * sa, self.a * ct],
                [st, ct * ca, -ct * sa, self.a * st],
                [0.0, sa, ca, self.d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )


@dataclass(frozen=True)
class LinkDynamics:
    """Inertial data of one link, in its DH frame (frame i of row i).

    Args:
        mass: kg.
        com: centre of mass in the link frame, m.
        inertia: (Ixx, Iyy, Izz) about the COM, link-frame axes, kg m^2 (off-diagonals 0).
        armature: reflected rotor inertia on the link side (Jm G^2), kg m^2.
        damping: viscous friction on the link side (B G^2), N m s/rad.
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]
    armature: float = 0.0
    damping: float = 0.0


def dh_fk(table: Sequence[DHRow], q, base=None, tool=None) -> np.ndarray:
    """Plain numpy product ``base T_1(q_1) ... T_k(q_k) tool``: the independent reference."""
    q = np.asarray(q, dtype=float)
    T = np.eye(4) if base is None else np.array(base, dtype=float)
    for row, qi in zip(table, q, strict=True):
        T = T @ row.transform(float(qi))
    return T if tool is None else T @ np.asarray(tool, dtype=float)


def _check_transform(field: str, T) -> np.ndarray:
    T = np.eye(4) if T is None else np.asarray(T, dtype=float)
    R = T[:3, :3] if T.shape == (4, 4) else None
    if (
        R is None
        or not np.isfinite(T).all()
        or not np.allclose(T[3], [0, 0, 0, 1])
        or not np.allclose(R.T @ R, np.eye(3), atol=1e-9)
        or np.linalg.det(R) < 0
    ):
        raise RobotModelError(f"{field}: expected a finite 4x4 rigid transform, got {T!r}")
    return T


def _check_vector(name: str, field: str, value, n: int, joints: Sequence[str]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise RobotModelError(f"robot {name!r}: {field} must have shape ({n},), got {arr.shape}")
    for i in np.flatnonzero(~np.isfinite(arr)).tolist():
        raise RobotModelError(f"robot {name!r}: {field} of {joints[i]} is {float(arr[i])!r}")
    arr.setflags(write=False)
    return arr


def _check_link(name: str, joint: str, link: LinkDynamics) -> None:
    """Finite, non-negative, and the triangle inequality that MuJoCo enforces on inertias."""
    I = np.asarray(link.inertia, dtype=float)
    vals = np.array([link.mass, *link.com, *I, link.armature, link.damping], dtype=float)
    signed = np.delete(vals, [1, 2, 3])
    triangle = all(I[k] <= I[k - 1] + I[k - 2] + 1e-12 for k in range(3))
    if vals.shape != (9,) or not np.isfinite(vals).all() or (signed < 0).any() or not triangle:
        raise RobotModelError(f"robot {name!r}: invalid dynamics of {joint}: {link}")


_REFERENCE = {"world": pin.LOCAL_WORLD_ALIGNED, "tool": pin.LOCAL}


class Robot:
    """A serial revolute arm built from a standard DH table, with Pinocchio kinematics.

    Frames: ``"flange"`` is the last DH frame, ``"tool"`` is ``flange @ tool``. Jacobians have
    rows ``[linear; angular]``. One Pinocchio ``Data`` is reused (``model`` and ``data`` are
    public, for dynamics); each call recomputes the kinematics, which is cheaper in Pinocchio
    than the Python-side check of a cache.

    Args:
        name: robot name used in messages.
        dh: one ``DHRow`` per joint.
        lower: joint lower position limits, rad (lower < upper, never swapped).
        upper: joint upper position limits, rad.
        velocity: joint velocity limits, rad/s (> 0).
        q_home: home posture, within the limits.
        tool: flange -> tool tip transform (identity if None).
        base: world -> DH frame 0 transform (identity if None).
        dynamics: optional ``LinkDynamics`` per link, for the plant.
        postures: optional named postures (not checked against the limits).
        joint_names: defaults to ``joint1 ... jointn``.

    Raises:
        RobotModelError: any inconsistent field, naming the joint and the values.
    """

    FRAMES = ("tool", "flange")
    JACOBIAN_FRAMES = ("world", "tool")

    def __init__(
        self,
        name: str,
        dh: Sequence[DHRow],
        lower,
        upper,
        velocity,
        q_home,
        tool=None,
        base=None,
        dynamics: Sequence[LinkDynamics] | None = None,
        postures: Mapping | None = None,
        joint_names: Sequence[str] | None = None,
    ):
        self.name = str(name)
        self.dh = tuple(dh)
        n = self.n = len(self.dh)
        if n == 0 or not all(isinstance(r, DHRow) for r in self.dh):
            raise RobotModelError(f"robot {self.name!r}: dh must be a non-empty list of DHRow")
        names = tuple(joint_names or (f"joint{i + 1}" for i in range(n)))
        if len(names) != n:
            raise RobotModelError(f"robot {self.name!r}: {len(names)} joint names for {n} joints")
        self.joint_names = names
        for jname, row in zip(names, self.dh, strict=True):
            if not all(math.isfinite(v) for v in (row.offset, row.d, row.a, row.alpha)):
                raise RobotModelError(f"robot {self.name!r}: DH row of {jname} is {row}")
        self.lower = _check_vector(self.name, "lower limit", lower, n, names)
        self.upper = _check_vector(self.name, "upper limit", upper, n, names)
        self.velocity = _check_vector(self.name, "velocity limit", velocity, n, names)
        for i, jname in enumerate(names):
            if not self.lower[i] < self.upper[i]:
                raise RobotModelError(
                    f"robot {self.name!r}: limits of {jname} are inverted or empty: "
                    f"lower={float(self.lower[i])!r} >= upper={float(self.upper[i])!r}"
                )
            if not self.velocity[i] > 0:
                raise RobotModelError(
                    f"robot {self.name!r}: velocity limit of {jname} must be > 0, "
                    f"got {float(self.velocity[i])!r}"
                )
        self.q_home = _check_vector(self.name, "q_home", q_home, n, names)
        for i in np.flatnonzero((self.q_home < self.lower) | (self.q_home > self.upper)).tolist():
            raise RobotModelError(
                f"robot {self.name!r}: q_home of {names[i]} = {float(self.q_home[i])!r} is outside "
                f"[{float(self.lower[i])!r}, {float(self.upper[i])!r}]"
            )
        self.tool = _check_transform(f"robot {self.name!r}: tool", tool)
        self.base = _check_transform(f"robot {self.name!r}: base", base)
        self.dynamics = None if dynamics is None else tuple(dynamics)
        if self.dynamics is not None:
            if len(self.dynamics) != n:
                raise RobotModelError(f"robot {self.name!r}: {len(self.dynamics)} links for {n}")
            for jname, link in zip(names, self.dynamics, strict=True):
                _check_link(self.name, jname, link)
        self.postures = {
            str(k): _check_vector(self.name, f"posture {k!r}", v, n, names)
            for k, v in (postures or {}).items()
        }
        self.model = self._build_model()
        self.data = self.model.createData()
        self._fid = {f: self.model.getFrameId(f) for f in self.FRAMES}
        self._symbolic: SymbolicKinematics | None = None  # built on first use

    def _build_model(self) -> pin.Model:
        """Chain of RZ joints, joint i placed at the constant part of DH row i-1."""
        model = pin.Model()
        model.name = self.name
        parent, placement = 0, pin.SE3(self.base)
        for i, (jname, row) in enumerate(zip(self.joint_names, self.dh, strict=True)):
            parent = model.addJoint(parent, pin.JointModelRZ(), placement, jname)
            const = pin.SE3(row.transform(0.0))  # Rz(q) Rz(offset) Tz(d) Tx(a) Rx(alpha)
            if self.dynamics is not None:
                link = self.dynamics[i]
                inertia = pin.Inertia(link.mass, np.array(link.com), np.diag(link.inertia))
                model.appendBodyToJoint(parent, inertia, const)
            placement = const
        model.lowerPositionLimit, model.upperPositionLimit = self.lower.copy(), self.upper.copy()
        model.velocityLimit = self.velocity.copy()
        if self.dynamics is not None:
            model.armature = np.array([link.armature for link in self.dynamics])
            model.damping = np.array([link.damping for link in self.dynamics])
        for fname, M in (("flange", placement), ("tool", placement * pin.SE3(self.tool))):
            model.addFrame(pin.Frame(fname, parent, M, pin.FrameType.OP_FRAME))
        return model

    def _forward(self, q) -> None:
        """Validate ``q`` and run kinematics and joint Jacobians (under 1 us in Pinocchio)."""
        # The validation costs more than the kinematics, hence the fast path for the usual
        # finite float64 (n,) array; anything else goes through as_finite for its typed errors.
        if not (
            type(q) is np.ndarray
            and q.shape == (self.n,)
            and q.dtype == np.float64
            and math.isfinite(q.sum())
        ):
            q = as_finite("q", q, shape=(self.n,))
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    @staticmethod
    def _check_frame(frame: str, valid: Sequence[str]) -> str:
        if frame not in valid:
            raise RobotModelError(f"unknown frame {frame!r}; valid frames: {', '.join(valid)}")
        return frame

    def fk(self, q, frame: str = "tool") -> np.ndarray:
        """Pose (4x4) of ``frame`` ("tool" or "flange") in the base (world) frame."""
        fid = self._fid[self._check_frame(frame, self.FRAMES)]
        self._forward(q)
        return self.data.oMf[fid].homogeneous

    def position(self, q) -> np.ndarray:
        """Tool-tip position in the base frame, ``(3,)``."""
        self._forward(q)
        return self.data.oMf[self._fid["tool"]].translation.copy()

    def _rpy(self) -> np.ndarray:
        # Python floats: arithmetic on numpy scalars costs several times more, same IEEE results
        quat = pin.Quaternion(self.data.oMf[self._fid["tool"]].rotation).coeffs()
        return rpy_from_quat(*quat.tolist())

    def rpy(self, q) -> np.ndarray:
        """Roll-pitch-yaw of the tool, via its quaternion as in 000's pseudo-code."""
        self._forward(q)
        return self._rpy()

    def pose(self, q) -> np.ndarray:
        """``p = [x, y, z, roll, pitch, yaw]`` of the tool (000's pose vector)."""
        self._forward(q)
        return np.concatenate([self.data.oMf[self._fid["tool"]].translation, self._rpy()])

    def jacobian(self, q, frame: str = "world") -> np.ndarray:
        """Geometric Jacobian ``(6, n)`` of the tool point, rows ``[linear; angular]``.

        ``"world"``: base-aligned axes at the tool point (LOCAL_WORLD_ALIGNED); ``"tool"``:
        tool-frame axes (LOCAL), the ``J_n`` of 000.
        """
        ref = _REFERENCE[self._check_frame(frame, self.JACOBIAN_FRAMES)]
        self._forward(q)
        return pin.getFrameJacobian(self.model, self.data, self._fid["tool"], ref)

    def analytic_jacobian(self, q) -> np.ndarray:
        """``J = T J_n`` (000 pseudo-code): d[x y z roll pitch yaw]/dt = J qd.

        ``T = diag(I, M^-1) diag(R, R)`` with ``J_n`` the tool-frame Jacobian; ``M`` is
        singular at pitch = +-pi/2 (gimbal lock), where the angular rows become non-finite.
        """
        return self.tool_state(q)[1]

    def tool_state(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J_n, J, p)`` from one kinematics pass: the tool-frame Jacobian (:meth:`jacobian`
        with ``"tool"``), the analytic Jacobian (:meth:`analytic_jacobian`) and the pose
        (:meth:`pose`), equal to theirs; a control tick needs all three."""
        self._forward(q)
        fid = self._fid["tool"]
        Jn = pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL)
        oMf = self.data.oMf[fid]
        J, pose = np.empty((6, self.n)), np.empty(6)
        quat = pin.Quaternion(oMf.rotation).coeffs()
        tool_state_into(oMf.rotation, oMf.translation, quat, Jn, J, pose)  # stc.rotations
        return Jn, J, pose

    def joint_origins(self, q) -> np.ndarray:
        """Origins of DH frames 0..n (base, each joint axis, flange), ``(n + 1, 3)``."""
        self._forward(q)
        pts = [self.data.oMi[j].translation for j in range(1, self.n + 1)]
        return np.array([*pts, self.data.oMf[self._fid["flange"]].translation])

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """Uniform sample inside the limits shrunk by ``margin`` (a fraction of each range)."""
        span = self.upper - self.lower
        return rng.uniform(self.lower + margin * span, self.upper - margin * span)

    def symbolic(self) -> SymbolicKinematics:
        """CasADi functions of the same kinematics (built once, then cached)."""
        if self._symbolic is None:
            from stc.robot_symbolic import build_symbolic

            self._symbolic = build_symbolic(self)
        return self._symbolic

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n})"
