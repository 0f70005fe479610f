"""The contract every task of :mod:`stc.tasks` keeps, and the checks their constructors share.

A task owns its target, gains and state (filters, derivative memory, adaptive gains). Once per
tick, :meth:`TaskBase.compute` takes the robot and a :class:`stc.measurement.Measurement` and
returns the task's rows as a :class:`stc.hierarchy.Task`, in one of two forms (:data:`FORMS`).
In **acceleration form** (the default; the unknown ``x`` is the joint acceleration ``qdd``):

- *equality* tasks of order 2 (a frame, a posture): ``J qdd = qdd_ref - Jdot qd``, from an output
  ``y(q)`` with ``J = dy/dq`` and the drift ``Jdot qd`` of ``d/dt (J qd)`` (:meth:`drift`);
- *sliding-mode* tasks of order 1 (force, limits, approach, boundary, planes): rows
  ``L_g phi qdd = -g o sign(phi)`` (000 eq. (10), (27), equality) or ``L_g phi qdd = -u+``
  switched on while ``phi > 0`` (002 eq. (9), (17), switching), from a constraint function
  ``phi(q, qd)`` with ``L_g phi = d phi / d qd`` (002 eq. (16), (18): the state is
  ``[q; qd]``, the input ``qdd``). Their drift ``L_f phi`` is not subtracted: the switching gain
  dominates it (000 eq. (11)).

:meth:`output` returns ``y(q)`` or ``phi(q, qd)``, so that a test can check ``A`` against the
derivative of the output by finite differences (``tests/test_tasks.py``).

In **velocity form** (``form="velocity"``; the unknown ``x`` is the joint velocity ``qd``, the
kinematic control of 003, eq. (5)) the same outputs give rows one derivative lower:

- equality tasks of order 1: ``J qd = v_ref + K_p e`` (003 eq. (3), (18): the kinematic
  controller ``pd_d = p_ref_dot + K_p (p_ref - l(q))``), no drift, ``A = dy/dq``;
- constraint tasks of order 0: the modified constraint ``phi = sigma(q) + K grad sigma^T qd``
  (003 eq. (17), (25)) is affine in the unknown, so the rows are ``phi <= 0`` itself,
  ``K grad^T qd <= -sigma``: ``A = d phi / d qd`` (the same ``A`` as the acceleration form),
  ``b = -sigma``, and ``phi(q, qd) = A qd - b``. A switching row is active while ``phi > 0`` at
  the measured ``qd`` (``activation="violated"``: an equality resolver then holds ``phi = 0``)
  or always (``"always"``: a barrier row that a QP-native resolver keeps as an inequality).

``order`` counts the time derivatives of the output that the rows set, so a finite-difference
test differentiates the output in ``q`` when ``order`` equals the unknown's derivative (2 for
``qdd``, 1 for ``qd``) and in ``qd`` when it is one less. A :class:`stc.tasks.Stack` holds tasks
of one form only.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from stc.errors import InputTypeError, InputValueError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.smc import SWITCHING
from stc.tasks.structure import Structural
from stc.validate import plain

#: the forms of a task's rows: the unknown is ``qdd`` or ``qd`` (module docstring)
FORMS = ("acceleration", "velocity")
#: when a velocity-form switching row is on: ``phi > 0`` at the measured ``qd``, or always
ACTIVATIONS = ("violated", "always")
#: the derivative of ``q`` that each form solves for
UNKNOWN_ORDER = {"acceleration": 2, "velocity": 1}


class TaskBase(ABC):
    """A task of the library: ``compute(robot, m) -> Task`` once per tick (module docstring).

    Attributes:
        name: the task's name, given to its rows (and to its level, by :class:`Stack`).
        order: 2 for an output ``y(q)`` (rows set ``d^2 y / dt^2``), 1 for a constraint
            ``phi(q, qd)`` (rows set ``d phi / dt``); one less in velocity form.
        form: ``"acceleration"`` (the rows' unknown is ``qdd``) or ``"velocity"`` (``qd``).
    """

    order: int = 2
    form = Structural("acceleration")  # a compiled graph's constant (stc.tasks.structure)

    def __init__(self, name: str):
        if not isinstance(name, str) or not name:
            raise InputTypeError(f"task name: expected a non-empty str, got {name!r}")
        self.name = name

    @abstractmethod
    def compute(self, robot: Robot, m: Measurement) -> Task:
        """The task's rows for this tick (updates the task's state: filters, gains)."""

    @abstractmethod
    def output(self, robot: Robot, m: Measurement, at: np.ndarray | None = None) -> np.ndarray:
        """``y(q)`` (order 2, expressed about the configuration ``at``, default ``m.q``) or
        ``phi(q, qd)`` (order 1) at the measurement, without touching the task's state."""

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``Jdot qd`` subtracted in ``b`` (order 2); ``None`` for sliding-mode rows."""
        return None

    def reset(self) -> None:  # noqa: B027 - a stateless task has nothing to reset
        """Forget the state kept between ticks (filters, derivative memory, adapted gains)."""

    def _fields(self) -> str:
        return ""

    def __repr__(self) -> str:
        extra = self._fields()
        return f"{type(self).__name__}({self.name!r}{', ' + extra if extra else ''})"


def check_form(task: str, form) -> str:
    """``form`` if it is one of :data:`FORMS`, else ``InputValueError`` naming the task."""
    if not isinstance(form, str) or form not in FORMS:
        raise InputValueError(f"task {task!r}.form: {form!r} is not one of {list(FORMS)}")
    return form


def check_activation(task: str, form: str, activation, switching: str = "paper") -> str:
    """The activation of a velocity-form switching row (:data:`ACTIVATIONS`; ``None``:
    ``"violated"``); acceleration-form rows switch on ``phi > 0`` only; discrete rows
    (``switching="discrete"``) are present at every tick and take none."""
    if activation is not None and switching != "paper":
        raise InputValueError(
            f"task {task!r}.activation: {activation!r} with switching={switching!r}: the "
            "next-sample rows are inequality rows present at every tick, they take no activation"
        )
    if activation is None:
        return "violated"
    if not isinstance(activation, str) or activation not in ACTIVATIONS:
        raise InputValueError(
            f"task {task!r}.activation: {activation!r} is not one of {list(ACTIVATIONS)}"
        )
    if form != "velocity" and activation != "violated":
        raise InputValueError(
            f"task {task!r}.activation: {activation!r} needs form='velocity' (acceleration-form "
            "rows switch on while phi > 0)"
        )
    return activation


def check_switching(task: str, switching, margin, Ts) -> tuple[str, float, float | None]:
    """``(switching, margin, Ts)`` of a one-sided sliding-mode row (:data:`stc.smc.SWITCHING`):
    ``"paper"`` takes neither ``Ts`` nor a margin other than 0; ``"discrete"`` needs the sample
    period ``Ts > 0`` and a ``margin >= 0``."""
    if not isinstance(switching, str) or switching not in SWITCHING:
        raise InputValueError(
            f"task {task!r}.switching: {switching!r} is not one of {list(SWITCHING)}"
        )
    margin = positive_number(f"task {task!r}.switching_margin", margin, allow_zero=True)
    if switching == "paper":
        if margin != 0.0:
            raise InputValueError(
                f"task {task!r}.switching_margin: only with switching='discrete', got {margin!r}"
            )
        return switching, 0.0, None
    if Ts is None:
        raise InputValueError(f"task {task!r}.Ts: switching='discrete' needs the sample period")
    return switching, margin, positive_number(f"task {task!r}.Ts", Ts)


def required_gain(task: str, field: str, form: str, value, allow_zero: bool = False):
    """A switching gain (``u+``): required in acceleration form; velocity-form rows have
    none (``phi <= 0`` is posed directly), so there it must be ``None``."""
    if form == "velocity":
        if value is not None:
            raise InputValueError(
                f"task {task!r}.{field}: velocity-form rows pose phi <= 0 and take no gain, "
                f"got {value!r}"
            )
        return None
    if value is None:
        raise InputValueError(f"task {task!r}.{field}: required in acceleration form")
    return positive_number(f"task {task!r}.{field}", value, allow_zero=allow_zero)


def gain_vector(field: str, value, size: int | None = None, positive: bool = False) -> np.ndarray:
    """A finite gain ``>= 0`` (``> 0`` with ``positive``), scalar or per row, as a float array."""
    if isinstance(value, (bool, str)) or value is None:
        raise InputTypeError(f"{field}: expected a number or a list of numbers, got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputTypeError(f"{field}: expected numbers, got {value!r}") from None
    if arr.ndim > 1 or (size is not None and arr.ndim == 1 and arr.shape[0] != size):
        raise InputValueError(f"{field}: expected a number or {size} numbers, got {value!r}")
    bad = ~np.isfinite(arr) | ((arr <= 0) if positive else (arr < 0))
    if bad.any():
        sign = "> 0" if positive else ">= 0"
        raise InputValueError(f"{field}: must be finite and {sign}, got {plain(arr[bad].flat[0])}")
    return arr


def positive_number(field: str, value, allow_zero: bool = False) -> float:
    """A finite float ``> 0`` (``>= 0`` with ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputTypeError(f"{field}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputValueError(
            f"{field}: must be finite and {'>=' if allow_zero else '>'} 0, got {v!r}"
        )
    return v


def check_frame(robot: Robot, frame: str) -> None:
    """Raise the robot's ``RobotModelError`` (listing the frames) for an unknown frame."""
    robot.frame_id(frame)


def velocity_drift_local(robot: Robot, q: np.ndarray, qd: np.ndarray, frame: str):
    """``(J_l, drift_l, R, drift_w)``: the local Jacobian of ``frame`` and the exact drift of
    ``d/dt (J_l qd) = J_l qdd + drift_l``, ``drift_l = R^T drift_w - omega_l x (J_l qd)``
    (``d/dt R^T = -[omega_l]x R^T``), per 3-block; ``drift_w`` that of the world-aligned
    Jacobian (:meth:`stc.robot.Robot.frame_jdot_qd`)."""
    drift_w = robot.frame_jdot_qd(q, qd, frame)
    R = robot.frame_pose(q, frame)[:3, :3]
    Jl = robot.frame_jacobian(q, frame, "local")
    v_l = Jl @ qd
    w = v_l[3:]
    drift_l = np.concatenate(
        [R.T @ drift_w[:3] - np.cross(w, v_l[:3]), R.T @ drift_w[3:]]  # omega x omega = 0
    )
    return Jl, drift_l, R, drift_w
