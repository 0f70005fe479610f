"""Timing of the compiled 000 tick (stc.codegen) against the Python tick, in one run.

Three figures on the same measurements (the ``tick_cases`` of stc/app/bench/run.py: the Sawyer
home with noise and a -15 N wrench):

- ``c_side``: the generated C function alone, timed in C (``clock_gettime`` around each call,
  so it includes one clock read, ~20-50 ns), cycling over the recorded inputs and states;
- ``python_call``: ``CompiledTick000.step`` from Python (buffer copies, the ctypes call, the
  ``Command``), timed with :func:`stc.app.bench.cases.timed`;
- ``python_tick``: ``SurfaceTreatment.step`` with the pinv resolver, the same way.

It lives in the application because it needs the pinv resolver (the formulation layer imports
neither ``solvers`` nor ``sim``).
"""

from __future__ import annotations

import numpy as np

from solvers import make_resolver
from stc.app.bench.cases import summarize, timed  # summarize: the one definition of the figures
from stc.codegen.compiled_tick import CompiledTick000
from stc.errors import InputValueError
from stc.measurement import Measurement
from stc.papers.p000_polishing.controller import SurfaceTreatment, SurfaceTreatmentParams
from stc.robots import get_robot

TS = 0.02


def tick_measurements(robot, count: int, seed: int = 3) -> list[Measurement]:
    """The measurements of ``stc.app.bench.run.tick_cases``."""
    rng = np.random.default_rng(seed)
    return [
        Measurement(
            t=TS * i,
            q=robot.q_home + rng.normal(0, 0.01, robot.n),
            qd=rng.normal(0, 0.01, robot.n),
            wrench=np.concatenate([rng.normal(0, 1, 3) + [0, 0, -15], rng.normal(0, 0.1, 3)]),
        )
        for i in range(count)
    ]


def _recorded_plans(ct: CompiledTick000, ms: list[Measurement]) -> list[tuple]:
    """One call plan per tick: its inputs and the state the tick started from (copies)."""
    ct.reset(ms[0])
    fn, plans = ct.compiled, []
    outs = [np.zeros(k) for k in fn.n_out]
    for m in ms:
        if m.wrench is None:
            raise InputValueError("the compiled 000 tick needs the F/T wrench in every measurement")
        ins = [
            np.array([m.t]),
            m.q.copy(),
            m.qd.copy(),
            m.wrench.copy(),
            ct.reference_params.copy(),
        ]
        plans.append(fn.plan([*ins, ct.state.copy()], outs))
        ct.step(m)
    return plans


def bench_compiled_tick(count: int = 200, repeats: int = 5, cache_dir=None) -> dict:
    """Median and p99 (us) of the C-side tick, the Python call of it, and the Python tick."""
    robot = get_robot("sawyer", tool_length=0.032)
    ms = tick_measurements(robot, count)

    def controller() -> SurfaceTreatment:
        return SurfaceTreatment(robot, SurfaceTreatmentParams(), make_resolver("pinv"), TS)

    py = controller()
    py.reset(ms[0])
    python_tick = timed(lambda i: py.step(ms[i]), count, repeats, warmup=20)

    ct = CompiledTick000(controller(), cache_dir=cache_dir)
    ct.reset(ms[0])
    python_call = timed(lambda i: ct.step(ms[i]), count, repeats, warmup=20)
    fallbacks = ct.fallbacks / max(ct.ticks, 1)

    plans = _recorded_plans(ct, ms)
    ct.compiled.time_calls(plans, count)  # warm-up
    c_side = summarize([ct.compiled.time_calls(plans, count) for _ in range(repeats)])
    return {
        "name": "tick_000_compiled",
        "n": robot.n,
        "levels": 3,
        "count": count,
        "repeats": repeats,
        "c_side": c_side,
        "python_call": python_call,
        "python_tick": python_tick,
        "fallback_fraction": fallbacks,
        "library": str(ct.library),
    }
