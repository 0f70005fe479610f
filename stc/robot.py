"""Serial arms with Pinocchio kinematics: from standard DH tables, URDF or MJCF; a numpy reference.

Standard DH: ``T_i = Rz(q_i + offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``. The tool pose is
``base T_1 ... T_n tool``. Orientation is roll-pitch-yaw ``R = Rx(roll) Ry(pitch) Rz(yaw)``
(the convention of 000's pseudo-code: its rate matrix ``M`` is the one of this product), and the
analytic Jacobian is ``J = T J_n`` with ``J_n`` the geometric Jacobian in the tool frame (000
section 7 pseudo-code). The CasADi version of the same kinematics is in ``stc.robot_symbolic``;
the URDF / MJCF loader (serial chain to a tip frame, limits read from the file) in
``stc.robot_models``. Every frame of the model is reachable by name (``frame_pose``,
``frame_jacobian``, ``analytic_jacobian``, ``frame_jdot_qd``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from stc import robot_cache as cache
from stc.errors import RobotModelError
from stc.robot_cache import KinematicsCache
from stc.rotations import is_rigid, rpy_from_quat, tool_state_into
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
    if not is_rigid(T):
        raise RobotModelError(f"{field}: expected a finite 4x4 rigid transform, got {T!r}")
    return T


def _check_vector(
    name: str, field: str, value, n: int, joints: Sequence[str], allow_inf: bool = False
) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise RobotModelError(f"robot {name!r}: {field} must have shape ({n},), got {arr.shape}")
    for i in np.flatnonzero(np.isnan(arr) if allow_inf else ~np.isfinite(arr)).tolist():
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
_FRAME_REFERENCE = {"world": pin.LOCAL_WORLD_ALIGNED, "local": pin.LOCAL}


class Robot:
    """A serial arm with Pinocchio kinematics: from a standard DH table (this constructor, also
    :meth:`from_dh`), a URDF (:meth:`from_urdf`), an MJCF file (:meth:`from_mjcf`) or a Pinocchio
    model (:meth:`from_pinocchio`).

    Frames: ``"flange"`` is the last DH frame (the ``tip`` frame of a model), ``"tool"`` is
    ``flange @ tool``; every other frame of the Pinocchio model is reachable by its name
    (``frames`` lists them; the DH model has one frame per joint, named after it). Jacobians
    have rows ``[linear; angular]``. One Pinocchio ``Data`` is reused (``model`` and ``data``
    are public, for dynamics).

    Kinematics cache (``kinematics_cache``, off by default; :mod:`stc.robot_cache`): the
    answers of the kinematics calls at the last configuration are kept, so that the tasks of
    a tick, each asking for its frame's pose, Jacobians and drift, share one Pinocchio pass per
    answer. A cached answer is the very array the call computed (bitwise what it computes
    again), read-only; with the cache off every call computes and returns a fresh array. Off
    by default because it did not pay here: it saves 1-22 passes a tick, but keying and
    keeping the answers cost as much (controller step 1-6 % slower on 000, 001, 002 and the
    Panda stack, 4 % faster on 003; benchmarks/kinematics_cache.py, docs/performance.md).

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

    Attributes (besides the arguments): ``n``; ``effort`` (N m or N, ``inf`` where none is
    known: always for a DH table); ``frames``; ``dh`` and ``dynamics`` are None for a robot
    built from a model; ``source`` the file it was read from (or None); ``limit_notes`` what the
    loader did with absent or zero limits.

    Raises:
        RobotModelError: any inconsistent field, naming the joint and the values.
    """

    FRAMES = ("tool", "flange")  # present on every robot; ``self.frames`` lists all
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
        self.dh: tuple[DHRow, ...] | None = tuple(dh)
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
        self._set_limits(lower, upper, velocity, np.full(n, np.inf), q_home, allow_inf=False)
        self.tool = _check_transform(f"robot {self.name!r}: tool", tool)
        self.base = _check_transform(f"robot {self.name!r}: base", base)
        self.dynamics = None if dynamics is None else tuple(dynamics)
        if self.dynamics is not None:
            if len(self.dynamics) != n:
                raise RobotModelError(f"robot {self.name!r}: {len(self.dynamics)} links for {n}")
            for jname, link in zip(names, self.dynamics, strict=True):
                _check_link(self.name, jname, link)
        self._set_postures(postures)
        self.source: str | None = None
        self.limit_notes: tuple[str, ...] = ()
        self._attach(self._build_model())

    @classmethod
    def from_dh(cls, name: str, dh: Sequence[DHRow], lower, upper, velocity, q_home, **kw) -> Robot:
        """The DH constructor under a name of its own (same arguments as ``Robot(...)``)."""
        return cls(name, dh, lower, upper, velocity, q_home, **kw)

    @classmethod
    def from_urdf(cls, path: str | os.PathLike, tip: str, base=None, **kw) -> Robot:
        """The serial chain from the URDF root (or ``base``) to the frame ``tip`` of a URDF.

        Joints off that chain are locked at their neutral value (0) with
        ``pin.buildReducedModel``; limits are read from ``<limit>`` (``stc.robot_models``
        says what absent, zero and infinite values do). ``base``: a 4x4 world -> URDF-root
        transform, or the name of a frame on the chain, which then becomes the world frame
        (joints above it are locked too). Other keywords: ``tool``, ``q_home``, ``postures``,
        ``name`` (see :meth:`from_pinocchio`).
        """
        from stc.robot_models import load_model

        return cls.from_pinocchio(load_model(path, "urdf"), tip, base=base, source=path, **kw)

    @classmethod
    def from_mjcf(cls, path: str | os.PathLike, tip: str, base=None, **kw) -> Robot:
        """As :meth:`from_urdf` for a MuJoCo MJCF file (Pinocchio's ``buildModelFromMJCF``);
        ``tip`` may be a body, a joint or a site. MJCF has no velocity limits (``inf``)."""
        from stc.robot_models import load_model

        return cls.from_pinocchio(load_model(path, "mjcf"), tip, base=base, source=path, **kw)

    @classmethod
    def from_pinocchio(
        cls,
        model: pin.Model,
        tip: str,
        base=None,
        tool=None,
        q_home=None,
        postures: Mapping | None = None,
        name: str | None = None,
        source: str | os.PathLike | None = None,
    ) -> Robot:
        """A robot from the serial chain of ``model`` that carries the frame ``tip`` (a copy;
        ``model`` is not changed). Revolute (also continuous: a single angle, unlimited) and
        prismatic joints; ``q_home`` defaults to the middle of each finite range (0, clipped
        into the range, where a side is unlimited)."""
        from stc.robot_models import model_limits, serial_chain

        chain = serial_chain(model, tip, base, source)
        self = cls.__new__(cls)
        self.name = str(name or chain.model.name or "robot")
        self.dh, self.dynamics = None, None
        self.n = chain.model.nq
        self.joint_names = tuple(chain.model.names[1:])
        lower, upper, velocity, effort, notes = model_limits(chain.model, source)
        if q_home is None:
            finite = np.isfinite(lower) & np.isfinite(upper)
            mid = 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0))
            q_home = np.clip(mid, lower, upper)
        self._set_limits(lower, upper, velocity, effort, q_home, allow_inf=True)
        self.tool = _check_transform(f"robot {self.name!r}: tool", tool)
        self.base = chain.base
        self._set_postures(postures)
        self.source, self.limit_notes = (None if source is None else str(source)), notes
        m = chain.model
        m.lowerPositionLimit, m.upperPositionLimit = self.lower.copy(), self.upper.copy()
        m.velocityLimit, m.effortLimit = self.velocity.copy(), self.effort.copy()
        tip_frame = m.frames[chain.tip]
        M = tip_frame.placement
        parent = tip_frame.parentJoint
        m.addFrame(pin.Frame("flange", parent, chain.tip, M, pin.FrameType.OP_FRAME), False)
        flange_id = m.nframes - 1
        tool_M = M * pin.SE3(self.tool)
        m.addFrame(pin.Frame("tool", parent, flange_id, tool_M, pin.FrameType.OP_FRAME), False)
        self._attach(m)
        return self

    def _set_limits(self, lower, upper, velocity, effort, q_home, allow_inf: bool) -> None:
        """Limits and home, checked; a model's limits may be infinite (none), a table's not."""
        n, names, inf = self.n, self.joint_names, allow_inf
        self.lower = _check_vector(self.name, "lower limit", lower, n, names, inf)
        self.upper = _check_vector(self.name, "upper limit", upper, n, names, inf)
        self.velocity = _check_vector(self.name, "velocity limit", velocity, n, names, inf)
        self.effort = _check_vector(self.name, "effort limit", effort, n, names, True)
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

    def _set_postures(self, postures: Mapping | None) -> None:
        self.postures = {
            str(k): _check_vector(self.name, f"posture {k!r}", v, self.n, self.joint_names)
            for k, v in (postures or {}).items()
        }

    def _build_model(self) -> pin.Model:
        """Chain of RZ joints, joint i placed at the constant part of DH row i-1."""
        model = pin.Model()
        model.name = self.name
        parent, placement = 0, pin.SE3(self.base)
        for i, (jname, row) in enumerate(zip(self.joint_names, self.dh or (), strict=True)):
            parent = model.addJoint(parent, pin.JointModelRZ(), placement, jname)
            model.addJointFrame(parent)  # the joint's frame by its name, for frame_pose & co.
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

    def _attach(self, model: pin.Model) -> None:
        """Keep the model; frame ids by name, the last "tool" and "flange" (the robot's own,
        added last) shadowing any model frame of that name."""
        self.model, self.data = model, model.createData()
        ids: dict[str, int] = {}
        for i, frame in enumerate(model.frames):
            if frame.name in self.FRAMES or frame.name not in ids:
                ids[frame.name] = i
        self._fid = {f: ids[f] for f in self.FRAMES} | ids
        self.frames = tuple(self._fid)
        self._tool_id = self._fid["tool"]
        self._symbolic: dict[str, SymbolicKinematics] = {}
        self._cache = KinematicsCache(enabled=False)  # off: see the class docstring
        self._kin_data, self._drift_data = model.createData(), model.createData()  # the cache's

    @property
    def kinematics_cache(self) -> bool:
        """Whether the kinematics answers at the last configuration are kept (default False:
        every call computes; True shares one Pinocchio pass per answer among a tick's tasks)."""
        return self._cache.enabled

    @kinematics_cache.setter
    def kinematics_cache(self, on: bool) -> None:
        self._cache.enable(bool(on))

    def clear_kinematics_cache(self) -> None:
        """Forget the kept answers: needed only after changing ``model`` in place (frame
        placements, joint placements), which the cache cannot see."""
        self._cache.clear()

    def _vector(self, field: str, v) -> np.ndarray:
        """``v`` as a finite float64 ``(n,)`` array, typed errors naming ``field``."""
        # The validation costs more than the kinematics, hence the fast path for the usual
        # finite float64 (n,) array; anything else goes through as_finite for its typed errors.
        if (
            type(v) is np.ndarray
            and v.shape == (self.n,)
            and v.dtype == np.float64
            and math.isfinite(v.sum())
        ):
            return v
        return as_finite(field, v, shape=(self.n,))

    def _forward(self, q) -> None:
        """Validate ``q`` and run kinematics and joint Jacobians (under 1 us in Pinocchio)."""
        self._run(self._vector("q", q))

    def _run(self, q: np.ndarray, data=None) -> None:
        data = self.data if data is None else data
        pin.computeJointJacobians(self.model, data, q)
        pin.updateFramePlacements(self.model, data)

    def _pass(self, q: np.ndarray, memo: dict | None):
        """The ``Data`` holding the kinematics at ``q``: with the cache off, ``data`` after a
        pass (as every call did before the cache); with it on, the cache's own ``Data``, after
        one pass per configuration (no one else writes it, so it still holds ``q``'s)."""
        if memo is None:
            self._run(q)
            return self.data
        if not self._cache.passed:
            self._run(q, self._kin_data)
            self._cache.passed = True
        return self._kin_data

    @staticmethod
    def _check_frame(frame: str, valid: Sequence[str]) -> str:
        if frame not in valid:
            raise RobotModelError(f"unknown frame {frame!r}; valid frames: {', '.join(valid)}")
        return frame

    def frame_id(self, frame: str) -> int:
        """Pinocchio frame index of ``frame``; ``RobotModelError`` listing the valid names."""
        fid = self._fid.get(frame) if isinstance(frame, str) else None
        if fid is None:
            raise RobotModelError(
                f"robot {self.name!r}: unknown frame {frame!r}; valid frames: "
                f"{', '.join(self.frames)}"
            )
        return fid

    def fk(self, q, frame: str = "tool") -> np.ndarray:
        """Pose (4x4) of ``frame`` (any name in ``frames``) in the base (world) frame."""
        fid = self.frame_id(frame)
        q = self._vector("q", q)
        memo = self._cache.at(q)
        if (hit := cache.get(memo, ("fk", fid))) is not None:
            return hit
        data = self._pass(q, memo)
        return cache.keep(memo, ("fk", fid), data.oMf[fid].homogeneous)

    def frame_pose(self, q, frame: str) -> np.ndarray:
        """Pose (4x4) of the frame ``frame`` in the world frame (= :meth:`fk`)."""
        return self.fk(q, frame)

    def position(self, q, frame: str = "tool") -> np.ndarray:
        """Origin of ``frame`` (default the tool tip) in the base frame, ``(3,)``."""
        fid = self.frame_id(frame)
        q = self._vector("q", q)
        memo = self._cache.at(q)
        if (hit := cache.get(memo, ("position", fid))) is not None:
            return hit
        data = self._pass(q, memo)
        return cache.keep(memo, ("position", fid), data.oMf[fid].translation.copy())

    @staticmethod
    def _rpy(data, fid: int) -> np.ndarray:
        # Python floats: arithmetic on numpy scalars costs several times more, same IEEE results
        quat = pin.Quaternion(data.oMf[fid].rotation).coeffs()
        return rpy_from_quat(*quat.tolist())

    def rpy(self, q, frame: str = "tool") -> np.ndarray:
        """Roll-pitch-yaw of ``frame`` (default the tool), via its quaternion as in 000."""
        fid = self.frame_id(frame)
        q = self._vector("q", q)
        memo = self._cache.at(q)
        if (hit := cache.get(memo, ("rpy", fid))) is not None:
            return hit
        data = self._pass(q, memo)
        return cache.keep(memo, ("rpy", fid), self._rpy(data, fid))

    def pose(self, q, frame: str = "tool") -> np.ndarray:
        """``p = [x, y, z, roll, pitch, yaw]`` of ``frame`` (000's pose vector of the tool)."""
        fid = self.frame_id(frame)
        q = self._vector("q", q)
        memo = self._cache.at(q)
        if (hit := cache.get(memo, ("pose", fid))) is not None:
            return hit
        data = self._pass(q, memo)
        p = np.concatenate([data.oMf[fid].translation, self._rpy(data, fid)])
        return cache.keep(memo, ("pose", fid), p)

    def jacobian(self, q, frame: str = "world") -> np.ndarray:
        """Geometric Jacobian ``(6, n)`` of the tool point, rows ``[linear; angular]``.

        ``"world"``: base-aligned axes at the tool point (LOCAL_WORLD_ALIGNED); ``"tool"``:
        tool-frame axes (LOCAL), the ``J_n`` of 000. Other frames: :meth:`frame_jacobian`.
        """
        ref = _REFERENCE[self._check_frame(frame, self.JACOBIAN_FRAMES)]
        return self._jacobian(self._vector("q", q), self._tool_id, ref)

    def frame_jacobian(self, q, frame: str, reference: str = "world") -> np.ndarray:
        """Geometric Jacobian ``(6, n)`` of ``frame``, rows ``[linear; angular]``.

        ``reference="world"``: world-aligned axes at the frame origin (LOCAL_WORLD_ALIGNED);
        ``"local"``: the frame's own axes (LOCAL). Columns of joints after the frame are 0.
        """
        ref = _FRAME_REFERENCE.get(reference) if isinstance(reference, str) else None
        if ref is None:
            raise RobotModelError(
                f"unknown Jacobian reference {reference!r}; valid: {', '.join(_FRAME_REFERENCE)}"
            )
        fid = self.frame_id(frame)
        return self._jacobian(self._vector("q", q), fid, ref)

    def _jacobian(self, q: np.ndarray, fid: int, ref) -> np.ndarray:
        # one entry for jacobian and frame_jacobian: the same Pinocchio call
        memo = self._cache.at(q)
        if (hit := cache.get(memo, ("J", fid, ref))) is not None:
            return hit
        data = self._pass(q, memo)
        return cache.keep(memo, ("J", fid, ref), pin.getFrameJacobian(self.model, data, fid, ref))

    def frame_jdot_qd(self, q, qd, frame: str) -> np.ndarray:
        """``Jdot qd`` ``(6,)`` of the world-aligned Jacobian of ``frame`` (exact, not a
        difference): Pinocchio's classical acceleration of the frame with ``qdd = 0``, so that
        ``d/dt (J qd) = J qdd + frame_jdot_qd(q, qd)`` (linear rows: the classical acceleration
        of the frame origin; angular rows: the angular acceleration, world axes)."""
        fid = self.frame_id(frame)
        q = self._vector("q", q)
        qd = self._vector("qd", qd)
        memo = self._cache.at(q)
        key = ("jdot", fid, qd.tobytes()) if memo is not None else None
        if memo is not None and (hit := cache.get(memo, key)) is not None:
            return hit
        data = self.data if memo is None else self._drift_data  # its own: kin_data keeps q's
        pin.forwardKinematics(self.model, data, q, qd, np.zeros(self.n))
        acc = pin.getFrameClassicalAcceleration(self.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        if memo is not None:  # the last qd only: a loop over qd at one q stays bounded
            for old in [k for k in memo if k[0] == "jdot" and k[1] == fid]:
                del memo[old]
        return cache.keep(memo, key, acc.vector.copy())

    def analytic_jacobian(self, q, frame: str = "tool") -> np.ndarray:
        """``J = T J_n`` (000 pseudo-code): d[x y z roll pitch yaw]/dt = J qd, of ``frame``.

        ``T = diag(I, M^-1) diag(R, R)`` with ``J_n`` the frame's local Jacobian; ``M`` is
        singular at pitch = +-pi/2 (gimbal lock), where the angular rows become non-finite.
        """
        return self._state(q, self.frame_id(frame))[1]

    def tool_state(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(J_n, J, p)`` from one kinematics pass: the tool-frame Jacobian (:meth:`jacobian`
        with ``"tool"``), the analytic Jacobian (:meth:`analytic_jacobian`) and the pose
        (:meth:`pose`), equal to theirs; a control tick needs all three."""
        return self._state(q, self._tool_id)

    def frame_state(self, q, frame: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`tool_state` of any frame: ``(local Jacobian, analytic Jacobian, pose)``."""
        return self._state(q, self.frame_id(frame))

    def _state(self, q, fid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = self._vector("q", q)
        memo = self._cache.at(q)
        if (hit := cache.get(memo, ("state", fid))) is not None:
            return hit
        data = self._pass(q, memo)
        Jn = pin.getFrameJacobian(self.model, data, fid, pin.LOCAL)
        oMf = data.oMf[fid]
        J, pose = np.empty((6, self.n)), np.empty(6)
        quat = pin.Quaternion(oMf.rotation).coeffs()
        tool_state_into(oMf.rotation, oMf.translation, quat, Jn, J, pose)  # stc.rotations
        return cache.keep(memo, ("state", fid), (Jn, J, pose))

    def joint_origins(self, q) -> np.ndarray:
        """Origins of DH frames 0..n (base, each joint axis, flange), ``(n + 1, 3)``; for a
        model, the origins of its joint frames and of the flange. Never from the cache: it
        always runs the kinematics, so ``data`` (``oMi``, ``oMf``) holds those at ``q`` after
        it (003's link points read the joint axes there)."""
        self._forward(q)
        pts = [self.data.oMi[j].translation for j in range(1, self.n + 1)]
        return np.array([*pts, self.data.oMf[self._fid["flange"]].translation])

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """Uniform sample inside the limits shrunk by ``margin`` (a fraction of each range);
        an unlimited side (a model's continuous joint) is replaced by -pi or pi."""
        lower = np.where(np.isfinite(self.lower), self.lower, -math.pi)
        upper = np.where(np.isfinite(self.upper), self.upper, math.pi)
        span = upper - lower
        return rng.uniform(lower + margin * span, upper - margin * span)

    def symbolic(self, frame: str = "tool") -> SymbolicKinematics:
        """CasADi functions of the kinematics of ``frame`` (built once per frame, cached)."""
        if frame not in self._symbolic:
            from stc.robot_symbolic import build_symbolic

            self.frame_id(frame)
            self._symbolic[frame] = build_symbolic(self, frame)
        return self._symbolic[frame]

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n})"
