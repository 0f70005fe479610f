"""Sliding-mode tasks of order 1 from the papers, in acceleration form (``x = qdd``).

- :class:`ForceTask`: the equality SMC force level of 000 (Level 1, eq. (22)-(28)):
  ``sigma = F[rows] - F_ref`` (eq. (23)-(25)), ``phi = sigma + K_c dsigma/dt`` (eq. (22), a
  backward difference), rows ``-K_c H J_n qdd = -g o sign(phi)`` (eq. (27)) with the gain ``g``
  of a law of :mod:`stc.gains` (eq. (13)-(17)), ``J_n`` the frame's local Jacobian, ``H`` the row
  selection (eq. (26)). The sign: stc's wrench is what the environment exerts on the tool, so
  the folded stiffness ``K_s`` of eq. (28) is negative (``stc.papers.p000_polishing``).
- :class:`ApproachTask`: 002's approach speed limit (eq. (10)-(11), (18)), a switching row.
- :class:`BoundaryTask`: 002's superellipse boundary fixed to the workpiece (eq. (12)-(15),
  (18)), a switching row.
- :class:`PlaneTask`: half-spaces ``n_k^T p <= c_k`` on a frame's origin, 003's canvas planes
  (eq. (32)-(35)) in the form of 003 eq. (25): ``phi_k = sigma_k + K n_k^T J_v qd``, switching
  rows ``K n_k^T J_v qdd = -u+`` (002 eq. (17)); in velocity form ``phi_k <= 0`` on the
  commanded ``qd``, ``K n_k^T J_v qd <= -sigma_k`` (003 eq. (17), :mod:`stc.tasks.velocity`).

The maths is :mod:`stc.tasks.geometry`'s (which the 002 controller uses too).

``switching="discrete"`` (all three; docs/discrete-switching.md) poses the row's condition for
the next sample instead, ``phi + Ts (L_f phi + L_g phi qdd) <= -margin``, as an inequality row
present at every tick (:func:`stc.smc.next_sample_task`), with ``L_f phi`` the drift of
``d phi / dt`` at ``qdd = 0`` (:meth:`TaskBase.drift`; ``a_0 = Jdot_v qd``, the tool's
acceleration at ``qdd = 0``, :meth:`stc.robot.Robot.frame_jdot_qd`):

- approach (002 eq. (10)-(11) differentiated, ``n`` held over the tick as the workpiece is, 002
  section 3.2): ``d phi_d / dt = -d_dot + K_d1 n^T (J_v qdd + a_0)``, so
  ``L_f phi_d = -d_dot + K_d1 n^T a_0``;
- boundary (002 eq. (12), (14) differentiated, the workpiece still): ``sigma_b_ddot =
  v_w^T Hess v_w + C^T R_w^T (J_v qdd + a_0)`` (``v_w = R_w^T J_v qd``, ``Hess`` of eq. (13),
  :func:`stc.tasks.geometry.superellipse_hessian`, which needs ``m >= 2``), so
  ``L_f phi_b = sigma_b_dot + K_b1 (v_w^T Hess v_w + C^T R_w^T a_0)``;
- planes (003 eq. (25) differentiated, constant normals): ``L_f phi_k = n_k^T J_v qd +
  K n_k^T a_0``; in velocity form the rows of :func:`stc.tasks.velocity.next_sample_velocity_task`
  with ``d sigma_k / dq = n_k^T J_v``: ``(K + Ts) n_k^T J_v qd <= -sigma_k - margin``.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from stc.errors import InputTypeError, InputValueError, StateError
from stc.filters import BackwardDifference
from stc.gains import SwitchingGain
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.rotations import quat_matrix
from stc.smc import equality_smc_task, inequality_smc_task, next_sample_task
from stc.tasks.base import (
    TaskBase,
    check_activation,
    check_form,
    check_switching,
    gain_vector,
    positive_number,
    required_gain,
)
from stc.tasks.geometry import (
    PC_GRAD,
    ConstraintRow,
    approach_constraint,
    boundary_constraint,
    superellipse,
    superellipse_hessian,
)
from stc.tasks.structure import Structural
from stc.tasks.velocity import next_sample_velocity_task, velocity_constraint_task
from stc.validate import as_finite

H_ROWS_000 = (2, 3, 4)  # 000 eq. (26): F_z, tau_alpha, tau_beta of [F; tau], z, wx, wy of [v; w]


def _extra(task: str, m: Measurement, key: str) -> np.ndarray:
    if key not in m.extras:
        raise InputValueError(
            f"task {task!r} needs the measurement extra {key!r}; got {sorted(m.extras)}"
        )
    return m.extras[key]


class ForceTask(TaskBase):
    """000's Level 1: equality SMC on wrench rows (module docstring; 000 eq. (22)-(28)).

    Args:
        rows: indices into the wrench ``[F; tau]`` (and the twist ``[v; w]``) of ``frame``,
            000's ``H`` (eq. (26)): ``(2, 3, 4)``.
        target: ``F_ref`` per row (N, N m), e.g. ``[-15, 0, 0]``.
        gain_law: a :class:`stc.gains.SwitchingGain` with one weight per row; its ``Ts`` is the
            period of the backward difference.
        Kc: s, per row or scalar, ``> 0`` (eq. (22)).
        frame: the frame of the wrench (the F/T sensor's tool frame).
        name: defaults to ``"force"``.
    """

    order = 1
    frame = Structural()  # what a compiled graph bakes in (stc.tasks.structure)
    rows = Structural()

    def __init__(
        self, rows=H_ROWS_000, target=0.0, gain_law=None, Kc=0.15, frame="tool", name="force"
    ):
        super().__init__(name)
        try:
            self.rows = np.array([int(r) for r in rows], dtype=int)
        except (TypeError, ValueError):
            raise InputTypeError(
                f"task {name!r}.rows: expected wrench indices, got {rows!r}"
            ) from None
        if (
            not self.rows.size
            or len(set(self.rows.tolist())) != self.rows.size
            or not ((self.rows >= 0) & (self.rows < 6)).all()
        ):
            raise InputValueError(f"task {name!r}.rows: distinct indices in 0..5, got {rows!r}")
        k = self.rows.size
        t = as_finite(f"task {name!r}.target", target)
        self.target = np.broadcast_to(t, (k,)).copy() if t.ndim == 0 else t
        if self.target.shape != (k,):
            raise InputValueError(f"task {name!r}.target: needs {k} values, got {target!r}")
        if not isinstance(gain_law, SwitchingGain):
            raise InputTypeError(
                f"task {name!r}.gain_law: expected a stc.gains.SwitchingGain, "
                f"got {type(gain_law).__name__}"
            )
        if gain_law.rows != k:
            raise InputValueError(f"task {name!r}.gain_law: has {gain_law.rows} rows, the task {k}")
        self.gain_law = gain_law
        self.Kc = np.broadcast_to(
            gain_vector(f"task {name!r}.Kc", Kc, k, positive=True), (k,)
        ).copy()
        self.frame = frame
        self.d_sigma = BackwardDifference(gain_law.Ts)  # 000 pseudo-code line 7
        self.phi = np.zeros(k)  # the last compute's phi, sigma and gain g, for a log
        self.sigma = np.zeros(k)
        self.gain = np.zeros(k)

    def reset(self) -> None:
        self.d_sigma.reset()
        self.gain_law.reset()

    def advance(self, m: Measurement) -> np.ndarray:
        """This tick's state update: ``sigma``, ``phi`` and the switching gain ``g`` (kept in
        ``gain`` and returned), without the rows; the compiled tick (stc.codegen) runs it
        in Python and computes the rows from ``phi`` and ``g``."""
        if m.wrench is None:
            raise InputValueError(f"task {self.name!r} needs the F/T wrench (000 eq. (23)-(25))")
        self.sigma = m.wrench[self.rows] - self.target  # 000 eq. (23)-(25)
        self.phi = self.sigma + self.Kc * self.d_sigma.update(self.sigma)  # 000 eq. (22)
        self.gain = self.gain_law.update(self.phi)  # 000 eq. (13)-(17)
        return self.gain

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self.advance(m)
        return self.rows_from_state(robot, m)

    def rows_from_state(self, robot: Robot, m: Measurement) -> Task:
        """The rows of the ``phi`` and ``g`` of the last :meth:`advance` (no state update)."""
        Jn = robot.frame_jacobian(m.q, self.frame, "local")
        A = -self.Kc[:, None] * Jn[self.rows]  # 000 eq. (27), sign: module docstring
        return equality_smc_task(A, self.phi, self.gain, self.name)  # 000 eq. (27)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """The part of ``phi`` that ``qd`` moves, under the contact model of 000 eq. (28) with
        ``K_s`` folded into the gain (``F`` rate ``= -K_s J_n qd``): ``-K_c (J_n qd)[rows]``."""
        return -self.Kc * (robot.frame_jacobian(m.q, self.frame, "local") @ m.qd)[self.rows]

    def _fields(self) -> str:
        return (
            f"rows={self.rows.tolist()}, target={self.target.tolist()}, Kc={self.Kc.tolist()}, "
            f"law={self.gain_law.p.law!r}, frame={self.frame!r}"
        )


#: how the tasks of 002's Level 1 take ``J_v``, the linear rows of the tool's Jacobian (world axes)
JACOBIANS = ("world", "analytic")


class _OneSwitchingRow(TaskBase):
    """A task of one 002-style switching row: ``_row`` gives its constraint (``phi`` and
    ``Lg_phi``), ``compute`` the row ``Lg_phi qdd = -u+`` while ``phi > 0``. The last
    :class:`stc.tasks.geometry.ConstraintRow` is :attr:`row` (its ``value`` and ``rate``, for a
    log).

    ``J_v`` (``jacobian``): ``"world"``, Pinocchio's world-aligned frame Jacobian; ``"analytic"``,
    the top three rows of the analytic Jacobian ``J = T J_n`` (``R`` times the local linear
    rows), as 002 takes it (Table 1, line 4). The same matrix up to rounding.
    """

    order = 1
    u_plus: float
    frame: str

    def __init__(self, name: str, jacobian: str, switching="paper", switching_margin=0.0, Ts=None):
        super().__init__(name)
        self.switching, self.switching_margin, self.Ts = check_switching(
            name, switching, switching_margin, Ts
        )
        if jacobian not in JACOBIANS:
            raise InputValueError(f"task {name!r}.jacobian: {jacobian!r} is not one of {JACOBIANS}")
        self.jacobian = jacobian
        self.phi = -np.inf
        self._last: ConstraintRow | None = None

    @property
    def row(self) -> ConstraintRow:
        """The constraint of the last :meth:`compute` (``phi``, ``Lg_phi``, ``value``, ``rate``)."""
        if self._last is None:
            raise StateError(f"task {self.name!r}: no row before the first compute")
        return self._last

    def _Jv(self, robot: Robot, q: np.ndarray) -> np.ndarray:
        if self.jacobian == "analytic":
            return robot.frame_state(q, self.frame)[1][:3]
        return robot.frame_jacobian(q, self.frame, "world")[:3]

    @abstractmethod
    def _row(self, robot: Robot, m: Measurement) -> ConstraintRow: ...

    @abstractmethod
    def _Lf_phi(self, robot: Robot, m: Measurement, row: ConstraintRow) -> float:
        """``L_f phi``: ``d phi / dt`` at ``qdd = 0`` (module docstring)."""

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``[L_f phi]`` in discrete switching (the rows' ``b`` subtracts it), else ``None``."""
        if self.switching != "discrete":
            return None
        return np.array([self._Lf_phi(robot, m, self._row(robot, m))])

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self._last = row = self._row(robot, m)
        self.phi = row.phi
        if self.switching == "discrete":
            assert self.Ts is not None  # check_switching
            Lf = self._Lf_phi(robot, m, row)
            return next_sample_task(
                row.Lg_phi[None], [row.phi], [Lf], self.Ts, self.switching_margin, self.name
            )  # phi one tick ahead, module docstring
        return inequality_smc_task(
            row.Lg_phi[None], [row.phi], self.u_plus, self.name
        )  # 002 eq. (17)-(18)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        return np.array([self._row(robot, m).phi])


class ApproachTask(_OneSwitchingRow):
    """002's approach constraint (002 eq. (10)-(11), (18)): one switching row.

    ``phi_d = eps_d - d - K_d1 d_dot``, ``d_dot = -n^T J_v qd``; row ``K_d1 n^T J_v qdd = -u+``
    while ``phi_d > 0``. ``d`` and ``n`` (unit, tool tip towards the surface, world) are read
    from the measurement's extras ``distance`` and ``normal``.

    Args:
        eps_d: security margin, m (> 0).
        K_d1: s (> 0); the allowed approach speed is ``(d - eps_d) / K_d1``.
        u_plus: the row's gain (>= 0).
        frame: the tool tip.
        distance: the extra holding ``d``.
        normal: the extra holding ``n``.
        jacobian: ``"world"`` or ``"analytic"``, how ``J_v`` is taken (:data:`JACOBIANS`).
        name: defaults to ``"approach"``.
        switching: ``"paper"`` (the switched row) or ``"discrete"`` (module docstring).
        switching_margin: m, ``>= 0``, discrete: ``phi_next <= -switching_margin``.
        Ts: s, the sample period, discrete only.
    """

    def __init__(
        self,
        eps_d,
        K_d1,
        u_plus,
        frame="tool",
        distance="d_true",
        normal="n_true",
        jacobian="world",
        name="approach",
        switching="paper",
        switching_margin=0.0,
        Ts=None,
    ):
        super().__init__(name, jacobian, switching, switching_margin, Ts)
        self.eps_d = positive_number(f"task {name!r}.eps_d", eps_d)
        self.K_d1 = positive_number(f"task {name!r}.K_d1", K_d1)
        self.u_plus = positive_number(f"task {name!r}.u_plus", u_plus, allow_zero=True)
        self.frame, self.distance, self.normal = frame, distance, normal

    def _row(self, robot: Robot, m: Measurement) -> ConstraintRow:
        d = float(np.ravel(_extra(self.name, m, self.distance))[0])
        n = _extra(self.name, m, self.normal)
        Jv = self._Jv(robot, m.q)
        return approach_constraint(d, n, Jv, m.qd, self.eps_d, self.K_d1)  # 002 eq. (10)-(11)

    def _Lf_phi(self, robot: Robot, m: Measurement, row: ConstraintRow) -> float:
        n = _extra(self.name, m, self.normal)
        a0 = robot.frame_jdot_qd(m.q, m.qd, self.frame)[:3]
        return row.rate + self.K_d1 * float(n @ a0)  # 002 eq. (10)-(11) differentiated

    def _fields(self) -> str:
        return f"eps_d={self.eps_d}, K_d1={self.K_d1}, u_plus={self.u_plus}, frame={self.frame!r}"


class BoundaryTask(_OneSwitchingRow):
    """002's superellipse boundary (002 eq. (12)-(15), (18)): one switching row.

    ``phi_b = sigma_b + K_b1 C^T R_w^T J_v qd``; row ``K_b1 C^T R_w^T J_v qdd = -u+`` while
    ``phi_b > 0``. The workpiece pose is the extra ``workpiece`` (position, quaternion
    ``w x y z``: 002's ``panel_pose``) or, if given, the fixed ``R_w, o_w``.

    Args:
        center: ``p_c`` in the workpiece frame, m.
        axes: ``(W, H, M)``, the semi-axes, m (> 0).
        m: exponent (> 1; 002: 4).
        K_b1: s (> 0).
        u_plus: the row's gain (>= 0).
        frame: the tool tip.
        workpiece: the extra holding the workpiece pose.
        R_w: a fixed workpiece orientation instead of the extra (with ``o_w``).
        o_w: a fixed workpiece origin instead of the extra (with ``R_w``).
        jacobian: ``"world"`` or ``"analytic"``, how ``J_v`` is taken (:data:`JACOBIANS`).
        name: defaults to ``"boundary"``.
        switching: ``"paper"`` (the switched row) or ``"discrete"`` (module docstring;
            needs ``m >= 2``).
        switching_margin: ``>= 0`` (``phi_b`` is dimensionless), discrete only.
        Ts: s, the sample period, discrete only.
    """

    def __init__(
        self,
        center,
        axes,
        m,
        K_b1,
        u_plus,
        frame="tool",
        workpiece="panel_pose",
        R_w=None,
        o_w=None,
        jacobian="world",
        name="boundary",
        switching="paper",
        switching_margin=0.0,
        Ts=None,
    ):
        super().__init__(name, jacobian, switching, switching_margin, Ts)
        self.center = as_finite(f"task {name!r}.center", center, shape=(3,))
        self.axes = gain_vector(f"task {name!r}.axes", axes, 3, positive=True)
        if self.axes.shape != (3,):
            raise InputValueError(f"task {name!r}.axes: needs 3 semi-axes, got {axes!r}")
        self.m = positive_number(f"task {name!r}.m", m)
        if not self.m > 1:
            raise InputValueError(f"task {name!r}.m: the exponent must be > 1, got {m!r}")
        if self.switching == "discrete" and self.m < 2:  # the Hessian of eq. (13) is unbounded
            raise InputValueError(
                f"task {name!r}.m: switching='discrete' needs m >= 2 (sigma_b's curvature), "
                f"got {m!r}"
            )
        self.K_b1 = positive_number(f"task {name!r}.K_b1", K_b1)
        self.u_plus = positive_number(f"task {name!r}.u_plus", u_plus, allow_zero=True)
        self.frame, self.workpiece = frame, workpiece
        if (R_w is None) != (o_w is None):
            raise InputValueError(f"task {name!r}: give both R_w and o_w, or neither")
        self.R_w = None if R_w is None else as_finite("R_w", R_w, shape=(3, 3))
        self.o_w = None if o_w is None else as_finite("o_w", o_w, shape=(3,))

    def _pose(self, m: Measurement) -> tuple[np.ndarray, np.ndarray]:
        if self.R_w is not None and self.o_w is not None:
            return self.R_w, self.o_w
        pose = _extra(self.name, m, self.workpiece)
        return quat_matrix(pose[3:]), pose[:3]

    def _Lf_phi(self, robot: Robot, m: Measurement, row: ConstraintRow) -> float:
        R_w, o_w = self._pose(m)
        p_w = R_w.T @ (robot.position(m.q, self.frame) - o_w)
        C = superellipse(p_w, self.center, self.axes, self.m)[1]  # 002 eq. (15)
        hess = superellipse_hessian(p_w, self.center, self.axes, self.m)
        v_w = R_w.T @ (self._Jv(robot, m.q) @ m.qd)
        a0_w = R_w.T @ robot.frame_jdot_qd(m.q, m.qd, self.frame)[:3]
        sigma_ddot0 = float(v_w @ (hess * v_w) + C @ a0_w)  # 002 eq. (14) differentiated
        return row.rate + self.K_b1 * sigma_ddot0  # 002 eq. (12) differentiated

    def _row(self, robot: Robot, m: Measurement) -> ConstraintRow:
        R_w, o_w = self._pose(m)
        p = robot.position(m.q, self.frame)
        Jv = self._Jv(robot, m.q)
        return boundary_constraint(
            p, R_w, o_w, self.center, self.axes, self.m, Jv, m.qd, self.K_b1
        )  # 002 eq. (12)-(15)

    def _fields(self) -> str:
        return f"axes={self.axes.tolist()}, m={self.m}, K_b1={self.K_b1}, u_plus={self.u_plus}"


class PlaneTask(TaskBase):
    """Half-spaces ``n_k^T p <= c_k`` on a frame's origin as switching rows (module docstring).

    Args:
        normals: ``(k, 3)`` outward normals (world).
        offsets: ``(k,)`` the ``c_k``, m.
        K: s (> 0), 003 eq. (25).
        u_plus: the rows' gain (>= 0); ``None`` in velocity form.
        frame: the constrained point.
        name: defaults to ``"planes"``.
        form: ``"acceleration"`` or ``"velocity"`` (``K n_k^T J_v qd <= -sigma_k``).
        activation: velocity form: ``"violated"`` (default) or ``"always"``.
        switching: ``"paper"`` or ``"discrete"`` (module docstring), either form.
        switching_margin: m, ``>= 0``, discrete only.
        Ts: s, the sample period, discrete only.
    """

    order = 1

    def __init__(
        self,
        normals,
        offsets,
        K,
        u_plus=None,
        frame="tool",
        name="planes",
        form="acceleration",
        activation=None,
        switching="paper",
        switching_margin=0.0,
        Ts=None,
    ):
        super().__init__(name)
        self.form = check_form(name, form)
        self.order = 1 if form == "acceleration" else 0
        self.switching, self.switching_margin, self.Ts = check_switching(
            name, switching, switching_margin, Ts
        )
        self.activation = check_activation(name, form, activation, self.switching)
        self.normals = as_finite(f"task {name!r}.normals", normals, ndim=2)
        k = self.normals.shape[0]
        if self.normals.shape[1] != 3 or k == 0:
            raise InputValueError(
                f"task {name!r}.normals: expected (k, 3), got {self.normals.shape}"
            )
        self.offsets = as_finite(f"task {name!r}.offsets", offsets, shape=(k,))
        self.K = positive_number(f"task {name!r}.K", K)
        self.u_plus = required_gain(name, "u_plus", form, u_plus, allow_zero=True)
        self.frame = frame
        self.phi = np.full(k, -np.inf)
        self.sigma = np.full(k, -np.inf)

    @classmethod
    def canvas(
        cls,
        y_a,
        y_b,
        z_c,
        z_d,
        K,
        u_plus=None,
        frame="tool",
        name="canvas",
        form="acceleration",
        activation=None,
        **switching,
    ):
        """003's four planes (003 eq. (32)-(35)), ``sigma <= 0`` in 003's signs:
        ``sigma_a = y - y_a``, ``sigma_b = -(y - y_b)``, ``sigma_c = z - z_c``,
        ``sigma_d = -(z - z_d)`` (so ``y_b <= y <= y_a``, ``z_d <= z <= z_c``), with the
        gradients :data:`stc.tasks.geometry.PC_GRAD`."""
        return cls(
            PC_GRAD, [y_a, -y_b, z_c, -z_d], K, u_plus, frame, name, form, activation, **switching
        )

    def _rows(self, robot: Robot, m: Measurement):
        p = robot.position(m.q, self.frame)
        G = self.normals @ robot.frame_jacobian(m.q, self.frame, "world")[:3]
        sigma = self.normals @ p - self.offsets  # 003 eq. (32)-(35) for PC_GRAD
        return sigma + self.K * (G @ m.qd), self.K * G, sigma  # 003 eq. (25)

    def _discrete_velocity(self, robot: Robot, m: Measurement):
        """``(phi_next, rows)`` of the velocity form's next-sample rows (module docstring)."""
        assert self.Ts is not None  # check_switching
        _, A, sigma = self._rows(robot, m)
        G = A / self.K
        return next_sample_velocity_task(
            A, G, sigma, self.Ts, self.switching_margin, self.name
        ), sigma

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``L_f phi`` of the acceleration form's discrete rows (module docstring), else
        ``None``."""
        if self.switching != "discrete" or self.form != "acceleration":
            return None
        return self._Lf_phi(robot, m)

    def _Lf_phi(self, robot: Robot, m: Measurement) -> np.ndarray:
        J = robot.frame_jacobian(m.q, self.frame, "world")[:3]
        a0 = robot.frame_jdot_qd(m.q, m.qd, self.frame)[:3]
        return self.normals @ (J @ m.qd) + self.K * (self.normals @ a0)  # 003 eq. (25), d/dt

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self.phi, A, self.sigma = self._rows(robot, m)
        if self.switching == "discrete":
            if self.form == "velocity":
                return self._discrete_velocity(robot, m)[0]
            assert self.Ts is not None
            return next_sample_task(
                A, self.phi, self._Lf_phi(robot, m), self.Ts, self.switching_margin, self.name
            )  # phi one tick ahead, module docstring
        if self.form == "velocity":  # phi <= 0 on the commanded qd (003 eq. (17))
            return velocity_constraint_task(A, self.sigma, self.phi, self.activation, self.name)
        return inequality_smc_task(A, self.phi, self.u_plus, self.name)  # 002 eq. (17)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """``phi`` (003 eq. (25)); velocity form, discrete: the next sample's ``phi`` at the
        measured ``qd`` as the command, ``sigma + (K + Ts) n^T J_v qd``."""
        if self.switching == "discrete" and self.form == "velocity":
            task, _ = self._discrete_velocity(robot, m)
            return task.A @ m.qd - task.b - self.switching_margin
        return self._rows(robot, m)[0]

    def _fields(self) -> str:
        form = f", form={self.form!r}" if self.form != "acceleration" else ""
        return (
            f"planes={len(self.offsets)}, K={self.K}, u_plus={self.u_plus}, "
            f"frame={self.frame!r}{form}"
        )
