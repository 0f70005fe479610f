"""Equality tasks of order 2, in acceleration form: a frame's pose and the joint posture
(:class:`FrameTask` also in velocity form, of order 1).

:class:`FrameTask` (the tracking level of 000 eq. (29)-(30), with the log-map orientation error
and the geometric Jacobian instead of the paper's roll-pitch-yaw and analytic Jacobian):

- pose error, world axes: ``e = [p_ref - p; log(R_ref R^T)]`` (``log`` the rotation vector of
  the SO(3) log map, so that ``R_ref = exp([e_R]x) R``);
- PD with feed-forward (000 eq. (30)): ``a_c = a_ref + K_d (v_ref - v) + K_p e`` with the twist
  ``v = J_w qd = [p_dot; omega]`` of the world-aligned Jacobian ``J_w``;
- rows (000 eq. (29)): ``J_w qdd = a_c - Jdot_w qd``, the exact drift from Pinocchio
  (:meth:`stc.robot.Robot.frame_jdot_qd`); with ``reference="local"`` the same six equations
  rotated into the frame's axes, ``J_l qdd = R^T (a_c - Jdot_w qd)`` (``J_l = R^T J_w`` per
  3-block), whose drift is the exact ``d/dt(J_l qd) - J_l qdd`` (:meth:`FrameTask.drift`).

The mask then selects rows in those axes (``"position"``: 0-2, ``"orientation"``: 3-5). Near the
target ``d/dt e_R = omega_ref - omega`` to first order, so the error dynamics are
``e_dd + K_d e_d + K_p e = 0`` there.

With ``form="velocity"`` (the kinematic controller of 003, eq. (3), (18)) the unknown is ``qd``
and the rows are ``J qd = v_ref + K_p e`` (:meth:`FrameTask.velocity_rows`), in the axes of
``reference``; near the target ``e_d + K_p e = 0``.

:class:`PostureTask` (000 eq. (31)): ``I qdd = K_p (q_t - q) - K_d qd``, ``q_t`` the robot's
``q_home`` unless a target is set.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from stc.errors import InputValueError, RobotModelError, ShapeError, StateError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.rotations import is_rotation
from stc.tasks.base import TaskBase, check_form, gain_vector, velocity_drift_local
from stc.validate import as_finite

MASKS = {"position": (True,) * 3 + (False,) * 3, "orientation": (False,) * 3 + (True,) * 3}
REFERENCES = ("world", "local")


def _mask(mask) -> np.ndarray:
    if mask is None:
        return np.ones(6, dtype=bool)
    if isinstance(mask, str):
        if mask not in MASKS:
            raise InputValueError(f"FrameTask mask: {mask!r} is not one of {[*MASKS, None]}")
        return np.array(MASKS[mask])
    arr = np.asarray(mask)
    if arr.shape != (6,) or arr.dtype.kind not in "bi" or not np.isin(arr, (0, 1)).all():
        raise InputValueError(f"FrameTask mask: expected 6 booleans, got {mask!r}")
    if not arr.any():
        raise InputValueError("FrameTask mask: selects no row")
    return arr.astype(bool)


def _rigid(field: str, T) -> np.ndarray:
    T = as_finite(field, T, shape=(4, 4))
    if not is_rotation(T[:3, :3]):
        raise InputValueError(f"{field}: the rotation block is not a rotation matrix")
    if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InputValueError(f"{field}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    return T


class FrameTask(TaskBase):
    """Pose of a frame by PD in acceleration form (module docstring; 000 eq. (29)-(30)).

    Args:
        frame: a frame of the robot (``robot.frames``), checked at the first ``compute``.
        kp: stiffness gain, 1/s^2, scalar or per row of ``[x y z rx ry rz]`` (world axes).
        kd: damping gain, 1/s, scalar or 6 (acceleration form; ``None`` in velocity form).
        mask: ``None`` (six rows), ``"position"``, ``"orientation"`` or 6 booleans, in the axes
            of ``reference``.
        reference: ``"world"`` (world-aligned axes at the frame origin) or ``"local"`` (the
            frame's axes): the axes of the rows.
        target: the target pose (4x4), or ``None`` until :meth:`set_target`.
        name: defaults to ``frame``.
        form: ``"acceleration"`` (000 eq. (29)-(30)) or ``"velocity"`` (003 eq. (3), (18);
            ``kp`` in 1/s).
    """

    order = 2

    def __init__(
        self,
        frame: str,
        kp,
        kd=None,
        mask=None,
        reference="world",
        target=None,
        name=None,
        form="acceleration",
    ):
        super().__init__(name if name is not None else str(frame))
        self.form = check_form(self.name, form)
        self.order = 2 if form == "acceleration" else 1
        if (kd is None) != (form == "velocity"):
            raise InputValueError(
                f"task {self.name!r}.kd: {'required' if kd is None else 'unused'} in {form} form"
            )
        if not isinstance(frame, str):
            raise RobotModelError(f"FrameTask frame: expected a frame name, got {frame!r}")
        if reference not in REFERENCES:
            raise InputValueError(f"FrameTask reference: {reference!r} is not one of {REFERENCES}")
        self.frame, self.reference = frame, reference
        self.kp = gain_vector(f"task {self.name!r}.kp", kp, 6)
        self.kd = np.zeros(6) if kd is None else gain_vector(f"task {self.name!r}.kd", kd, 6)
        self.mask = _mask(mask)
        self.rows = np.flatnonzero(self.mask)
        self.target: np.ndarray | None = None
        self.v_ref, self.a_ref = np.zeros(6), np.zeros(6)
        if target is not None:
            self.set_target(target)

    def set_target(self, pose, velocity=None, acceleration=None) -> None:
        """Target pose (4x4, world), and its twist ``[p_dot; omega]`` and its derivative (world
        axes, zero if ``None``): the ``p_ref, pd_ref, pdd_ref`` of 000 eq. (30)."""
        self.target = _rigid(f"task {self.name!r} target", pose).copy()
        self.v_ref = (
            np.zeros(6) if velocity is None else as_finite("velocity", velocity, shape=(6,))
        )
        self.a_ref = (
            np.zeros(6)
            if acceleration is None
            else as_finite("acceleration", acceleration, shape=(6,))
        )

    def set_target_position(self, position, velocity=None) -> None:
        """Move the target's origin to ``position`` (world) with the linear velocity
        ``velocity`` (zero if ``None``), keeping its orientation (the identity without a target
        yet) and its angular references: a point tracked along a path, set at every control
        period without re-checking a rotation (003 eq. (3), (18))."""
        if self.target is None:
            self.target = np.eye(4)
        self.target[:3, 3] = as_finite(f"task {self.name!r} position", position, shape=(3,))
        self.v_ref = self.v_ref.copy()  # a caller's array is never written
        self.v_ref[:3] = 0.0 if velocity is None else as_finite("velocity", velocity, shape=(3,))

    def set_target_from(self, robot: Robot, q) -> None:
        """Target the frame's pose at the configuration ``q``, at rest."""
        self.set_target(robot.frame_pose(q, self.frame))

    def error(self, robot: Robot, q) -> np.ndarray:
        """``e = [p_ref - p; log(R_ref R^T)]``, world axes (all six rows)."""
        if self.target is None:
            raise StateError(f"task {self.name!r}: no target; call set_target(pose) first")
        T = robot.frame_pose(q, self.frame)
        e_R = pin.log3(self.target[:3, :3] @ T[:3, :3].T)
        return np.concatenate([self.target[:3, 3] - T[:3, 3], e_R])

    def compute(self, robot: Robot, m: Measurement) -> Task:
        """``A = J[rows]``, ``b = (a_c - Jdot qd)[rows]`` (000 eq. (29)-(30)), acceleration form;
        :meth:`velocity_rows` in velocity form."""
        if self.form == "velocity":
            return self.velocity_rows(robot, m)
        e = self.error(robot, m.q)
        Jw = robot.frame_jacobian(m.q, self.frame, "world")
        drift_w = robot.frame_jdot_qd(m.q, m.qd, self.frame)
        a_c = self.a_ref + self.kd * (self.v_ref - Jw @ m.qd) + self.kp * e  # 000 eq. (30)
        if self.reference == "world":
            A, b = Jw, a_c - drift_w  # 000 eq. (29)
        else:  # the same equations in the frame's axes: R^T per 3-block
            R = robot.frame_pose(m.q, self.frame)[:3, :3]
            A = robot.frame_jacobian(m.q, self.frame, "local")
            r = a_c - drift_w
            b = np.concatenate([R.T @ r[:3], R.T @ r[3:]])
        return Task(A[self.rows], b[self.rows], self.name)

    def velocity_rows(self, robot: Robot, m: Measurement) -> Task:
        """Velocity form: ``A = J[rows]``, ``b = (v_ref + K_p e)[rows]`` (003 eq. (3), (18):
        ``pd_d = p_ref_dot + K_p (p_ref - l(q))``), world axes or the frame's."""
        e = self.error(robot, m.q)
        v_c = self.v_ref + self.kp * e  # 003 eq. (18)
        if self.reference == "world":
            A, b = robot.frame_jacobian(m.q, self.frame, "world"), v_c
        else:  # the same equations in the frame's axes: R^T per 3-block
            R = robot.frame_pose(m.q, self.frame)[:3, :3]
            A = robot.frame_jacobian(m.q, self.frame, "local")
            b = np.concatenate([R.T @ v_c[:3], R.T @ v_c[3:]])
        return Task(A[self.rows], b[self.rows], self.name)

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``d/dt (J qd) - J qdd`` of the rows: ``Jdot_w qd``, or its local reading; ``None``
        in velocity form (``J qd`` is ``dy/dt`` itself)."""
        if self.form == "velocity":
            return None
        if self.reference == "world":
            return robot.frame_jdot_qd(m.q, m.qd, self.frame)[self.rows]
        return velocity_drift_local(robot, m.q, m.qd, self.frame)[1][self.rows]

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """The pose about ``at`` (default ``m.q``): world ``[p; log(R R_at^T)]``, local
        ``[R_at^T p; log(R_at^T R)]``; its derivative in ``q`` at ``at`` is ``A``."""
        T = robot.frame_pose(m.q, self.frame)
        T0 = robot.frame_pose(m.q if at is None else at, self.frame)
        R, R0 = T[:3, :3], T0[:3, :3]
        if self.reference == "world":
            y = np.concatenate([T[:3, 3], pin.log3(R @ R0.T)])
        else:
            y = np.concatenate([R0.T @ T[:3, 3], pin.log3(R0.T @ R)])
        return y[self.rows]

    def _fields(self) -> str:
        rows = "".join("xyzXYZ"[i] for i in self.rows)
        return (
            f"frame={self.frame!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()}, rows={rows!r}, "
            f"reference={self.reference!r}, target={'set' if self.target is not None else None}"
            + (f", form={self.form!r}" if self.form != "acceleration" else "")
        )


class PostureTask(TaskBase):
    """Joint posture, 000 eq. (31): ``I qdd = K_p (q_t - q) - K_d qd`` (acceleration form).

    Args:
        kp: 1/s^2, scalar or per joint.
        kd: 1/s, scalar or per joint.
        target: the posture ``q_t``; ``None``: the robot's ``q_home``.
        name: defaults to ``"posture"``.
    """

    order = 2

    def __init__(self, kp, kd, target=None, name="posture"):
        super().__init__(name)
        self.kp = gain_vector(f"task {name!r}.kp", kp)
        self.kd = gain_vector(f"task {name!r}.kd", kd)
        self.target = None if target is None else as_finite(f"task {name!r}.target", target, ndim=1)

    def set_target(self, q) -> None:
        self.target = as_finite(f"task {self.name!r}.target", q, ndim=1)

    def _target(self, robot: Robot) -> np.ndarray:
        q_t = robot.q_home if self.target is None else self.target
        if q_t.shape != (robot.n,):
            raise ShapeError(f"task {self.name!r}.target", f"({robot.n},)", q_t.shape)
        for g in (self.kp, self.kd):
            if g.ndim == 1 and g.shape != (robot.n,):
                raise ShapeError(f"task {self.name!r} gains", f"() or ({robot.n},)", g.shape)
        return q_t

    def compute(self, robot: Robot, m: Measurement) -> Task:
        b = self.kp * (self._target(robot) - m.q) - self.kd * m.qd  # 000 eq. (31)
        return Task(np.eye(robot.n), b, self.name)

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray:
        return np.zeros(robot.n)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        return m.q.copy()

    def _fields(self) -> str:
        target = "home" if self.target is None else "set"
        return f"kp={self.kp.tolist()}, kd={self.kd.tolist()}, target={target}"
