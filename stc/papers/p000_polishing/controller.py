"""000: adaptive sliding-mode force control for surface treatment (Sawyer), three levels.

Level 1, equality SMC on the tool-frame force and torques (000 eq. (22)-(28)):
``sigma = [F_z - F_z,ref, F_alpha, F_beta]``, ``phi = sigma + K_c dsigma/dt``,
``A_1 = -K_c H J_n``, ``b_1 = -Wbar sign(phi) u+`` (gain law of stc.gains).
Level 2, tracking (000 eq. (29)-(30)): ``A_2 = J`` (analytic, RPY),
``b_2 = pdd_ref + K_Tv (pd_ref - pd) + K_Tp (p_ref - p) - Jdot qd``.
Level 3, home posture (000 eq. (31)): ``A_3 = I``, ``b_3 = -K_3v qd + K_3p (q0 - q)``.
``qdd_c`` is integrated once into the joint velocity command (pseudo-code line 23).

The rows come from :mod:`stc.tasks` (a ``Stack`` of ``ForceTask``, ``FrameTask`` in the
paper's reading :data:`PAPER_READING`, ``PostureTask``); 000's own parts stay here: the gain
law's parameters, the circle reference, the rank abort of section 4.4, the metrics.

Sign of Level 1. stc's wrench is what the environment exerts on the tool, in the tool frame
(z out of the flange, into the surface), so pressing deeper makes ``F_z`` more negative and
tilting the face makes a restoring torque: ``dF/ds = -K_s`` with ``K_s > 0``. The paper folds
``K_s`` into ``Wbar`` (eq. 28) and writes ``A_1 = K_c H J_n`` for its sensor's convention; with
ours the folded stiffness is negative, hence ``A_1 = -K_c H J_n`` (docs/controllers/000.md).

Derivatives are backward differences, as in the pseudo-code (lines 4-7); the reading of eq. (30)
is the paper's equation (the pseudo-code's line 9 has the error signs flipped;
docs/controllers/000.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.controllers import register_controller
from stc.controllers.base import AccelerationIntegrator, solution_info
from stc.controllers.stack_solve import StackSolve, check_compiled_options
from stc.errors import ConfigError, InputValueError, RunAborted
from stc.gains import GainParams, SwitchingGain, chattering_band
from stc.hierarchy import Resolver
from stc.measurement import Command, Measurement
from stc.robot import Robot
from stc.rotations import rpy_to_matrix
from stc.tasks import ForceTask, FrameTask, PostureTask, Stack

H_ROWS = (2, 3, 4)  # 000 eq. (26): z, alpha, beta of [v; w] in the tool frame (contiguous)
#: Level 2 as 000 writes it: p = [x y z roll pitch yaw], J = T J_n (eq. (29)), Jdot and the
#: reference's rates by backward differences (pseudo-code lines 4-6)
PAPER_READING = {"orientation": "rpy", "drift": "backward", "target_rates": "backward"}


@dataclass
class SurfaceTreatmentParams:
    """``[controller]`` of ``surface_treatment``; defaults are 000 section 8.1."""

    Kc: list[float] = field(default_factory=lambda: [0.15, 0.15, 0.15])  # s
    Fz_ref: float = -15.0  # N
    gains: GainParams = field(default_factory=GainParams)
    K_Tp: float = 3.0  # 1/s^2
    K_Tv: float = 5.0  # 1/s
    K3p: float = 1.0
    K3v: float = 3.0
    q0: list[float] = field(
        default_factory=lambda: [0.003, -0.577, 0.002, 2.044, -0.067, 0.104, 3.382]
    )
    radius: float = 0.08  # m, circle reference (000 section 8.1)
    period: float = 10.0  # s
    circle_start_s: float = 2.0  # the reference waits at the start while contact settles
    center_offset: list[float] = field(default_factory=lambda: [-0.08, 0.0])  # m, from start
    fixed_point: bool = False  # 000 reorientation run: a fixed reference point
    # the stack's rows from one compiled call, certified one tick in check_every
    # (stc.controllers.stack_solve); the Python rows by default. Not with [resolver]
    # compiled_tick, which compiles the whole tick.
    compiled: bool = False
    check_every: int = 100

    def __post_init__(self):
        check_compiled_options(self.compiled, self.check_every)
        if len(self.Kc) != 3 or any(not (k > 0) for k in self.Kc):
            raise ConfigError("controller.Kc", f"needs 3 values > 0, got {self.Kc!r}")
        if len(self.gains.W) != 3:
            raise ConfigError("controller.gains.W", f"needs 3 weights, got {self.gains.W!r}")
        for key in ("K_Tp", "K_Tv", "K3p", "K3v", "radius", "circle_start_s"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ConfigError(f"controller.{key}", f"must be >= 0, got {getattr(self, key)!r}")
        if not self.period > 0:
            raise ConfigError("controller.period", f"must be > 0, got {self.period!r}")


@register_controller("surface_treatment", params=SurfaceTreatmentParams)
class SurfaceTreatment:
    """The 000 controller; see the module docstring."""

    name = "surface_treatment"

    def __init__(self, robot: Robot, params: SurfaceTreatmentParams, resolver: Resolver, Ts):
        if len(params.q0) != robot.n:
            raise ConfigError("controller.q0", f"needs {robot.n} values, got {len(params.q0)}")
        self.robot, self.p, self.resolver, self.Ts = robot, params, resolver, float(Ts)
        self.integrator = AccelerationIntegrator(Ts, "velocity")  # pseudo-code line 23
        gain = SwitchingGain(params.gains, Ts, rows=3)  # 000 eq. (13)-(17)
        # Level 1, 000 eq. (22)-(28): sigma = [F_z - F_z,ref, F_alpha, F_beta] (eq. (23)-(25))
        self.force = ForceTask(H_ROWS, [params.Fz_ref, 0.0, 0.0], gain, params.Kc, "tool")
        kw = {"name": "tracking", "Ts": Ts, **PAPER_READING}
        self.tracking = FrameTask("tool", params.K_Tp, params.K_Tv, **kw)  # 000 eq. (29)-(30)
        self.posture = PostureTask(params.K3p, params.K3v, target=params.q0)  # 000 eq. (31)
        self.stack = Stack([[self.force], [self.tracking], [self.posture]])
        self.rows = StackSolve(self.stack, robot, params.compiled, params.check_every)
        self.info: dict = {}

    def reset(self, m: Measurement) -> None:
        self.integrator.reset(m.q, m.qd)
        self.stack.reset()
        self.rows.reset()
        self.start = self.robot.pose(m.q)  # [x y z roll pitch yaw]
        self.t0 = m.t
        self.center = self.start[:2] + np.asarray(self.p.center_offset)
        self.angle0 = math.atan2(*(self.start[:2] - self.center)[::-1])

    def reference(self, t: float) -> np.ndarray:
        """Pose reference: the start pose, its x-y moving on the circle after a wait."""
        p = self.start.copy()
        if self.p.fixed_point:
            return p
        tau = max(0.0, t - self.t0 - self.p.circle_start_s)
        a = self.angle0 + 2.0 * math.pi * tau / self.p.period
        p[0] = self.center[0] + self.p.radius * math.cos(a)
        p[1] = self.center[1] + self.p.radius * math.sin(a)
        return p

    def step(self, m: Measurement) -> Command:
        if m.wrench is None:
            raise InputValueError("surface_treatment needs the F/T wrench (000 eq. (23)-(25))")
        self.tracking.set_target(self.reference(m.t))  # p_ref of 000 eq. (30)
        hierarchy = self.rows.hierarchy(m)  # 000 eq. (27), (29), (31)
        sol = self.resolver.solve(hierarchy)
        if sol.level_ranks[0] < len(H_ROWS):
            # 000 section 4.4: L_g phi not full row rank (the resolver's own rank decision, the
            # rtol of 000 section 7): the constraints are not guaranteed, abort before moving
            s = np.linalg.svd(hierarchy.levels[0].tasks[0].A, compute_uv=False)
            raise RunAborted(
                f"t = {m.t:.3f} s: Level 1 lost row rank (singular values {s.round(6)}, "
                f"smallest/largest {s[-1] / s[0]:.2e}, rank {sol.level_ranks[0]} < 3): "
                "singular configuration, 000 section 4.4"
            )
        g = self.force.gain
        # the compiled rows keep no pose in the task: the same rpy pose from the robot
        pose = self.tracking.pose if self.rows.compiled is None else self.robot.pose(m.q)
        self.info = {
            **solution_info(sol),
            **self.rows.info(),
            "phi": self.force.phi,
            "sigma": self.force.sigma,
            "gain": g,
            "band": chattering_band(g, self.Ts),  # 000 eq. (12)
            "pose": pose,
            "pose_ref": self.tracking.target,
        }
        if not sol.found:
            return self.integrator.hold()
        return self.integrator.command(sol.x)  # pseudo-code line 23

    def metrics(self, records: list[dict]) -> dict:
        """000's figures from a tick log (scene truths are the ``x_`` fields of the polishing
        scene: contact, lift, plate normal)."""
        P, Ts = self.p, self.Ts
        t = np.array([r["t"] for r in records])
        Fz = np.array([r["wrench"][2] for r in records])
        phi_z = np.array([r["phi"][0] for r in records])
        g_z = np.array([r["gain"][0] for r in records])
        out: dict = {}
        contact = np.array([r.get("x_contact", [1.0])[0] for r in records]) > 0.5
        first = int(np.argmax(contact)) if contact.any() else len(records)
        after = np.arange(len(records)) >= first
        on = contact & after
        out["first_contact_s"] = float(t[first]) if first < len(t) else float("nan")
        out["contact_lost_s"] = float(Ts * np.count_nonzero(after & ~contact))
        if on.any():
            out["force_rmse_N"] = float(np.sqrt(np.mean((Fz[on] - P.Fz_ref) ** 2)))
            out["force_mean_N"] = float(np.mean(Fz[on]))
        if "x_plate_normal" in records[0]:
            tilt = []
            for r in records:
                z_tool = rpy_to_matrix(r["pose"][3:])[:, 2]
                cos = float(np.clip(-z_tool @ np.asarray(r["x_plate_normal"]), -1.0, 1.0))
                tilt.append(math.acos(cos))
            out["tilt_rms_rad"] = float(np.sqrt(np.mean(np.square(np.array(tilt)[on]))))
        circle = t - t[0] >= P.circle_start_s
        e_xy = np.array([np.subtract(r["pose_ref"][:2], r["pose"][:2]) for r in records])
        # undefined (NaN, null in metrics.json) when the run ends before the circle starts
        out["tracking_rmse_m"] = (
            float(np.sqrt(np.mean(np.sum(e_xy[circle] ** 2, axis=1)))) if circle.any() else math.nan
        )
        if "x_lift" in records[0]:
            lift = np.array([r["x_lift"][0] for r in records])
            soft, rest = on & (lift > 0.5), on & (lift < 1e-6)
            out["gain_soft_phase"] = float(np.mean(g_z[soft])) if soft.any() else float("nan")
            out["gain_rest_phase"] = float(np.mean(g_z[rest])) if rest.any() else float("nan")
        # sliding mode kept: phi_z changed sign within the gain law's relax window
        w = P.gains.relax + 1
        s = np.sign(phi_z)
        changed = [
            (s[k - w + 1 : k + 1].max() > 0) and (s[k - w + 1 : k + 1].min() < 0)
            for k in range(w - 1, len(s))
        ]
        kept = np.array([False] * (w - 1) + changed)
        out["sm_kept_fraction"] = float(np.mean(kept[on])) if on.any() else 0.0
        # 000 eq. (12) in phi's units (N): Ts u+ W with W = Wbar K_s (eq. 28); K_s is the scene's
        # true plate stiffness (the contact and servo in series make the real one a bit lower)
        k = np.array([r.get("x_plate_stiffness", [np.nan])[0] for r in records])
        band = Ts * g_z * k
        out["chattering_band"] = float(np.median(band[on])) if on.any() else float("nan")
        # 000 eq. (11) for the force row, per tick: the gain is adequate when the switching
        # action beats the drift, u+ W_z > |L_f phi_z|. L_f phi_z is estimated from the log as
        # dphi_z/dt - L_g phi_z u, where L_g phi u = -K_s g sign(phi) when Level 1 is met (eq. 27
        # with K_s folded back in): the true plate stiffness stands for K_s, one tick late.
        dphi = np.diff(phi_z) / Ts
        Lf = dphi + (k * g_z * np.sign(phi_z))[:-1]
        adequate = (k * g_z)[:-1] > np.abs(Lf)
        on1 = on[1:] & np.isfinite(Lf)
        out["sm_adequate_fraction"] = float(np.mean(adequate[on1])) if on1.any() else float("nan")
        if on.any():  # measured: the spread of phi_z while sliding, against the bound (eq. 12)
            lo, hi = np.percentile(phi_z[on & kept], [5, 95]) if (on & kept).any() else (0, 0)
            out["phi_band_measured"] = float(hi - lo)
        return out
