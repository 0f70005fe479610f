"""A frame's pose as an equality task of order 2, in acceleration form (of order 1 in velocity
form).

:class:`FrameTask`, the tracking level of 000 eq. (29)-(30). By default (``orientation="log"``)
with the log-map orientation error and the geometric Jacobian instead of the paper's
roll-pitch-yaw and analytic Jacobian:

- pose error, world axes: ``e = [p_ref - p; log(R_ref R^T)]`` (``log`` the rotation vector of
  the SO(3) log map, so that ``R_ref = exp([e_R]x) R``);
- PD with feed-forward (000 eq. (30)): ``a_c = a_ref + K_d (v_ref - v) + K_p e`` with the twist
  ``v = J_w qd = [p_dot; omega]`` of the world-aligned Jacobian ``J_w``;
- rows (000 eq. (29)): ``J_w qdd = a_c - Jdot_w qd``, the exact drift from Pinocchio
  (:meth:`stc.robot.Robot.frame_jdot_qd`); with ``reference="local"`` the same six equations
  rotated into the frame's axes, ``J_l qdd = R^T (a_c - Jdot_w qd)`` (``J_l = R^T J_w`` per
  3-block), whose drift is the exact ``d/dt(J_l qd) - J_l qdd`` (:meth:`FrameTask.drift`).

The papers' readings, as options (:mod:`stc.tasks.pose`):

- ``orientation="rpy"``: the pose ``p = [x y z roll pitch yaw]``, ``e = p_ref - p`` with the
  angles wrapped, rows with the analytic Jacobian ``J`` (000 eq. (29), 002 eq. (19), (23));
- ``drift="backward"``: ``Jdot`` by a backward difference of ``J`` (000 pseudo-code line 6);
  ``drift="switching"``: ``b = a_c + sign(e_dot + (K_p/K_d) e) u+`` instead of ``a_c - Jdot qd``
  (002 eq. (19), (23); ``e_dot = v_ref - J qd``);
- ``target_rates="backward"``: ``v_ref``, ``a_ref`` from successive targets by backward
  differences, once per ``compute`` (000 pseudo-code lines 4-5).

The mask then selects rows in those axes (``"position"``: 0-2, ``"orientation"``: 3-5; with
``"rpy"`` e.g. ``[0, 0, 0, 1, 1, 0]``, roll and pitch: 002's ``M_2``). Near the target
``d/dt e_R = omega_ref - omega`` to first order, so the error dynamics are
``e_dd + K_d e_d + K_p e = 0`` there.

With ``form="velocity"`` (the kinematic controller of 003, eq. (3), (18)) the unknown is ``qd``
and the rows are ``J qd = v_ref + K_p e`` (:meth:`FrameTask.velocity_rows`), in the axes of
``reference``; near the target ``e_d + K_p e = 0``. It takes the log orientation, the exact
(absent) drift and given target rates only.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from stc.errors import InputValueError, RobotModelError, StateError
from stc.filters import BackwardDifference
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.rotations import is_rotation, wrap_angle
from stc.tasks.base import (
    TaskBase,
    check_form,
    gain_vector,
    positive_number,
    velocity_drift_local,
)
from stc.tasks.pose import ORIENTATIONS, PoseDifference, rpy_about, rpy_drift
from stc.tasks.structure import Structural
from stc.validate import as_finite

MASKS = {"position": (True,) * 3 + (False,) * 3, "orientation": (False,) * 3 + (True,) * 3}
REFERENCES = ("world", "local")
DRIFTS = ("exact", "backward", "switching")
TARGET_RATES = ("given", "backward")
#: the switching drift's sliding variable ``e_dot + K_p/K_d e`` counts as zero within this (m/s,
#: rad/s): at a target equal to the pose (002's first automatic tick) it is 0 to rounding, and
#: its sign there is the rounding's, not the model's (the compiled rows and Pinocchio differ)
SIGN_ZERO = 1e-12


def _no_rate() -> np.ndarray:
    """A rate not given: ``-0.0``, the additive identity of IEEE floats (``-0.0 + x == x`` for
    every ``x``, ``+0.0 + -0.0`` is ``+0.0``), so that an absent ``v_ref`` or ``a_ref`` adds
    nothing to eq. (30), bit for bit, down to the sign of a zero."""
    return np.full(6, -0.0)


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


def _rigid(field: str, T, checked: bytes | None = None) -> tuple[np.ndarray, bytes]:
    """``T`` checked as a finite rigid transform, and its rotation block's bytes. A rotation
    block of the same bytes as ``checked`` (one that passed before) is not checked again: a
    trajectory's targets share one orientation, and ``is_rotation`` is most of the cost."""
    T = as_finite(field, T, shape=(4, 4))
    R = T[:3, :3].tobytes()
    if R != checked and not is_rotation(T[:3, :3]):
        raise InputValueError(f"{field}: the rotation block is not a rotation matrix")
    if T[3].tolist() != [0.0, 0.0, 0.0, 1.0]:  # == as np.array_equal: -0.0 == 0.0
        raise InputValueError(f"{field}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    return T, R


class FrameTask(TaskBase):
    """Pose of a frame by PD in acceleration form (module docstring; 000 eq. (29)-(30)).

    Args:
        frame: a frame of the robot (``robot.frames``), checked at the first ``compute``.
        kp: stiffness gain, 1/s^2, scalar or per row of ``[x y z rx ry rz]`` (world axes; with
            ``"rpy"``, of ``[x y z roll pitch yaw]``).
        kd: damping gain, 1/s, scalar or 6 (``> 0`` with ``drift="switching"``); acceleration
            form only (``None`` in velocity form).
        mask: ``None`` (six rows), ``"position"``, ``"orientation"`` or 6 booleans, in the axes
            of ``reference`` (or the coordinates of ``"rpy"``).
        reference: ``"world"`` (world-aligned axes at the frame origin) or ``"local"`` (the
            frame's axes): the axes of the rows; ``"local"`` only with ``"log"`` and the exact
            drift.
        target: the target pose (4x4; with ``"rpy"`` the 6-vector), or ``None`` until
            :meth:`set_target`.
        name: defaults to ``frame``.
        orientation: ``"log"`` (default) or ``"rpy"`` (the papers' pose vector).
        drift: ``"exact"`` (default, Pinocchio), ``"backward"`` (000 pseudo-code line 6) or
            ``"switching"`` (002 eq. (19), (23), with ``u_plus``).
        u_plus: the switching gain, scalar or 6 (``>= 0``), for ``drift="switching"``.
        target_rates: ``"given"`` (default: :meth:`set_target`'s velocity and acceleration)
            or ``"backward"`` (differenced from successive targets, 000 pseudo-code lines 4-5).
        Ts: s, the period of the backward differences (``drift`` or ``target_rates``).
        form: ``"acceleration"`` (000 eq. (29)-(30)) or ``"velocity"`` (003 eq. (3), (18);
            ``kp`` in 1/s).
    """

    order = 2
    # what a compiled graph bakes in (stc.tasks.structure)
    frame = Structural()
    rows = Structural()
    reference = Structural()
    orientation = Structural()
    drift_mode = Structural()
    target_rates = Structural()

    def __init__(
        self,
        frame: str,
        kp,
        kd=None,
        mask=None,
        reference="world",
        target=None,
        name=None,
        *,
        orientation="log",
        drift="exact",
        u_plus=None,
        target_rates="given",
        Ts=None,
        form="acceleration",
    ):
        super().__init__(name if name is not None else str(frame))
        self.form = check_form(self.name, form)
        self.order = 2 if form == "acceleration" else 1
        if (kd is None) != (form == "velocity"):
            raise InputValueError(
                f"task {self.name!r}.kd: {'required' if kd is None else 'unused'} in {form} form"
            )
        if form == "velocity" and (orientation, drift, target_rates) != ("log", "exact", "given"):
            raise InputValueError(
                f"task {self.name!r}: velocity form takes orientation='log', drift='exact' and "
                f"target_rates='given', got {orientation!r}, {drift!r}, {target_rates!r}"
            )
        if not isinstance(frame, str):
            raise RobotModelError(f"FrameTask frame: expected a frame name, got {frame!r}")
        for key, value, valid in (
            ("reference", reference, REFERENCES),
            ("orientation", orientation, ORIENTATIONS),
            ("drift", drift, DRIFTS),
            ("target_rates", target_rates, TARGET_RATES),
        ):
            if value not in valid:
                raise InputValueError(f"FrameTask {key}: {value!r} is not one of {valid}")
        if reference == "local" and (orientation, drift) != ("log", "exact"):
            raise InputValueError(
                f"FrameTask reference: 'local' needs orientation='log' and drift='exact', "
                f"got {orientation!r} and {drift!r}"
            )
        self.frame, self.reference = frame, reference
        self.orientation, self.drift_mode, self.target_rates = orientation, drift, target_rates
        self.kp = gain_vector(f"task {self.name!r}.kp", kp, 6)
        self.kd = (
            np.zeros(6)
            if kd is None
            else gain_vector(f"task {self.name!r}.kd", kd, 6, positive=drift == "switching")
        )
        self.u_plus = None
        if drift == "switching":
            if u_plus is None:
                raise InputValueError(f"task {self.name!r}.u_plus: drift='switching' needs it")
            self.u_plus = gain_vector(f"task {self.name!r}.u_plus", u_plus, 6)
        elif u_plus is not None:
            raise InputValueError(f"task {self.name!r}.u_plus: only with drift='switching'")
        backward = drift == "backward" or target_rates == "backward"
        if backward:
            if Ts is None:
                raise InputValueError(f"task {self.name!r}.Ts: the backward differences need it")
            Ts = positive_number(f"task {self.name!r}.Ts", Ts)
        self.Ts = Ts
        # the derivative memory the task owns (reset() clears it)
        self.d_J = BackwardDifference(Ts) if drift == "backward" else None  # line 6
        rates = target_rates == "backward"
        self.d_ref = PoseDifference(Ts, orientation) if rates else None  # line 4
        self.dd_ref = BackwardDifference(Ts) if rates else None  # line 5
        self._advanced: Measurement | None = None  # the measurement the rates were taken at
        self.mask = _mask(mask)
        self.rows = np.flatnonzero(self.mask)
        self.target: np.ndarray | None = None
        self._checked_rotation: bytes | None = None  # of the last target (_rigid)
        self.v_ref, self.a_ref = _no_rate(), _no_rate()
        self.pose: np.ndarray | None = None  # the last compute's pose (4x4 or 6) and error
        self.e: np.ndarray | None = None
        self.last_drift: np.ndarray | None = None  # what b carried instead of - Jdot qd
        if target is not None:
            self.set_target(target)

    def set_target(self, pose, velocity=None, acceleration=None) -> None:
        """Target pose (4x4, world; with ``"rpy"`` the 6-vector ``[x y z roll pitch yaw]``),
        and its rate and the rate's derivative (6-vectors: the twist ``[p_dot; omega]``, world
        axes, or ``d/dt [x y z roll pitch yaw]``; zero if ``None``): the ``p_ref, pd_ref,
        pdd_ref`` of 000 eq. (30). With ``target_rates="backward"`` the rates are not given:
        :meth:`compute` differences the targets."""
        field = f"task {self.name!r} target"
        backward = self.target_rates == "backward"
        if backward and (velocity is not None or acceleration is not None):
            raise InputValueError(
                f"task {self.name!r}: target_rates='backward' derives the velocity and "
                "acceleration; give only the pose"
            )
        if self.orientation == "rpy":
            self.target = as_finite(field, pose, shape=(6,)).copy()
        else:
            T, self._checked_rotation = _rigid(field, pose, self._checked_rotation)
            self.target = T.copy()
        if backward:
            return
        self.v_ref = _no_rate() if velocity is None else as_finite("velocity", velocity, shape=(6,))
        self.a_ref = (
            _no_rate()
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
        if self.orientation == "rpy":
            self.set_target(robot.pose(q, self.frame))
        else:
            self.set_target(robot.frame_pose(q, self.frame))

    def _target(self) -> np.ndarray:
        if self.target is None:
            raise StateError(f"task {self.name!r}: no target; call set_target(pose) first")
        return self.target

    def _pose_error(self, pose: np.ndarray) -> np.ndarray:
        target = self._target()
        if self.orientation == "rpy":
            e = target - pose
            e[3:] = wrap_angle(e[3:])  # roll near +-pi: compare angles, not numbers
            return e
        e_R = pin.log3(target[:3, :3] @ pose[:3, :3].T)
        return np.concatenate([target[:3, 3] - pose[:3, 3], e_R])

    def error(self, robot: Robot, q) -> np.ndarray:
        """``e = [p_ref - p; log(R_ref R^T)]``, world axes; with ``"rpy"`` ``p_ref - p``, the
        angles wrapped (all six rows)."""
        self._target()
        if self.orientation == "rpy":
            return self._pose_error(robot.pose(q, self.frame))
        return self._pose_error(robot.frame_pose(q, self.frame))

    def compute(self, robot: Robot, m: Measurement) -> Task:
        """``A = J[rows]``, ``b = (a_c - Jdot qd)[rows]`` (000 eq. (29)-(30)), acceleration form
        (``b = (a_c + sign(e_dot + K_p/K_d e) u+)[rows]`` with the switching drift);
        :meth:`velocity_rows` in velocity form."""
        if self.form == "velocity":
            return self.velocity_rows(robot, m)
        self.advance(m)
        return self.rows_from_state(robot, m)

    def advance(self, m: Measurement) -> None:
        """The tick's state update: with ``target_rates="backward"``, ``v_ref`` and ``a_ref``
        from the targets (000 pseudo-code lines 4-5), once per measurement ``m`` (a second call
        with the same ``m`` changes nothing: a controller that reads the rates before the rows,
        as 002's does, calls it first). Nothing to do otherwise."""
        self._target()
        if self.d_ref is None or self.dd_ref is None or m is self._advanced:
            return
        self._advanced = m
        self.v_ref = self.d_ref.update(self.target)  # 000 pseudo-code line 4
        self.a_ref = self.dd_ref.update(self.v_ref)  # 000 pseudo-code line 5

    def rows_from_state(self, robot: Robot, m: Measurement) -> Task:
        """The acceleration-form rows of :meth:`compute` for the rates of the last
        :meth:`advance` (no update of the target rates)."""
        self._target()
        if self.orientation == "rpy":
            J, pose = robot.frame_state(m.q, self.frame)[1:]  # analytic Jacobian, rpy pose
        else:
            J, pose = (
                robot.frame_jacobian(m.q, self.frame, "world"),
                robot.frame_pose(m.q, self.frame),
            )
        e = self._pose_error(pose)
        self.pose, self.e = pose, e
        e_dot = self.v_ref - J @ m.qd
        a_c = self.a_ref + self.kd * e_dot + self.kp * e  # 000 eq. (30)
        if self.u_plus is not None:  # 002 eq. (19), (23): the switching term for - Jdot qd
            s_ = e_dot + self.kp / self.kd * e  # 002 eq. (19), (23): sign(s) u+
            sw = np.where(np.abs(s_) <= SIGN_ZERO, 0.0, np.sign(s_)) * self.u_plus
            self.last_drift = -sw
            return Task(J[self.rows], (a_c + sw)[self.rows], self.name)
        if self.d_J is not None:
            drift = self.d_J.update(J) @ m.qd  # 000 pseudo-code line 6
        elif self.orientation == "rpy":
            drift = rpy_drift(robot, m.q, m.qd, self.frame, pose)
        else:
            drift = robot.frame_jdot_qd(m.q, m.qd, self.frame)
        self.last_drift = drift
        if self.reference == "world":
            A, b = J, a_c - drift  # 000 eq. (29)
        else:  # the same equations in the frame's axes: R^T per 3-block
            R = pose[:3, :3]
            A = robot.frame_jacobian(m.q, self.frame, "local")
            r = a_c - drift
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
        """``d/dt (J qd) - J qdd`` of the rows: ``Jdot_w qd``, its local reading, or that of the
        analytic Jacobian (``"rpy"``). For the backward and switching drifts, the term the last
        :meth:`compute` put in ``b`` in its place (``b = a_c - drift``). ``None`` in velocity
        form (``J qd`` is ``dy/dt`` itself)."""
        if self.form == "velocity":
            return None
        if self.drift_mode != "exact":
            if self.last_drift is None:
                raise StateError(f"task {self.name!r}: drift {self.drift_mode!r} before compute")
            return self.last_drift[self.rows]
        if self.orientation == "rpy":
            pose = robot.pose(m.q, self.frame)
            return rpy_drift(robot, m.q, m.qd, self.frame, pose)[self.rows]
        if self.reference == "world":
            return robot.frame_jdot_qd(m.q, m.qd, self.frame)[self.rows]
        return velocity_drift_local(robot, m.q, m.qd, self.frame)[1][self.rows]

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """The pose about ``at`` (default ``m.q``): world ``[p; log(R R_at^T)]``, local
        ``[R_at^T p; log(R_at^T R)]``, rpy ``[p; rpy]`` with the angles within pi of those at
        ``at``; its derivative in ``q`` at ``at`` is ``A``."""
        if self.orientation == "rpy":
            at_pose = robot.pose(m.q if at is None else at, self.frame)
            return rpy_about(robot.pose(m.q, self.frame), at_pose)[self.rows]
        T = robot.frame_pose(m.q, self.frame)
        T0 = robot.frame_pose(m.q if at is None else at, self.frame)
        R, R0 = T[:3, :3], T0[:3, :3]
        if self.reference == "world":
            y = np.concatenate([T[:3, 3], pin.log3(R @ R0.T)])
        else:
            y = np.concatenate([R0.T @ T[:3, 3], pin.log3(R0.T @ R)])
        return y[self.rows]

    def reset(self) -> None:
        """Forget the derivative memory (the backward differences of ``J`` and the target)."""
        for f in (self.d_J, self.d_ref, self.dd_ref):
            if f is not None:
                f.reset()
        self._advanced = None
        if self.target_rates == "backward":
            self.v_ref, self.a_ref = _no_rate(), _no_rate()
        self.last_drift = None

    def _fields(self) -> str:
        axes = "xyzRPY" if self.orientation == "rpy" else "xyzXYZ"
        rows = "".join(axes[i] for i in self.rows)
        extra = "".join(
            f", {k}={v!r}"
            for k, v, default in (
                ("orientation", self.orientation, "log"),
                ("drift", self.drift_mode, "exact"),
                ("target_rates", self.target_rates, "given"),
                ("form", self.form, "acceleration"),
            )
            if v != default
        )
        return (
            f"frame={self.frame!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()}, rows={rows!r}, "
            f"reference={self.reference!r}, target={'set' if self.target is not None else None}"
            + extra
        )
