"""The generic controller of a config's task stack: ``[scenario] controller = "stack"``.

Each tick: move every FrameTask's target along its trajectory, compute every task's rows
(:mod:`stc.tasks`), solve the hierarchy with the resolver it was given, and turn the answer into
the joint command: in acceleration form ``qdd`` is integrated
(:class:`~stc.controllers.base.AccelerationIntegrator`); in velocity form (every task
``form = "velocity"``, 003's kinematic control) ``qd`` is the velocity command, or integrated once
into a position command.
The stack is the ``[stack]`` table (:mod:`stc.stack_config`); ``[controller]`` holds only how
the command is sent. The tick log gets what the paper controllers log, so that the generic plots,
replay and metrics read it the same way: the solve (``status``, ``ranks``...), the first
ForceTask's ``phi``, ``sigma`` and ``gain``, the first FrameTask's position ``pose``, its
reference ``pose_ref`` and ``tip_error``, and ``phi_<name>`` of every switching task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stc.controllers import register_controller
from stc.controllers.base import AccelerationIntegrator, solution_info
from stc.controllers.stack_solve import StackSolve, check_compiled_options
from stc.errors import ConfigError
from stc.hierarchy import Resolver
from stc.measurement import Command, Measurement
from stc.robot import Robot
from stc.stack_config import ConfiguredStack, build_stack
from stc.tasks import ForceTask, FrameTask
from stc.tasks.base import UNKNOWN_ORDER


@dataclass
class StackParams:
    """``[controller]`` of ``stack``."""

    command: str = "position"  # how the answer reaches the robot: "position" or "velocity"
    final_window_s: float = 1.0  # metrics: the force at the end is the mean over this window
    # metrics, where the scene logs no x_contact: in contact while |F| on the force rows is above
    contact_threshold_N: float = 0.5
    # the rows of every level from one compiled C call (stc.codegen.stack_tick), certified
    # against the Python rows one tick in check_every (the Python rows answer where they differ)
    compiled: bool = False
    check_every: int = 100

    def __post_init__(self):
        check_compiled_options(self.compiled, self.check_every)
        if self.command not in ("position", "velocity"):
            raise ConfigError(
                "controller.command", f"must be 'position' or 'velocity', got {self.command!r}"
            )
        for key in ("final_window_s", "contact_threshold_N"):
            v = getattr(self, key)
            if isinstance(v, bool) or not (math.isfinite(v) and v > 0):
                raise ConfigError(f"controller.{key}", f"must be > 0, got {v!r}")


@register_controller("stack", params=StackParams, tables=("stack",))
class StackController:
    """Runs any ``[stack]`` (module docstring)."""

    name = "stack"

    def __init__(
        self, robot: Robot, params: StackParams, resolver: Resolver, Ts: float, stack=None
    ):
        self.robot, self.params, self.resolver, self.Ts = robot, params, resolver, float(Ts)
        self.config: ConfiguredStack = build_stack(stack or {}, robot, Ts)
        self.integrator = AccelerationIntegrator(Ts, params.command)
        forces = [e.task for e in self.config.of_type(ForceTask)]
        frames = self.config.of_type(FrameTask)
        self.force: ForceTask | None = forces[0] if forces else None  # type: ignore[assignment]
        self.frame = frames[0] if frames else None
        self.frame_task: FrameTask | None = self.frame.task if self.frame else None  # type: ignore[assignment]
        # the position rows the first FrameTask sets (world axes; all three in local axes, where
        # a row is no world axis): its tracking error is measured on those
        self.tracked = np.ones(3, dtype=bool)
        if self.frame_task is not None and self.frame_task.reference == "world":
            self.tracked = self.frame_task.mask[:3].copy()
        self.form = self.config.stack.form  # the unknown: qdd (acceleration) or qd (velocity)
        constraint_order = UNKNOWN_ORDER[self.form] - 1  # phi(q, qd) of order 1 or 0
        self.switching = [e.task for e in self.config.entries if e.task.order == constraint_order]
        self.info: dict = {}
        self.t0 = 0.0
        # NotCompilable names a task the compiler does not take
        self.rows = StackSolve(self.config.stack, robot, params.compiled, params.check_every)
        self.compiled = self.rows.compiled

    @property
    def stack(self):
        return self.config.stack

    def reset(self, m: Measurement) -> None:
        self.integrator.reset(m.q, m.qd)
        self.config.reset(self.robot, m.q)
        self.rows.reset()
        self.t0 = m.t

    def step(self, m: Measurement) -> Command:
        self.config.set_targets(m.t - self.t0)
        sol = self.rows.solve(self.resolver, m)
        info = {**solution_info(sol), **self.rows.info()}
        if self.force is not None:
            info.update(phi=self.force.phi.copy(), sigma=self.force.sigma.copy())
            info["gain"] = np.array(self.force.gain_law.gain, dtype=float)
        if self.frame_task is not None:
            ft = self.frame_task
            assert ft.target is not None  # set at reset
            p = self.robot.frame_pose(m.q, ft.frame)[:3, 3].copy()
            info.update(pose=p, pose_ref=ft.target[:3, 3].copy())
            info["tip_error"] = float(np.linalg.norm((ft.target[:3, 3] - p)[self.tracked]))
        for task in self.switching:
            if task is not self.force:
                phi = getattr(task, "phi")  # noqa: B009 - every switching task of stc.tasks has one
                info[f"phi_{task.name}"] = np.array(phi, dtype=float, ndmin=1)
        self.info = info
        if self.form == "velocity":
            return self._velocity_command(sol.x if sol.found else None)
        if not sol.found:  # the loop's policy decides; the controller never applies NaN
            return self.integrator.hold()
        return self.integrator.command(sol.x)

    def _velocity_command(self, qd: np.ndarray | None) -> Command:
        """Velocity form: the answer is ``qd``, sent as it is or integrated once (explicit Euler
        on the commanded position); without an answer, the joints stop (``qd = 0``)."""
        q, _ = self.integrator.state()
        qd = np.zeros_like(q) if qd is None else qd
        if self.params.command == "velocity":
            return Command("velocity", qd)
        q = q + self.Ts * qd
        self.integrator.reset(q, qd)  # the commanded state, kept for the next tick
        return Command("position", q, qd)

    def metrics(self, records: list[dict]) -> dict:
        """Force (rmse, final mean, contact lost) and tracking (rmse) figures of a tick log.

        Contact is the scene's ``x_contact`` where it logs one, else a measured force above
        ``contact_threshold_N`` on a force row; the force figures count the ticks in contact from
        the first contact on.
        Tracking is the first FrameTask's position error (on the position rows it sets) once its
        trajectory has started.
        """
        out: dict = {}
        t = np.array([r["t"] for r in records])
        if self.force is not None and "wrench" in records[0]:
            F = np.array([np.asarray(r["wrench"])[self.force.rows] for r in records])
            if "x_contact" in records[0]:
                contact = np.array([r["x_contact"][0] for r in records]) > 0.5
            else:
                contact = np.any(np.abs(F) > self.params.contact_threshold_N, axis=1)
            first = int(np.argmax(contact)) if contact.any() else len(records)
            after = np.arange(len(records)) >= first
            on = contact & after
            out["first_contact_s"] = float(t[first] - t[0]) if first < len(t) else math.nan
            out["contact_lost_s"] = float(self.Ts * np.count_nonzero(after & ~contact))
            err = F - self.force.target
            if on.any():
                out["force_rmse_N"] = float(np.sqrt(np.mean(err[on] ** 2)))
                out["force_mean_N"] = float(np.mean(F[on][:, 0]))
            final = on & (t >= t[-1] - self.params.final_window_s)
            out["force_final_N"] = float(np.mean(F[final][:, 0])) if final.any() else math.nan
            out["force_target_N"] = float(self.force.target[0])
        if self.frame is not None and "pose" in records[0]:
            start = getattr(self.frame.trajectory, "start_s", 0.0)
            moving = t - t[0] >= start
            e = np.array([np.subtract(r["pose_ref"], r["pose"]) for r in records])[:, self.tracked]
            rms = np.sqrt(np.mean(np.sum(e[moving] ** 2, axis=1))) if moving.any() else math.nan
            out["tracking_rmse_m"] = float(rms)
        return out
