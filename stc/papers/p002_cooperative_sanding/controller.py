"""002: cooperative sanding with a smooth approach and boundary constraints (KR6), three levels.

Every row comes from a task of :mod:`stc.tasks`; this module holds what is 002's own: the
sensing, the references and their rates (Table 1, lines 2, 8-11), the mode switch and the
automatic cycle.

Level 1, inequality SMC (002 eq. (9), (17)-(18)): :class:`~stc.tasks.ApproachTask` (``phi_d``,
eq. (10)-(11)) and :class:`~stc.tasks.BoundaryTask` (the superellipse ``phi_b``, eq. (12)-(15)),
rows ``K_d1 n^T J_v`` and ``K_b1 C^T R_w^T J_v`` present only while ``phi > 0``.
Level 2, roll and pitch to the surface normal (eq. (19)): a :class:`~stc.tasks.FrameTask` on the
roll and pitch rows of the pose vector (``M_2``), ``A_2 = M_2 J``, ``b_2 = o_dd_ref + K_d2
e_o_dot + K_p2 e_o + sign(e_o_dot + (K_p2/K_d2) e_o) u2+``, the switching term standing in for
``Jdot qd``; its reference rates are the task's backward differences (lines 8-9, the angles
differenced modulo 2 pi).
Level 3, the mode of operation: manual admittance while ``|F| >= F_th`` (line 20), an
:class:`~stc.tasks.AdmittanceTask` (eq. (20)-(22)), ``A_3 = M_3 J_n``, ``b_3 = F - C_3 J_n qd -
sign(C_3 J_n qd - F) u3m+``; otherwise automatic pose tracking (eq. (23)), a
:class:`~stc.tasks.FrameTask` on the whole pose vector, ``A_3 = J``, ``b_3 = p_dd_ref + K_d3
e_dot + K_p3 e + sign(e_dot + (K_p3/K_d3) e) u3a+``, with the yaw held at its value when
automatic operation began and the position from the resumable four-stage cycle of
:mod:`stc.papers.p002_cooperative_sanding.cycle` (its rates, lines 10-11, restart with each
automatic phase; the roll and pitch rates are Level 2's). ``qdd_c`` is integrated twice into a
position command (Table 1, lines 32-33).

``J`` is the analytic Jacobian of ``p = [x y z roll pitch yaw]`` (``R = Rx Ry Rz``), ``J_v`` its top
three rows (the tasks' ``jacobian="analytic"``), ``J_n`` the geometric Jacobian in the tool frame.
``d``, ``n`` and the workpiece pose come from the measurement's extras: the vision estimate
(``sim.scenes.sanding_vision``) or, with ``sensing = "true"``, the scene's exact values. Angles
are compared modulo 2 pi (the tool points down: roll ~ pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.controllers import register_controller
from stc.controllers.base import AccelerationIntegrator, solution_info
from stc.controllers.stack_solve import StackSolve, check_compiled_options
from stc.errors import ConfigError, InputValueError
from stc.filters import BackwardDifference
from stc.hierarchy import Hierarchy, Level, Resolver
from stc.measurement import Command, Measurement
from stc.papers.p002_cooperative_sanding.cycle import AutomaticCycle, CycleParams
from stc.robot import Robot
from stc.rotations import quat_matrix, roll_pitch_of
from stc.smc import SWITCHING
from stc.tasks import AdmittanceTask, ApproachTask, BoundaryTask, FrameTask, Stack, TaskBase

#: extras read for d, n and the workpiece pose (position, quaternion w x y z), per source
SENSING = {
    "vision": ("d_vision", "n_vision", "panel_pose_vision"),
    "true": ("d_true", "n_true", "panel_pose"),
}


@dataclass
class CooperativeSandingParams:
    """``[controller]`` of ``cooperative_sanding``; defaults are 002 section 5.2."""

    eps_d: float = 0.002  # m, security margin (5.2 ii)
    K_d1: float = 2.5  # s
    m: float = 4.0  # superellipse exponent
    W: float = 0.2  # m, semi-axes along workpiece x, y, z (eq. 13)
    H: float = 0.25
    M: float = 0.35
    K_b1: float = 1.6  # s
    u1: float = 0.65  # u1+, Level 1 switching gain
    # Level 1's rows: "paper", switched on while phi > 0 (eq. (9), (17)); "discrete", phi <= 0
    # posed for the next sample as inequality rows (stc.tasks.constraints; u1 is then unused)
    switching: str = "paper"
    switching_margin: float = 0.0  # discrete: phi_next <= -margin (m for phi_d, 1 for phi_b)
    center: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # p_c (not in 002)
    K_p2: float = 1.5  # 5.2 iii
    K_d2: float = 1.8
    u2: float = 0.01
    M3: list[float] = field(default_factory=lambda: [10.0] * 6)  # diag, 5.2 iv
    C3: list[float] = field(default_factory=lambda: [70.0] * 6)
    F_th: float = 1.0  # |F| threshold of manual operation (norm of the 6-vector F)
    u3m: float = 0.01
    u3a: float = 0.01
    K_p3: float = 2.0
    K_d3: float = 4.2
    cycle: CycleParams = field(default_factory=CycleParams)
    sensing: str = "vision"  # "vision" (the estimate in the extras) or "true" (the truth)
    level_breakdown: bool = False  # also solve levels 1 and 1-2 alone, for Figs. 8 and 14
    # the rows of each mode's stack from one compiled call, certified one tick in check_every
    # (stc.controllers.stack_solve); the Python rows by default
    compiled: bool = False
    check_every: int = 100

    def __post_init__(self):
        check_compiled_options(self.compiled, self.check_every)
        positive: tuple[str, ...]
        positive = ("eps_d", "K_d1", "W", "H", "M", "K_b1", "u1", "K_p2", "K_d2", "F_th")
        positive += ("K_p3", "K_d3")
        for key in positive:
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(f"controller.{key}", f"must be a finite number > 0, got {v!r}")
        for key in ("u2", "u3m", "u3a"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ConfigError(f"controller.{key}", f"must be >= 0, got {getattr(self, key)!r}")
        if not (math.isfinite(self.m) and self.m > 1):
            raise ConfigError("controller.m", f"must be > 1, got {self.m!r}")
        if len(self.center) != 3 or not all(math.isfinite(c) for c in self.center):
            raise ConfigError("controller.center", f"needs 3 finite values, got {self.center!r}")
        for key in ("M3", "C3"):
            v = getattr(self, key)
            if len(v) != 6 or not all(math.isfinite(x) and x > 0 for x in v):
                raise ConfigError(f"controller.{key}", f"needs 6 values > 0, got {v!r}")
        if self.switching not in SWITCHING:
            raise ConfigError("controller.switching", f"must be one of {list(SWITCHING)}")
        if not (math.isfinite(self.switching_margin) and self.switching_margin >= 0):
            raise ConfigError(
                "controller.switching_margin", f"must be >= 0, got {self.switching_margin!r}"
            )
        if self.switching == "paper" and self.switching_margin != 0:
            raise ConfigError("controller.switching_margin", "only with switching = 'discrete'")
        if self.sensing not in SENSING:
            raise ConfigError("controller.sensing", f"must be one of {list(SENSING)}")


@register_controller("cooperative_sanding", params=CooperativeSandingParams)
class CooperativeSanding:
    """The 002 controller; see the module docstring."""

    name = "cooperative_sanding"

    def __init__(self, robot: Robot, params: CooperativeSandingParams, resolver: Resolver, Ts):
        if robot.n != 6:
            raise ConfigError("scenario.controller", f"002 needs a 6R arm, got {robot.n} joints")
        self.robot, self.p, self.resolver, self.Ts = robot, params, resolver, float(Ts)
        self.integrator = AccelerationIntegrator(Ts, "position")  # Table 1, lines 32-33
        self.axes = np.array([params.W, params.H, params.M])
        self.dp_ref, self.dd_pref = BackwardDifference(Ts), BackwardDifference(Ts)  # lines 10-11
        d_key, n_key, pose_key = SENSING[params.sensing]
        P = params
        # Level 1 (002 eq. (17)-(18)), J_v taken as 002 does: the top rows of the analytic J
        sw: dict[str, str | float] = {"switching": P.switching}
        if P.switching == "discrete":
            sw |= {"switching_margin": P.switching_margin, "Ts": self.Ts}
        self.approach = ApproachTask(
            P.eps_d, P.K_d1, P.u1, distance=d_key, normal=n_key, jacobian="analytic", **sw
        )  # 002 eq. (10)-(11)
        self.boundary = BoundaryTask(
            P.center, self.axes, P.m, P.K_b1, P.u1, workpiece=pose_key, jacobian="analytic", **sw
        )  # 002 eq. (12)-(15)
        # Level 2 (002 eq. (19)): roll and pitch (M_2), o_dot_ref and o_dd_ref differenced
        self.orientation = FrameTask(
            "tool", P.K_p2, P.K_d2, mask=[0, 0, 0, 1, 1, 0], name="orientation",
            orientation="rpy", drift="switching", u_plus=P.u2, target_rates="backward", Ts=Ts,
        )  # fmt: skip
        # Level 3: manual (002 eq. (20)-(22)) or automatic (002 eq. (23)) operation
        self.admittance = AdmittanceTask(P.M3, P.C3, P.u3m, name="manual")
        self.tracking = FrameTask(
            "tool", P.K_p3, P.K_d3, name="automatic",
            orientation="rpy", drift="switching", u_plus=P.u3a,
        )  # fmt: skip
        # with `compiled`: a stack per mode of Level 3 (manual, automatic), sharing Levels 1-2
        self.rows: dict[bool, StackSolve] | None = None
        if P.compiled:
            top: list[list[TaskBase]] = [[self.approach, self.boundary], [self.orientation]]
            self.rows = {
                manual: StackSolve(Stack([*top, [task]]), robot, True, P.check_every)
                for manual, task in ((True, self.admittance), (False, self.tracking))
            }
        self.info: dict = {}

    def reset(self, m: Measurement) -> None:
        self.integrator.reset(m.q, m.qd)
        for f in (self.dp_ref, self.dd_pref):
            f.reset()
        tasks = (self.approach, self.boundary, self.orientation, self.admittance, self.tracking)
        for task in tasks:
            task.reset()
        for rows in (self.rows or {}).values():
            rows.reset()
        self.cycle = AutomaticCycle(self.p.cycle)
        self.manual: bool | None = None  # the mode of the previous tick (None before the first)
        self.yaw_hold = 0.0

    def sensing(self, m: Measurement) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """``(d, n, R_w, o_w)`` from the measurement's extras (Table 1, line 1)."""
        keys = SENSING[self.p.sensing]
        missing = [k for k in keys if k not in m.extras]
        if missing:
            raise InputValueError(
                f"cooperative_sanding (sensing={self.p.sensing!r}) needs the extras {missing}; "
                f"the scene gives {sorted(m.extras)}"
            )
        d, n, pose = (m.extras[k] for k in keys)
        return float(d[0]), n, quat_matrix(pose[3:]), pose[:3]

    def step(self, m: Measurement) -> Command:
        P, robot = self.p, self.robot
        if m.wrench is None:
            raise InputValueError("cooperative_sanding needs the F/T wrench (the guidance sensor)")
        d, n, R_w, o_w = self.sensing(m)
        pose = robot.pose(m.q)  # Table 1, line 3
        # Level 2 (002 eq. (19)); position and yaw are masked out (M_2), their target unused
        o_ref = roll_pitch_of(n)  # line 2
        self.orientation.set_target(np.concatenate([[0.0, 0.0, 0.0], o_ref, [0.0]]))
        self.orientation.advance(m)  # its rates, differenced from the targets (lines 8-9)
        od_ref, odd_ref = self.orientation.v_ref[3:5], self.orientation.a_ref[3:5]
        # Level 3: manual (eq. (22)) or automatic (eq. (23)) operation
        manual = bool(np.linalg.norm(m.wrench) >= P.F_th)  # line 20
        p_ref = np.full(6, np.nan)
        if manual:
            if self.manual is False:
                self.cycle.interrupt(m.t)
        else:
            if self.manual is not False:  # automatic operation (re)begins
                self.yaw_hold = float(pose[5])
                self.cycle.start(m.t, pose[:3], R_w, o_w)
                self.dp_ref.reset()
                self.dd_pref.reset()
            p_ref[:3] = self.cycle.reference(m.t, R_w, o_w)
            p_ref[3:5], p_ref[5] = o_ref, self.yaw_hold
            pd_ref = self.dp_ref.update(p_ref[:3])  # line 10
            pdd_ref = self.dd_pref.update(pd_ref)  # line 11
            pd6 = np.concatenate([pd_ref, od_ref, [0.0]])
            pdd6 = np.concatenate([pdd_ref, odd_ref, [0.0]])
            self.tracking.set_target(p_ref, pd6, pdd6)
        self.manual = manual
        hierarchy = self._hierarchy(m, manual)
        ap, bd = self.approach.row, self.boundary.row
        sol = self.resolver.solve(hierarchy)  # Table 1, lines 27-31
        self.info = {
            **solution_info(sol),
            **(self.rows[manual].info() if self.rows is not None else {}),
            "phi": [ap.phi, bd.phi],
            "active": [float(ap.phi > 0), float(bd.phi > 0)],
            "d": d,
            "d_dot": -ap.rate,
            "sigma_b": bd.value,
            "n": n,
            "tool_pose": pose,
            "o_ref": o_ref,
            "p_ref": p_ref,
            "v_n": robot.jacobian(m.q, "tool") @ m.qd,
            "mode": int(manual),
            "stage": self.cycle.stage,
            "target": self.cycle.target,
            "qdd": sol.x,
        }
        if P.level_breakdown:  # Figs. 8 and 14: what each level adds to qdd_c
            x1 = self.resolver.solve(Hierarchy(hierarchy.levels[:1])).x
            x2 = self.resolver.solve(Hierarchy(hierarchy.levels[:2])).x
            self.info["qdd_levels"] = [x1, x2 - x1, sol.x - x2]
        if not sol.found:
            return self.integrator.hold()
        return self.integrator.command(sol.x)  # lines 32-33

    def _hierarchy(self, m: Measurement, manual: bool) -> Hierarchy:
        """Levels 1-3 of the tick, from Python or from the mode's compiled stack."""
        if self.rows is not None:
            return self.rows[manual].hierarchy(m)
        robot = self.robot
        # Level 1 (002 eq. (17)-(18)): both rows switched by pos(phi), or held for the next sample
        level1 = Level([self.approach.compute(robot, m), self.boundary.compute(robot, m)])
        level2 = Level([self.orientation.compute(robot, m)])  # lines 8-9, 12-13, 18-19
        level3 = Level(
            [self.admittance.compute(robot, m)]  # lines 21-22
            if manual
            else [self.tracking.compute(robot, m)]  # lines 14-15, 24-25
        )
        return Hierarchy([level1, level2, level3])

    def metrics(self, records: list[dict]) -> dict:
        """002's figures from the tick log (``metrics`` of this package)."""
        from stc.papers.p002_cooperative_sanding.metrics import sanding_metrics

        return sanding_metrics(records, self.p, self.robot, self.Ts)
