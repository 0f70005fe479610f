"""The controller step with the robot's kinematics cache on and off, interleaved in one run.

For each case (the four papers' example configs and the Panda stack), two closed loops are built
as ``stc run`` builds them (:func:`stc.app.build.build_closed_loop`, the config's own resolver):
one with ``Robot.kinematics_cache`` on, one with it off (the default). They are stepped tick by
tick in turn (which of the two goes first alternates), so both see the same machine load; every
``controller.step`` is timed with ``perf_counter_ns``. The two loops must command the same bits
at every tick (the cache is bitwise-preserving); the script stops if they do not. After the
timed ticks, a few more count the full kinematics passes (``Robot._run``) per tick.

    PYTHONPATH=. python benchmarks/kinematics_cache.py [--ticks 400] [--warmup 20] [CASE ...]

Wall-clock figures are never part of a run log or a unit test; they live here and in
docs/performance.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from stc.app.bench.ticks import CONFIGS, PAPER_CONFIGS
from stc.app.build import build_closed_loop
from stc.config import load_config

CASES = {**PAPER_CONFIGS, "stack_panda": "stack_panda.toml"}
COUNT_TICKS = 10


class Loop:
    """One closed loop stepped by hand (the body of :func:`sim.loop.run_loop`)."""

    def __init__(self, cfg, cache: bool):
        self.plant, self.controller, _, self.safety = build_closed_loop(cfg, cfg.resolver)
        self.robot = self.plant.robot
        self.robot.kinematics_cache = cache
        self.m = self.safety.check(self.plant.read())
        self.controller.reset(self.m)
        self.step_ns: list[int] = []

    def tick(self, timed: bool = True):
        t0 = time.perf_counter_ns()
        command = self.controller.step(self.m)
        dt = time.perf_counter_ns() - t0
        if timed:
            self.step_ns.append(dt)
        value = np.array(command.value, copy=True)
        self.plant.apply(self.safety.limit(command, self.m))
        self.plant.step()
        self.m = self.safety.check(self.plant.read())
        return value


def _stats(ns: list[int], warmup: int) -> dict:
    us = np.asarray(ns[warmup:], dtype=float) / 1e3
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99))}


def _passes_per_tick(loop: Loop, ticks: int) -> float:
    """Full kinematics passes (computeJointJacobians + frame placements) per controller step;
    the drift's own pass (forwardKinematics with qd) is not counted."""
    robot, run = loop.robot, loop.robot._run
    count = [0]

    def counting(*args):  # Robot._run(q, data): the pass and the Data it writes
        count[0] += 1
        run(*args)

    robot._run = counting  # type: ignore[method-assign]
    try:
        for _ in range(ticks):
            loop.tick(timed=False)
    finally:
        del robot._run
    return count[0] / ticks


def bench_case(name: str, ticks: int, warmup: int) -> dict:
    cfg = load_config(CONFIGS / CASES[name])
    on, off = Loop(cfg, cache=True), Loop(cfg, cache=False)
    for k in range(warmup + ticks):
        pair = (on, off) if k % 2 == 0 else (off, on)
        a, b = (lp.tick() for lp in pair)
        if a.tobytes() != b.tobytes():
            raise SystemExit(f"{name}: the commands differ at tick {k} (cache on vs off)")
    out = {"case": name, "config": CASES[name], "ticks": ticks}
    for label, lp in (("on", on), ("off", off)):
        out[label] = _stats(lp.step_ns, warmup)
        out[label]["passes_per_tick"] = _passes_per_tick(lp, COUNT_TICKS)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # checked below, not by choices: argparse checks a nargs="*" default list against the
    # choices as one value and refused the default (no case given: every case)
    ap.add_argument("cases", nargs="*", metavar="CASE", help=f"any of {list(CASES)}")
    ap.add_argument("--ticks", type=int, default=400)
    ap.add_argument("--warmup", type=int, default=20)
    args = ap.parse_args(argv)
    print(
        f"{'case':12s} {'on median':>10s} {'on p99':>8s} {'off median':>11s} {'off p99':>8s} "
        f"{'saved':>6s} {'passes on/off':>14s}  (us per controller step, {args.ticks} ticks)"
    )
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        ap.error(f"unknown case {unknown[0]!r}; choose from {list(CASES)}")
    for name in args.cases or list(CASES):
        r = bench_case(name, args.ticks, args.warmup)
        on, off = r["on"], r["off"]
        saved = 1.0 - on["median_us"] / off["median_us"]
        print(
            f"{name:12s} {on['median_us']:10.1f} {on['p99_us']:8.1f} {off['median_us']:11.1f} "
            f"{off['p99_us']:8.1f} {saved:6.0%} "
            f"{on['passes_per_tick']:6.1f} /{off['passes_per_tick']:5.1f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
