"""A plain two-level controller for scenes without their paper controller yet.

Level 1 moves the tool tip to a fixed point (its start plus an offset, for example a few
millimetres into a surface to press on it); level 2 holds the home posture in the remaining
freedom. Both at acceleration level, solved by whatever resolver the controller is given:

.. math::
    J_v \\ddot q = K_p (p_{ref} - p) - K_v \\dot p, \\qquad
    \\ddot q = K_{3p} (q_0 - q) - K_{3v} \\dot q \\quad \\text{(000 eq. (31))}

``J_dot qd`` is left out: at the low speeds of a hold it is negligible, and the papers'
controllers that need it bring their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stc.controllers import register_controller
from stc.controllers.base import AccelerationIntegrator, solution_info
from stc.errors import ConfigError
from stc.hierarchy import Hierarchy, Level, Resolver, Task
from stc.measurement import Command, Measurement
from stc.robot import Robot


@dataclass
class HoldPressParams:
    """``[controller]`` of ``hold_press``."""

    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # m, world frame
    Kp: float = 3.0  # 1/s^2 (000 section 8.1 tracking gains)
    Kv: float = 5.0  # 1/s
    K3p: float = 1.0  # 000 section 8.1
    K3v: float = 3.0

    def __post_init__(self):
        if len(self.offset) != 3:
            raise ConfigError("controller.offset", f"needs 3 values, got {self.offset!r}")
        for key in ("Kp", "Kv", "K3p", "K3v"):
            if not getattr(self, key) >= 0:
                raise ConfigError(f"controller.{key}", f"must be >= 0, got {getattr(self, key)!r}")


@register_controller("hold_press", params=HoldPressParams)
class HoldPress:
    """Tip to a fixed point, posture in the null space; see the module docstring."""

    name = "hold_press"

    def __init__(self, robot: Robot, params: HoldPressParams, resolver: Resolver, Ts: float):
        self.robot, self.params, self.resolver = robot, params, resolver
        self.integrator = AccelerationIntegrator(Ts, "position")
        self.info: dict = {}
        self.p_ref = None

    def reset(self, m: Measurement) -> None:
        self.integrator.reset(m.q, m.qd)
        self.p_ref = self.robot.position(m.q) + np.asarray(self.params.offset)
        self.q0 = self.robot.q_home.copy()

    def step(self, m: Measurement) -> Command:
        P = self.params
        Jv = self.robot.jacobian(m.q, "world")[:3]
        p, v = self.robot.position(m.q), Jv @ m.qd
        track = Task(Jv, P.Kp * (self.p_ref - p) - P.Kv * v, "tip")
        posture = Task(np.eye(self.robot.n), P.K3p * (self.q0 - m.q) - P.K3v * m.qd, "posture")
        sol = self.resolver.solve(Hierarchy([Level([track]), Level([posture])]))
        self.info = {**solution_info(sol), "tip_error": float(np.linalg.norm(self.p_ref - p))}
        if not sol.found:  # the loop's policy decides; the controller never applies NaN
            return self.integrator.hold()
        return self.integrator.command(sol.x)
