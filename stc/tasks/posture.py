"""The joint posture as an equality task of order 2, in acceleration form.

:class:`PostureTask` (000 eq. (31)): ``I qdd = K_p (q_t - q) - K_d qd``, ``q_t`` the robot's
``q_home`` unless a target is set.
"""

from __future__ import annotations

import numpy as np

from stc.errors import ShapeError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks.base import TaskBase, gain_vector
from stc.validate import as_finite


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
