"""A frame guided by hand: 002's admittance level (manual operation), in acceleration form.

002 section 3.4.1 turns the wrench ``F`` of a guidance sensor into the tool speed with a virtual
mass-damper, ``M v_dot + C v = F`` (002 eq. (20)), ``v = J_n qd`` the frame's twist in its own
axes (``J_n`` the geometric Jacobian in the frame, :meth:`stc.robot.Robot.frame_jacobian` with
``"local"``), ``F = [f; tau]`` in the same axes, ``M`` and ``C`` diagonal. With
``v_dot = J_n qdd + Jdot_n qd`` the rows are

- ``drift="switching"`` (002 eq. (22), the paper's controller): ``M J_n qdd = F - C J_n qd -
  sign(C J_n qd - F) u+``, the switching term standing in for the drift ``M Jdot_n qd``, as in
  002's Level 2 (eq. (19));
- ``drift="exact"`` (002 eq. (21)): ``M J_n qdd = F - C J_n qd - M Jdot_n qd``, the drift of the
  local Jacobian exact (:func:`stc.tasks.base.velocity_drift_local`).

The task is of order 1: its output is ``y = M v`` (the virtual momentum), ``A = M J_n = dy/dqd``,
and its rows set ``dy/dt``. It holds no memory between ticks; it keeps the last twist ``v`` and
the last ``s = C v - F`` (whose sign the switching term takes) for a log. When it is active (002:
while ``|F| >= F_th``) is the controller's choice, not the task's.
"""

from __future__ import annotations

import numpy as np

from stc.errors import InputValueError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks.base import TaskBase, gain_vector, velocity_drift_local

DRIFTS = ("switching", "exact")


class AdmittanceTask(TaskBase):
    """The admittance ``M v_dot + C v = F`` of a frame (module docstring; 002 eq. (20)-(22)).

    Args:
        M: virtual inertia, the diagonal of ``M_3`` (kg, kg m^2), scalar or 6 values ``> 0``.
        C: virtual damping, the diagonal of ``C_3`` (N s/m, N m s), scalar or 6 values ``> 0``.
        u_plus: ``u_3m+``, the switching gain (scalar or 6 values ``>= 0``); unused with
            ``drift="exact"``.
        frame: the frame of the measured wrench (the guidance sensor's), whose twist is guided.
        drift: ``"switching"`` (002 eq. (22)) or ``"exact"`` (002 eq. (21)).
        name: defaults to ``"admittance"``.
    """

    order = 1

    def __init__(self, M, C, u_plus=0.0, frame="tool", drift="switching", name="admittance"):
        super().__init__(name)
        self.M, self.C = (
            np.broadcast_to(gain_vector(f"task {name!r}.{key}", v, 6, positive=True), (6,)).copy()
            for key, v in (("M", M), ("C", C))
        )
        self.u_plus = gain_vector(f"task {name!r}.u_plus", u_plus, 6)
        if drift not in DRIFTS:
            raise InputValueError(f"task {name!r}.drift: {drift!r} is not one of {DRIFTS}")
        self.frame, self.drift_mode = frame, drift
        self.v: np.ndarray | None = None  # the last twist J_n qd, frame axes
        self.s: np.ndarray | None = None  # the last C v - F

    def _wrench(self, m: Measurement) -> np.ndarray:
        if m.wrench is None:
            raise InputValueError(
                f"task {self.name!r} needs the F/T wrench in frame {self.frame!r} (002 eq. (20))"
            )
        return m.wrench

    def compute(self, robot: Robot, m: Measurement) -> Task:
        F = self._wrench(m)
        Jn = robot.frame_jacobian(m.q, self.frame, "local")
        self.v = Jn @ m.qd  # 002 eq. (20): v_n = J_n qd
        damping = self.C * self.v
        self.s = damping - F
        if self.drift_mode == "switching":
            b = F - damping - np.sign(self.s) * self.u_plus  # 002 eq. (22)
        else:
            b = F - damping - self.M * velocity_drift_local(robot, m.q, m.qd, self.frame)[1]
        return Task(self.M[:, None] * Jn, b, self.name)  # 002 eq. (21)-(22): A = M_3 J_n

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``M Jdot_n qd`` with ``drift="exact"`` (002 eq. (21)); ``None`` with the switching
        term (002 eq. (22))."""
        if self.drift_mode == "switching":
            return None
        return self.M * velocity_drift_local(robot, m.q, m.qd, self.frame)[1]

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """``y = M J_n qd``, the virtual momentum: ``A = dy/dqd``, the drift ``dy/dt - A qdd``."""
        return self.M * (robot.frame_jacobian(m.q, self.frame, "local") @ m.qd)

    def reset(self) -> None:
        self.v = self.s = None

    def _fields(self) -> str:
        return (
            f"M={self.M.tolist()}, C={self.C.tolist()}, u_plus={self.u_plus.tolist()}, "
            f"frame={self.frame!r}, drift={self.drift_mode!r}"
        )
