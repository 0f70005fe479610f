"""(b) of `stc bench`: the full control tick of every paper controller, inside its closed loop.

Each example config is built as ``stc run`` builds it (:func:`stc.app.experiment.build_closed_loop`)
and run for a few seconds; every ``controller.step`` is timed with ``perf_counter_ns`` (the
tick: kinematics, rows, gains, solve, integration), and the solve's own time comes from the
same ticks' ``info["solve_us"]``, so that "tick / solve" is a ratio of one run. Timing inside
the loop keeps the tick in its real context (caches touched by the physics in between); the
first ``warmup`` ticks are dropped (numba and solver set-up).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from stc.config import ResolverConfig, load_config

CONFIGS = Path(__file__).parents[3] / "examples" / "configs"
#: paper -> its example config (the paper's controller and scene)
PAPER_CONFIGS = {
    "000": "polishing_sawyer.toml",
    "001": "grinding_belt.toml",
    "002": "sanding_kr6.toml",
    "003": "spray_puma560.toml",
}


class TimedController:
    """Delegates to ``inner``; keeps the wall time of every ``step`` in nanoseconds."""

    def __init__(self, inner):
        self.inner = inner
        self.step_ns: list[int] = []
        self.solve_us: list[float] = []

    def reset(self, m) -> None:
        self.inner.reset(m)

    def step(self, m):
        t0 = time.perf_counter_ns()
        command = self.inner.step(m)
        self.step_ns.append(time.perf_counter_ns() - t0)
        self.solve_us.append(float(self.inner.info.get("solve_us", np.nan)))
        return command

    @property
    def name(self) -> str:
        return self.inner.name

    @property
    def info(self) -> dict:
        return self.inner.info


def tick_stats(step_ns: list[int], solve_us: list[float], repeats: int, warmup: int) -> dict:
    """Median and p99 of the tick and of its solve; spread of the per-chunk tick medians."""
    tick = np.asarray(step_ns[warmup:], dtype=float) / 1e3
    solve = np.asarray(solve_us[warmup:], dtype=float)
    chunks = [np.median(c) for c in np.array_split(tick, repeats) if c.size]
    med = float(np.median(tick))
    solve_med = float(np.nanmedian(solve)) if np.isfinite(solve).any() else float("nan")
    return {
        "median_us": med,
        "p99_us": float(np.percentile(tick, 99)),
        "spread": float((max(chunks) - min(chunks)) / med) if med > 0 else 0.0,
        "best_repeat_us": float(min(chunks)),
        "solve_median_us": solve_med,
        "tick_over_solve": med / solve_med if solve_med > 0 else float("nan"),
        "ticks": int(tick.size),
    }


def compiles(paper: str) -> bool:
    """Whether ``paper``'s controller takes ``[controller] compiled`` (its rows from one compiled
    call: stc.controllers.stack_solve)."""
    from stc.controllers import controller_classes

    cfg = load_config(CONFIGS / PAPER_CONFIGS[paper])
    params = controller_classes(cfg.scenario.controller)[1]
    return "compiled" in {f.name for f in dataclasses.fields(params)}


def paper_tick(
    paper: str,
    rcfg: ResolverConfig,
    ticks: int,
    repeats: int,
    warmup: int = 20,
    compiled: bool = False,
):
    """Run ``paper``'s example for ``warmup + ticks`` ticks with ``rcfg`` (and with ``compiled``
    the controller's compiled rows, certified one tick in 100 as by default); its tick
    statistics, ``"rows"`` saying which."""
    sets = ["controller.compiled=true"] if compiled else []
    cfg = load_config(CONFIGS / PAPER_CONFIGS[paper], sets)
    out = config_tick(cfg, f"tick_{paper}", rcfg, ticks, repeats, warmup)
    if compiled:
        out["resolver"] += " compiled"
    return {**out, "rows": "compiled" if compiled else "python"}


def config_tick(cfg, name: str, rcfg: ResolverConfig, ticks: int, repeats: int, warmup: int = 20):
    """Run the config ``cfg`` for ``warmup + ticks`` ticks with ``rcfg``; its tick statistics."""
    from sim.loop import run_loop
    from stc.app.experiment import build_closed_loop

    plant, controller, _, safety = build_closed_loop(cfg, rcfg, record=False)
    timed = TimedController(controller)
    run_loop(plant, timed, (warmup + ticks) * plant.config.Ts, safety=safety)
    return {
        "name": name,
        "resolver": rcfg.label,
        "backend": rcfg.backend or "none",
        "n": plant.robot.n,
        "levels": _levels(controller),
        "controller": cfg.scenario.controller,
        **tick_stats(timed.step_ns, timed.solve_us, repeats, warmup),
    }


def _levels(controller) -> int:
    """Levels of the controller's last hierarchy (its resolver recorded none: ask the info)."""
    ranks = controller.info.get("ranks")
    return len(ranks) if ranks is not None else 0
