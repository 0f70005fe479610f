"""003: integrated sliding-mode algorithms for tracking (PUMA-560 spray painting), velocity level.

The main loop of 003's appendix, run ``substeps`` times per robot period on the readings held
for that period (003 section 7.3 i, viii: robot 5 ms, algorithms 0.5 ms):

.. math::
    \\lambda \\mathrel{+}= T \\dot\\lambda, \\quad p_{ref} = v(\\lambda), \\quad
    p^*_{ref} = \\mathrm{PCA}(\\cdot), \\quad
    \\dot p_d = \\dot p^*_{ref} + K_p (p^*_{ref} - l(q)), \\quad
    \\dot q_d = J^+ \\dot p_d + B b, \\quad \\dot\\lambda = \\mathrm{SAA}(\\dot p_d, \\dot q_d)

(003 eq. (3), (18), kinematic controller, eq. (5), (14)); ``p*_ref_dot`` is the backward
difference of pseudo-code line 7. Eq. (5) is the hierarchy ``J qd = pd_d`` over
``B^T qd = b`` (``B`` an orthonormal basis of the null space of ``J``) given to the resolver; its
answer ``x = qd_d`` is the velocity command. The pinv resolver gives eq. (5) exactly.

The rows come from a :class:`stc.tasks.Stack` of velocity-form tasks over the driven joints:
the tracking level is a :class:`stc.tasks.FrameTask` on the tool point (``mask="position"``,
``form="velocity"``: ``J qd = p*_ref_dot + K_p (p*_ref - l(q))``, line 8, eq. (18)) with the
target ``p*_ref`` and its rate, the null-space level 003's own
:class:`~stc.papers.p003_tracking.tasks.NullSpaceTask` with the RRS's ``b``.

QP-native variant (a different controller, compared, not claimed equal): when the resolver poses
switching rows natively (its ``qp_native``, e.g. ``cascade:daqp:native``) the PC and RR
constraints are control-barrier rows of the QPs instead of the PCA and RRS:
``K grad^T qd <= -sigma`` (``phi <= 0`` of 003 eq. (17), (25) on the commanded velocity), the PC
rows on the robot's point at level 1 (the tracking objective is kept as well as they allow), the
RR rows at level 2 (within the null space). The SAA is kept. The PC rows are a velocity-form
:class:`stc.tasks.PlaneTask` (003's canvas, ``activation="always"``), the RR rows 003's
:class:`~stc.papers.p003_tracking.tasks.RedundancyBarrierTask`.

``controller.switching = "discrete"`` (docs/discrete-switching.md), with a resolver that solves
inequality rows (the pinv, the cascade): the PC and RR constraints replace the PCA and RRS as
well, posed one robot period ``Ts`` ahead (the readings, hence ``q``, change once per robot
period): ``(K + Ts) grad^T qd <= -sigma`` (003 eq. (17), (25) at ``q + Ts qd``), inequality rows
present at every solve, each constraint set on a level of its own above the task it guards, so
that it is hard: PC with the joint speed limits ``|qd| <= qd_max - speed_margin`` (003
section 7.3 v, which in the paper only the SAA serves), tracking, RR, null space. The SAA is
kept, on ``J qd_d`` as in the QP-native variant.
"""

from __future__ import annotations

import numpy as np

from stc.controllers import register_controller
from stc.controllers.base import solution_info
from stc.controllers.stack_solve import StackSolve
from stc.errors import ConfigError
from stc.hierarchy import Hierarchy, Resolver, Status
from stc.measurement import Command, Measurement
from stc.papers.p003_tracking.constraints import PC_GRAD, rr_approach, rr_names, tick_kinematics
from stc.papers.p003_tracking.params import TrackingParams, flower_reference
from stc.papers.p003_tracking.sm import (
    PathConditioning,
    RedundancyResolution,
    SpeedAutoRegulation,
)
from stc.papers.p003_tracking.tasks import NullSpaceTask, RedundancyBarrierTask
from stc.robot import Robot
from stc.tasks import FrameTask, JointSpeedLimitTask, PlaneTask, Stack, TaskBase

TASK_DIM = 3  # the tracked point [x y z] (003 section 7): m = 3, redundancy n - m

__all__ = [
    "PathConditioning",
    "RedundancyResolution",
    "SpeedAutoRegulation",
    "Tracking",
    "TrackingParams",
    "null_space_basis",
]


def null_space_basis(J: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Orthonormal basis ``(n, n - m)`` of the null space of a full-row-rank ``J`` (by SVD).

    With ``previous``, the basis is turned within the null space to the one closest to it
    (orthogonal Procrustes): the SVD's choice inside a multi-dimensional null space may flip or
    rotate between ticks, and ``f_RR`` is filtered in these coordinates (003 eq. (27)).
    """
    m = J.shape[0]
    B = np.linalg.svd(J)[2][m:].T
    if previous is not None:
        U, _, Vt = np.linalg.svd(B.T @ previous)
        B = B @ (U @ Vt)
    return B


@register_controller("tracking", params=TrackingParams)
class Tracking:
    """The 003 controller; see the module docstring."""

    name = "tracking"

    def __init__(self, robot: Robot, params: TrackingParams, resolver: Resolver, Ts: float):
        n = len(params.q_mid)
        if robot.n < n:
            raise ConfigError("controller.q_mid", f"{n} joints, the robot has {robot.n}")
        self.robot, self.p, self.resolver, self.Ts = robot, params, resolver, float(Ts)
        self.n, self.T = n, self.Ts / params.substeps  # 003 section 7.3 viii
        self.native = bool(getattr(resolver, "qp_native", False))  # asked, not read off the name
        self.discrete = params.switching == "discrete"
        if self.native and self.discrete:
            raise ConfigError(
                "controller.switching",
                "'discrete' poses inequality rows, which a QP-native resolver does not take",
            )
        self.barriers = self.native or self.discrete  # PC and RR as rows instead of PCA and RRS
        self.saa = SpeedAutoRegulation(params, self.T)
        self.pca = PathConditioning(params, self.T)
        self.K_rr = rr_approach(params)
        self.rrs = RedundancyResolution(params, self.T, self.K_rr, n - TASK_DIM)
        self.rr_names = rr_names(n)
        self.info: dict = {}
        self.track = FrameTask(  # line 8, 003 eq. (18): on the tracked (tool) point
            "tool", kp=params.K_p, mask="position", form="velocity", name="tracking"
        )
        self.null = NullSpaceTask("null_space", (n, n - TASK_DIM))  # 003 eq. (5), level 2
        levels: list[list[TaskBase]] = [[self.track], [self.null]]
        if self.native:  # the barrier rows of 003 eq. (17), (25)
            P = params
            self.pc = PlaneTask.canvas(
                P.y_a, P.y_b, P.z_c, P.z_d, K=P.K_pc, form="velocity", activation="always",
                name="pc",
            )  # fmt: skip
            self.rr = RedundancyBarrierTask(self.K_rr, "rr")
            levels = [[self.track, self.pc], [self.null, self.rr]]
        if self.discrete:  # each constraint set hard, above the task it guards
            P = params
            self.pc = PlaneTask.canvas(
                P.y_a, P.y_b, P.z_c, P.z_d, K=P.K_pc, form="velocity", name="pc",
                switching="discrete", Ts=self.Ts,
            )  # fmt: skip
            self.rr = RedundancyBarrierTask(self.K_rr, "rr", switching="discrete", Ts=self.Ts)
            # the joint speed limit qd_max (003 section 7.3 v) as a hard row beside PC: the
            # SAA only slows the path, so without it the joints ran 12.7 % over (sensed qd).
            # |qd| <= qd_max on the commanded velocity (held for the robot period); the held
            # joints' rows have zero columns in the stack
            limit = np.ones(robot.n) * max(P.qd_max)
            limit[:n] = P.qd_max
            self.speed = JointSpeedLimitTask(
                limit=limit, form="velocity", name="joint_speed", switching="discrete",
                Ts=self.Ts, switching_margin=P.speed_margin,
            )  # fmt: skip
            levels = [[self.pc, self.speed], [self.track], [self.rr], [self.null]]
        self.stack = Stack(levels, joints=range(n))  # joint 6 held (003 section 7)
        if params.compiled:  # NullSpaceTask's compiler; the barrier variants: NotCompilable
            import stc.papers.p003_tracking.compiled_rows  # noqa: F401
        self.rows = StackSolve(self.stack, robot, params.compiled, params.check_every)

    @property
    def initial_q(self) -> np.ndarray:
        """003 section 7.3 xiii: where the run starts (the undriven joints at 0)."""
        q = np.zeros(self.robot.n)
        q[: self.n] = self.p.q0
        return q

    def reset(self, m: Measurement) -> None:
        for alg in (self.saa, self.pca, self.rrs):
            alg.reset()
        self.lam, self.lam_dot = 0.0, 0.0
        self.p_star = flower_reference(0.0)  # p_ref*(0) = p_ref(0), at rest
        self.p_star_dot = np.zeros(3)
        self.qd_d = np.zeros(self.n)
        self.B: np.ndarray | None = None
        self.stack.reset()
        self.rows.reset()

    def _hierarchy(self, m: Measurement, kin, B, b) -> Hierarchy:
        """003 eq. (5) as two levels from the stack; the QP-native variant adds the barrier
        rows. The tracking target (``p*_ref`` and its rate) is set before."""
        self.null.set(B, b)
        if self.barriers:
            self.rr.set(kin.sigma_rr, kin.grad_rr)
        return self.rows.hierarchy(m)

    def _set_reference(self, p_star: np.ndarray, p_star_dot: np.ndarray) -> None:
        """The tracking task's target: ``p*_ref`` and its rate ``p*_ref_dot``."""
        self.track.set_target_position(p_star, velocity=p_star_dot)

    def step(self, m: Measurement) -> Command:
        P, n, T = self.p, self.n, self.T
        kin = tick_kinematics(self.robot, m.q, P)  # q is held for the robot period
        B_raw = null_space_basis(kin.J)
        B = null_space_basis(kin.J, self.B) if (P.align_basis and self.B is not None) else B_raw
        jump = 0.0 if self.B is None else float(np.linalg.norm(B_raw - self.B))
        self.B = B
        pc_hits, rr_hits = np.zeros(len(PC_GRAD)), np.zeros(len(self.K_rr))
        sigma_star_max = np.full(len(PC_GRAD), -np.inf)
        sa_on = np.ones_like(self.saa.u)
        status, solve_s, sol, failed = Status.SOLVED, 0.0, None, 0
        for _ in range(P.substeps):
            self.lam = min(self.lam + T * self.lam_dot, P.lambda_end)  # line 3
            p_ref = flower_reference(self.lam)  # line 4, 003 eq. (3), (40)
            prev = self.p_star  # line 5
            if self.barriers:  # the constraints are the QP's; the reference is not bent
                self.p_star = p_ref
            else:
                self.p_star = self.pca.step(p_ref, self.p_star, self.p_star_dot)  # line 6
                pc_hits += self.pca.active
            self.p_star_dot = (self.p_star - prev) / T  # line 7
            sigma_star_max = np.maximum(sigma_star_max, self.pca.sigma(self.p_star))
            self._set_reference(self.p_star, self.p_star_dot)  # line 8 (the tracking task's)
            qd_rr = m.qd[:n] if P.rr_velocity == "measured" else self.qd_d
            if self.barriers:
                b = np.zeros(n - TASK_DIM)  # b_c = 0 (003 section 7.3 ii)
            else:
                b = self.rrs.step(kin.sigma_rr, kin.grad_rr, qd_rr, B)  # line 9
                rr_hits += self.rrs.active
            h = self._hierarchy(m, kin, B, b)
            pd_d = h.levels[1 if self.discrete else 0].tasks[0].b  # line 8, eq. (18): J qd = pd_d
            sol = self.resolver.solve(h)  # line 10, eq. (5)
            solve_s += sol.solve_time_s
            if sol.found:
                self.qd_d = sol.x
            else:  # hold the previous command for this sub-period; the loop counts the tick
                failed += 1
                status = sol.status if status is Status.SOLVED else status
            if self.barriers:  # which barrier rows bind (phi of the commanded motion ~ 0)
                ahead = self.Ts if self.discrete else 0.0  # discrete: phi one period ahead
                pd_c = kin.J @ self.qd_d
                self.pca.phi = self.pca.sigma(kin.p) + (P.K_pc + ahead) * (PC_GRAD @ pd_c)
                self.rrs.phi = kin.sigma_rr + (self.K_rr + ahead) * (kin.grad_rr @ self.qd_d)
                pc_hits += self.pca.phi >= -P.zero_threshold
                rr_hits += self.rrs.phi >= -P.zero_threshold
            # line 11; the native QP may not meet level 1 (eq. 4), so its SAA sees the
            # workspace velocity it commands, J qd_d (= pd_d whenever level 1 is met)
            pd_sa = kin.J @ self.qd_d if self.barriers else pd_d
            self.lam_dot = self.saa.step(pd_sa, self.qd_d)
            sa_on = np.minimum(sa_on, self.saa.u)
        if sol is None:  # substeps set below 1 after the params were checked
            raise ConfigError("controller.substeps", f"must be an integer >= 1, got {P.substeps!r}")
        s = np.linalg.svd(kin.J, compute_uv=False)
        self.info = {
            **solution_info(sol),
            **self.rows.info(),
            "status": status.value,
            "solve_us": solve_s * 1e6,
            "failed_substeps": failed,
            "lambda": self.lam,
            "lambda_dot": self.lam_dot,
            "f_sa": self.saa.f.copy(),
            "u_sa_min": sa_on,
            "sigma_sa": self.saa.sigma.copy(),
            "p": kin.p,
            "p_ref": p_ref,
            "p_ref_star": self.p_star.copy(),
            "f_pc": self.pca.f.copy(),
            "phi_pc": self.pca.phi.copy(),
            "sigma_pc_star_max": sigma_star_max,
            "pc_active": pc_hits / P.substeps,
            "pd_d": pd_d,
            "qd_d": self.qd_d.copy(),
            "pd_cmd": kin.J @ self.qd_d,  # = pd_d when level 1 is met (003 eq. (4))
            "pd_meas": kin.J @ m.qd[:n],  # the tracked point's velocity, from the readings
            "sigma_rr": kin.sigma_rr,
            "phi_rr": self.rrs.phi.copy(),
            "rr_active": rr_hits / P.substeps,
            "f_rr": self.rrs.f.copy(),
            "beta": kin.beta,
            "q_norm": kin.q_norm,
            "link_points": kin.points,
            "basis_jump": jump,
            "j_cond": float(s[-1] / s[0]),
        }
        cmd = np.zeros(self.robot.n)
        cmd[:n] = self.qd_d  # the sixth joint turns about the gun axis: held still
        return Command("velocity", cmd)

    def metrics(self, records: list[dict]) -> dict:
        """003's figures from the tick log (``stc.papers.p003_tracking.metrics``)."""
        from stc.papers.p003_tracking.metrics import tracking_metrics

        return tracking_metrics(records, self.p, self.Ts, self.initial_q)
