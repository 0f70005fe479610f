"""001: adaptive sliding-mode iterative constant-force belt grinding (KR6, 1-D force sensor).

The robot holds the workpiece against the belt wheel and grinds the same programmed path again
and again (``passes`` of this package). During each pass's grind the 1-D sensor reading is
mapped to the grinding normal force (001 eq. 6, ``force_mapping``) with ``theta`` estimated
beforehand by a probing pass (eq. 3), and the force law (001 eq. 18, 22-24, ``law``) moves the
tool's reference along the contact normal by the offset ``Delta a_p``; the learned term is kept
per sample of the pass from one pass to the next. The robot's motion is solved by the task
hierarchy, at acceleration level, with the resolver the controller is given:

- Level 1, tool-tip position (3 rows): ``J_v qdd = a_ref + K_v (v_ref - v) + K_p (p_ref - p) -
  Jdot_v qd`` with ``p_ref`` the programmed path plus ``-offset n`` (deeper into the wheel);
  the offset is not fed forward (its derivatives are the law's noise), so it reaches the tool
  through the ``track_hz`` tracking pole, a third of the 30 Hz servo.
- Level 2, orientation (3 rows): ``J_w qdd = K_p log(R_ref R^T) - K_v w - Jdot_w qd``, the start
  orientation held, so the sensor keeps its angle to the normal (001 section 2: theta cannot be
  followed online).
- Level 3, home posture (6 rows, 000 eq. 31): the KR6 has no freedom left after levels 1-2
  except near singular poses, where it keeps the arm from drifting.

The rows come from :mod:`stc.tasks` (a ``Stack`` of two ``FrameTask``, position and orientation
masks, ``Jdot_w qd`` by a backward difference of ``J_w``, and a ``PostureTask``); 001's own parts
stay in this package: the pass schedule, the force mapping, the learning law, the metrics.

``feedback = "command"`` (default) closes levels 1-2 on the integrator's commanded state, as an
industrial arm's interpolator does: the servo then deflects under the grinding force, the
``delta_x`` of 001 eq. (12)-(13). ``"measured"`` closes them on the measured state (the double
integration then makes the arm stiff at low frequency). ``qdd`` is integrated twice into a
position command (the KR6's servo, like the Yaskawa's, takes positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.controllers import register_controller
from stc.controllers.base import AccelerationIntegrator, solution_info
from stc.controllers.stack_solve import StackSolve, check_compiled_options
from stc.errors import ConfigError
from stc.hierarchy import Resolver
from stc.measurement import Command, Measurement
from stc.papers.p001_belt_grinding.force_mapping import (
    ETA,
    estimate_theta,
    normal_force,
    sensor_frame_trace,
)
from stc.papers.p001_belt_grinding.law import (
    CURVED_GAINS,
    PLANE_GAINS,
    GrindingGains,
    LawSettings,
    SlidingModeILC,
)
from stc.papers.p001_belt_grinding.metrics import grinding_metrics
from stc.papers.p001_belt_grinding.passes import PHASES, PassPlan, PassSchedule
from stc.robot import Robot
from stc.tasks import FrameTask, PostureTask, Stack


@dataclass
class BeltGrindingParams:
    """``[controller]`` of ``belt_grinding``; defaults are 001's values where it gives them."""

    workpiece: str = "auto"  # 001's gain set: "plane" (5.2), "curved" (5.3), or "auto": the
    # scene's ``workpiece_curved`` reading (the operator loads the program for the workpiece)
    plane: GrindingGains = field(default_factory=lambda: GrindingGains(**vars(PLANE_GAINS)))
    curved: GrindingGains = field(default_factory=lambda: GrindingGains(**vars(CURVED_GAINS)))
    law: LawSettings = field(default_factory=LawSettings)
    path: PassPlan = field(default_factory=PassPlan)
    passes: int = 11  # iteration 0 (non-iterative, Table 3's first row) and 10 iterations
    probe: bool = True  # estimate theta by a probing pass first (001 eq. 3)
    theta: float = 0.0  # rad: theta used without a probe
    probe_cycle_s: float = 0.1  # Delta t of eq. (3): one output period
    eta: float = ETA  # 001 eq. (4)
    sensor_mount_angle: float = 0.0  # rad: the sensor axis from the normal at the start pose,
    # turned away from the belt (the fixture's drawing; the belt scene's sensor_angle)
    track_hz: float = 10.0  # Levels 1-2 pole, critically damped
    K3p: float = 1.0  # 000 section 8.1 posture gains
    K3v: float = 3.0
    feedback: str = "command"  # "command" | "measured"
    steady_after_s: float = 2.0  # the steady part of a pass starts this long after contact
    # the stack's rows from one compiled call, certified one tick in check_every
    # (stc.controllers.stack_solve); the Python rows by default
    compiled: bool = False
    check_every: int = 100

    def __post_init__(self):
        check_compiled_options(self.compiled, self.check_every)
        if self.workpiece not in ("auto", "plane", "curved"):
            raise ConfigError(
                "controller.workpiece", f"'auto', 'plane' or 'curved', got {self.workpiece!r}"
            )
        if self.feedback not in ("command", "measured"):
            raise ConfigError(
                "controller.feedback", f"'command' or 'measured', got {self.feedback!r}"
            )
        if self.passes < 1:
            raise ConfigError("controller.passes", f"must be >= 1, got {self.passes!r}")
        for key in ("probe_cycle_s", "eta", "track_hz", "steady_after_s"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) > 0):
                raise ConfigError(f"controller.{key}", f"must be > 0, got {getattr(self, key)!r}")
        for key in ("K3p", "K3v"):
            if not getattr(self, key) >= 0:
                raise ConfigError(f"controller.{key}", f"must be >= 0, got {getattr(self, key)!r}")
        for key in ("theta", "sensor_mount_angle"):
            if not abs(getattr(self, key)) < math.pi / 2:
                raise ConfigError(f"controller.{key}", "must be in (-pi/2, pi/2)")

    def gains_for(self, measurement: Measurement) -> tuple[str, GrindingGains]:
        """The workpiece and its gain set; ``"auto"`` reads the scene's workpiece flag."""
        kind = self.workpiece
        if kind == "auto":
            flag = measurement.extras.get("workpiece_curved")
            if flag is None:
                raise ConfigError(
                    "controller.workpiece",
                    "'auto' needs the scene reading 'workpiece_curved'; set 'plane' or 'curved'",
                )
            kind = "curved" if float(np.ravel(flag)[0]) > 0.5 else "plane"
        return kind, (self.plane if kind == "plane" else self.curved)


@register_controller("belt_grinding", params=BeltGrindingParams)
class BeltGrinding:
    """The 001 controller; see the module docstring."""

    name = "belt_grinding"

    def __init__(self, robot: Robot, params: BeltGrindingParams, resolver: Resolver, Ts: float):
        self.robot, self.p, self.resolver, self.Ts = robot, params, resolver, float(Ts)
        self.schedule = PassSchedule(params.path, params.passes, params.probe)
        self.samples = int(math.ceil(params.path.grind_s / self.Ts)) + 1
        w = 2.0 * math.pi * params.track_hz
        Kp, Kv = w * w, 2.0 * w  # Levels 1-2: critically damped at track_hz
        self.integrator = AccelerationIntegrator(Ts, "position")
        kw = {"drift": "backward", "Ts": Ts}  # Jdot_w qd: 000 pseudo-code line 6
        self.tip = FrameTask("tool", Kp, Kv, "position", name="tip", **kw)  # Level 1
        self.orientation = FrameTask("tool", Kp, Kv, "orientation", name="orientation", **kw)
        posture = PostureTask(params.K3p, params.K3v)  # 000 eq. (31), the robot's q_home
        self.stack = Stack([[self.tip], [self.orientation], [posture]])
        self.rows = StackSolve(self.stack, robot, params.compiled, params.check_every)
        self.feed, self.n = np.asarray(params.path.feed), np.asarray(params.path.normal)
        self.info: dict = {}

    def reset(self, m: Measurement) -> None:
        P = self.p
        if "force_1d" not in m.extras:
            raise ConfigError(
                "scenario.name", "belt_grinding reads the 1-D sensor 'force_1d' of the belt scene"
            )
        self.integrator.reset(m.q, m.qd)
        self.stack.reset()
        self.rows.reset()
        T0 = self.robot.fk(m.q)
        self.p0 = T0[:3, 3].copy()
        self.orientation.set_target(T0)  # the start orientation, held
        self.T_ref = T0.copy()  # Level 1's target: the start orientation (masked out), p_ref
        self.t0 = m.t
        self.workpiece, gains = P.gains_for(m)
        self.law = SlidingModeILC(gains, P.law, self.Ts, self.samples)
        probe_law = LawSettings(**{**vars(P.law), "learning": False})
        self.probe_law = SlidingModeILC(gains, probe_law, self.Ts, self.samples)
        a = P.sensor_mount_angle  # the sensor frame at the start pose (eq. 1, Fig. 2)
        self.axis0 = math.cos(a) * self.n - math.sin(a) * self.feed
        self.tangent0 = math.cos(a) * self.feed + math.sin(a) * self.n
        self.theta_hat = 0.0 if P.probe else P.theta  # before the probe: the sensor as F_n
        self.theta_cycles = np.zeros(0)
        self.trace: list[np.ndarray] = []
        self.prev = ("", -2)
        self.offset = self.w_end = 0.0

    # -- passes -------------------------------------------------------------------------------
    def _transition(self, ph) -> None:
        """Begin and end passes of the law as the schedule moves on."""
        key = (ph.name, ph.index)
        if key == self.prev:
            return
        was_grind, index = self.prev[0] == "grind", self.prev[1]
        self.prev = key
        if was_grind:
            law = self.probe_law if index < 0 else self.law
            law.end_pass()
            self.w_end = self.p.path.w_grind - self.offset
            self.offset = 0.0
            if index < 0:
                self._finish_probe()
        if ph.name == "grind":
            (self.probe_law if ph.index < 0 else self.law).begin_pass()
            self.trace = []

    def _finish_probe(self) -> None:
        """001 eq. (3) over the steady part of the probe's trace."""
        cycle = round(self.p.probe_cycle_s / self.Ts)
        if len(self.trace) > 2 * cycle:
            trace = sensor_frame_trace(np.array(self.trace), self.axis0, self.tangent0)
            self.theta_hat, self.theta_cycles = estimate_theta(trace, cycle)

    # -- one tick ------------------------------------------------------------------------------
    def step(self, m: Measurement) -> Command:
        P, robot = self.p, self.robot
        ph = self.schedule.at(m.t - self.t0)
        self._transition(ph)
        f_n = normal_force(float(m.extras["force_1d"][0]), self.theta_hat, P.eta)  # eq. (6)
        k = round(ph.tau / self.Ts)
        law_info: dict = {}
        k_active = 0
        if ph.name == "grind":
            law = self.probe_law if ph.index < 0 else self.law
            self.offset = law.step(k, f_n)  # 001 eq. (18), (22)-(24)
            law_info, k_active = law.info, law.k_active
            steady = law.active and k - law.k_active >= P.steady_after_s / self.Ts
            if ph.index < 0 and steady:
                self.trace.append(robot.position(m.q))
        (u, w), (ud, wd), (udd, wdd) = self.schedule.reference(ph, self.w_end)
        if ph.name == "grind":
            w -= self.offset  # a positive offset is deeper: against the normal
        p_ref = self.p0 + u * self.feed + w * self.n
        v_ref, a_ref = ud * self.feed + wd * self.n, udd * self.feed + wdd * self.n
        self.T_ref[:3, 3] = p_ref
        zero = np.zeros(3)  # the orientation rows of Level 1 are masked out
        self.tip.set_target(
            self.T_ref, np.concatenate((v_ref, zero)), np.concatenate((a_ref, zero))
        )
        fb = m if P.feedback == "measured" else Measurement(m.t, *self.integrator.state())
        sol = self.rows.solve(self.resolver, fb)  # 000 eq. (29)-(31)
        self.info = {
            **solution_info(sol),
            **self.rows.info(),
            "pass": ph.index,
            "phase": PHASES.index(ph.name),
            "k": k,
            "f_n": f_n,
            "theta_hat": self.theta_hat,
            "offset_m": self.offset,
            "tip_error": float(np.linalg.norm(p_ref - robot.position(m.q))),
            "k_active": k_active,
            **{key: law_info.get(key, 0.0) for key in ("sigma_hat", "delta_ap_mm", "law_active")},
        }
        if not sol.found:  # the loop's policy decides; the controller never applies NaN
            return self.integrator.hold()
        return self.integrator.command(sol.x)

    def metrics(self, records: list[dict]) -> dict:
        """001's figures per pass (``stc.papers.p001_belt_grinding.metrics``)."""
        return grinding_metrics(records, self)
