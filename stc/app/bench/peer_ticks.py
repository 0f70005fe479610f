"""`stc bench --config`: whole ticks, stc's stack tick beside pink's and mink's, on one problem.

The states are those of a recorded closed loop of the config (``t, q, qd``, the wrench), and the
frame targets those its trajectories give at each ``t``, evaluated before the timing for every
tick alike (``stc set_targets`` times apart what that evaluation costs stc). Every callable does
one whole tick on sample ``i``:

- ``pink tick``: ``Configuration.update(q)``, the frame task's target, ``solve_ik`` (daqp);
- ``mink tick``: the same in mink (its MuJoCo model of the arm; only the tool frame);
- ``stc tick <resolver>``: the targets of the tick written into the FrameTasks, the rows of
  every task (``Stack.hierarchy``: kinematics per task, through Pinocchio) and the solve;
- ``stc compiled tick <resolver>``: the same with the rows from one compiled C call
  (:class:`stc.codegen.stack_tick.CompiledStack`, certified against the Python rows one tick in
  ``check_every``, as the controller runs it: those ticks are in the figures; with 1% of the
  calls they are what the p99 reads), and ``... unchecked``, certified at its first call only:
  the hot path alone.

Costs of the peers follow :mod:`stc.app.bench.peers` (position 1, orientation 0.5, posture 1e-3).
The solutions differ (pink and mink solve a weighted least-squares velocity IK, stc a strict
hierarchy in acceleration), so the figures compare the cost of a tick on the same robot, frame
and targets, not the answers.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import numpy as np

from solvers import make_resolver
from stc.codegen.stack_tick import CompiledStack
from stc.measurement import Measurement
from stc.robot import Robot
from stc.stack_config import build_stack
from stc.tasks import FrameTask, Stack

Tick = Callable[[int], object]


def _say(text: str) -> None:
    sys.stderr.write(text + "\n")


class Capture:
    """Delegates to a controller; keeps a copy of every measurement it steps on."""

    def __init__(self, inner):
        self.inner = inner
        self.measurements: list[Measurement] = []

    def reset(self, m) -> None:
        self.inner.reset(m)

    def step(self, m):
        w = None if m.wrench is None else m.wrench.copy()
        self.measurements.append(Measurement(m.t, m.q.copy(), m.qd.copy(), wrench=w))
        return self.inner.step(m)

    @property
    def name(self) -> str:
        return self.inner.name

    @property
    def info(self) -> dict:
        return self.inner.info


def _targets_per_sample(conf, ms: list[Measurement]) -> list[list[tuple]]:
    """Per sample, ``(task, pose, twist, rate)`` of every FrameTask with a trajectory, evaluated
    before the timing (for the peers alike); the task then owns its target arrays, which the
    tick overwrites in place."""
    out = []
    for m in ms:
        conf.set_targets(m.t - ms[0].t)
        out.append([(e.task, e.task.target.copy(), e.task.v_ref.copy(), e.task.a_ref.copy())
                    for e in conf.entries if e.reference is not None])  # fmt: skip
    for task, T, v, a in out[0]:
        task.set_target(T.copy(), v.copy(), a.copy())
    return out


def _write_targets(targets: list[tuple]) -> None:
    for task, T, v, a in targets:
        task.target[...] = T
        task.v_ref[...] = v
        task.a_ref[...] = a


def stc_ticks(
    cfg, robot: Robot, ms: list[Measurement], check_every: int
) -> list[tuple[dict, Tick]]:
    """``[(meta, tick)]``: stc's stack tick with pinv and cascade:daqp-c, Python rows and
    compiled rows (module docstring), each on its own stack built from the config; and, apart,
    the cost of moving the targets along their trajectories (``ConfiguredStack.set_targets``:
    the trajectory and the checked ``FrameTask.set_target``), which the ticks leave out as the
    peers' ticks do (their targets are built before the timing too)."""
    Ts, rtol, t0 = float(cfg.plant["Ts"]), cfg.resolver.rtol, ms[0].t
    out: list[tuple[dict, Tick]] = []
    variants = [(m, b, c, check_every) for m, b in (("pinv", None), ("cascade", "daqp-c"))
                for c in (False, True)]  # fmt: skip
    variants.append(("pinv", None, True, 0))  # the hot path alone: no certificate tick
    for method, backend, compiled, every in variants:
        conf = build_stack(cfg.stack, robot, Ts)
        conf.reset(robot, ms[0].q)
        targets = _targets_per_sample(conf, ms)
        rows: Stack | CompiledStack = conf.stack
        if compiled:  # every 0: certified once, at the first tick only
            rows = CompiledStack(conf.stack, robot, every or 10**12)
        r = make_resolver(method, backend=backend, rtol=rtol)
        key = f"{method}:{backend}" if backend else method
        name = f"stc {'compiled ' if compiled else ''}tick {key}"
        if compiled and not every:
            name += " unchecked"

        def tick(i: int, targets=targets, rows=rows, r=r) -> object:
            _write_targets(targets[i])
            if isinstance(rows, CompiledStack):  # as the stack controller ticks (solve_fused)
                return rows.solve(r, robot, ms[i])
            return r.solve(rows.hierarchy(robot, ms[i]))

        meta = {"name": name, "resolver": key, "compiled_rows": compiled, "n": robot.n,
                "check_every": (every or None) if compiled else None}  # fmt: skip
        out.append((meta, tick))
    conf = build_stack(cfg.stack, robot, Ts)
    conf.reset(robot, ms[0].q)

    def set_targets(i: int) -> None:
        conf.set_targets(ms[i].t - t0)

    out.append(({"name": "stc set_targets", "n": robot.n}, set_targets))
    return out


def certify_rows(cfg, robot: Robot, ms: list[Measurement]) -> dict:
    """The compiled rows against the Python rows on every recorded sample (a stack of its own,
    certified at every tick): the largest relative disagreement, the checks and the failures."""
    conf = build_stack(cfg.stack, robot, float(cfg.plant["Ts"]))
    conf.reset(robot, ms[0].q)
    cs = CompiledStack(conf.stack, robot, check_every=1)
    worst = 0.0
    for m in ms:
        conf.set_targets(m.t - ms[0].t)
        cs.hierarchy(robot, m)
        worst = max(worst, cs.last_disagreement)
    return {"max_rel_vs_python": worst, "checks": cs.checks, "failures": cs.failures}


def frame_targets(cfg, robot: Robot, ms: list[Measurement]) -> list[np.ndarray]:
    """The first FrameTask's target pose at every sample (its trajectory at ``t - t0``)."""
    conf = build_stack(cfg.stack, robot, float(cfg.plant["Ts"]))
    conf.reset(robot, ms[0].q)
    task = conf.of_type(FrameTask)[0].task
    out = []
    for m in ms:
        conf.set_targets(m.t - ms[0].t)
        out.append(task.target.copy())  # type: ignore[attr-defined]
    return out


def peer_ticks(robot: Robot, frame: str, ms: list[Measurement], targets, Ts: float):
    """``[(meta, tick)]``: pink's and mink's whole tick (module docstring); a peer not installed
    is said, not timed."""
    out: list[tuple[dict, Tick]] = []
    try:
        import pink
        import pinocchio as pin
        from pink.tasks import FrameTask as PinkFrame
        from pink.tasks import PostureTask as PinkPosture

        cfg = pink.Configuration(robot.model, robot.data, ms[0].q.copy())
        ptarget = [pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()) for T in targets]
        pframe = PinkFrame(frame, position_cost=1.0, orientation_cost=0.5)
        pposture = PinkPosture(cost=1e-3)
        pposture.set_target(robot.q_home)
        ptasks = [pframe, pposture]

        def pink_tick(i: int) -> object:
            cfg.update(ms[i].q)
            pframe.set_target(ptarget[i])
            return pink.solve_ik(cfg, ptasks, Ts, solver="daqp", safety_break=False)

        out.append(({"name": "pink tick", "solver": "daqp", "n": robot.n}, pink_tick))
    except ImportError:
        _say("  peer      pink not installed (pip install 'stc[bench]')")
    if frame != "tool":
        _say(f"  peer      mink: only the tool frame is a site of the model, not {frame!r}")
        return out
    try:
        import mink

        from sim.model import arm_spec

        model = arm_spec(robot).compile()
        mcfg = mink.Configuration(model, ms[0].q.copy())
        mtarget = [mink.SE3.from_matrix(T) for T in targets]
        mframe = mink.FrameTask("tip", "site", position_cost=1.0, orientation_cost=0.5)
        mposture = mink.PostureTask(model, cost=1e-3)
        mposture.set_target(robot.q_home)
        mtasks = [mframe, mposture]

        def mink_tick(i: int) -> object:
            mcfg.update(ms[i].q)
            mframe.set_target(mtarget[i])
            return mink.solve_ik(mcfg, mtasks, Ts, solver="daqp")

        out.append(({"name": "mink tick", "solver": "daqp", "n": robot.n}, mink_tick))
    except ImportError:
        _say("  peer      mink not installed (pip install 'stc[bench]')")
    return out


def tick_ratios(stats: dict[str, dict], stc_keys: list[str]) -> dict[str, dict]:
    """``pink tick / stc tick`` (and mink's) per stc tick: of the medians and of the best
    repeats' medians."""
    out: dict[str, dict] = {}
    for peer in ("pink tick", "mink tick"):
        if peer not in stats:
            continue
        p = stats[peer]
        out[peer] = {
            k: {
                "median": p["median_us"] / stats[k]["median_us"],
                "best_repeat": p["best_repeat_us"] / stats[k]["best_repeat_us"],
            }  # fmt: skip
            for k in stc_keys
        }
    return out
