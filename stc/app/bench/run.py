"""The `stc bench` job: the cases of :mod:`stc.app.bench.cases`, peers, a plot, ``bench.json``."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from solvers import make_resolver
from solvers.draws import relative_disagreement
from stc.app.bench.cases import (
    label,
    machine,
    resolver_specs,
    sawyer_hierarchies,
    scaled_hierarchies,
    timed,
    timed_interleaved,
)
from stc.app.bench.peers import peer_callables
from stc.app.bench.stack import stack_ik_config, stack_tick_bench
from stc.app.bench.targets import evaluate
from stc.app.bench.ticks import PAPER_CONFIGS, compiles, paper_tick
from stc.atomic import write_json_atomic
from stc.config import ResolverConfig
from stc.hierarchy import Hierarchy, Resolver, Solution


def _say(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def solve_and_peer_cases(quick: bool, count: int, repeats: int) -> tuple[list[dict], list[dict]]:
    """(a) the 000-shaped 7-DOF, 3-level solve per resolver and backend, with each answer's
    largest relative disagreement with the compiled pinv on the same hierarchies, and (d) the peers,
    all timed interleaved (:func:`stc.app.bench.cases.timed_interleaved`): their ratios are the
    figures of the benchmark issue."""
    hs = sawyer_hierarchies(count)
    reference = [make_resolver("pinv").solve(h).x for h in hs]
    fns: dict[str, Callable[[int], object]] = {}
    metas: dict[str, dict] = {}
    for method, backend, opts in resolver_specs(quick):
        r = make_resolver(method, backend=backend, **opts)
        key = label(method, backend, opts)
        pairs = zip(hs, reference, strict=True)
        rel = max(relative_disagreement(r.solve(h).x, x) for h, x in pairs)

        def solve_one(i: int, r: Resolver = r) -> Solution:  # r bound now, as a default
            return r.solve(hs[i])

        fns[key] = solve_one
        metas[key] = {"name": "solve_000", "resolver": key, "backend": backend or "none",
                      "n": 7, "levels": 3, "max_rel_vs_pinv": rel}  # fmt: skip
    peer_keys = []
    for meta, fn in peer_callables(get_sawyer(), count):
        fns[meta["name"]], metas[meta["name"]] = fn, meta
        peer_keys.append(meta["name"])
    stats = timed_interleaved(fns, count, repeats, warmup=20)
    cases: list[dict] = []
    peers: list[dict] = []
    for key, meta in metas.items():
        entry = {**meta, **stats[key]}
        (peers if key in peer_keys else cases).append(entry)
        extra = f"  (vs pinv {meta['max_rel_vs_pinv']:.1e})" if key not in peer_keys else ""
        _say(f"  {'peer' if key in peer_keys else 'solve_000':9s} {key:36s} "
             f"{entry['median_us']:9.1f} us{extra}")  # fmt: skip
    return cases, peers


def tick_cases(quick: bool, repeats: int) -> list[dict]:
    """(b) the full control tick of each paper controller, timed inside its closed loop: every
    paper with every resolver (pinv, cascade:daqp, the compiled cascades); with ``quick``, 000
    with every resolver and the others with pinv only (their targets read the pinv tick). A
    paper whose controller takes ``compiled`` (its stack's rows from one compiled call) is run
    once more with them and pinv (resolver ``"pinv compiled"``)."""
    ticks = 100 if quick else 500
    from solvers.registry import compiled_cascades

    resolvers = [ResolverConfig(), ResolverConfig(method="cascade", backend="daqp")]
    resolvers += [ResolverConfig(method="cascade", backend=b) for b in compiled_cascades()]
    cases = []
    for paper in PAPER_CONFIGS:
        runs = [(r, False) for r in (resolvers if paper == "000" or not quick else resolvers[:1])]
        if compiles(paper):  # the controller's stack rows from one compiled call, with pinv
            runs.append((resolvers[0], True))
        for rcfg, compiled in runs:
            c = paper_tick(paper, rcfg, ticks, repeats, compiled=compiled)
            cases.append(c)
            _say(f"  tick_{paper}  {c['resolver']:28s} {c['median_us']:9.1f} us "
                 f"(solve {c['solve_median_us']:.1f} us, x{c['tick_over_solve']:.1f})")  # fmt: skip
    return cases


def compiled_tick_cases(count: int, repeats: int) -> list[dict]:
    """The compiled 000 tick (stc.codegen): C-side and called from Python, on the same
    measurements as the Python tick beside it. Without a C compiler: recorded, not measured."""
    from stc.app.bench.codegen import bench_compiled_tick
    from stc.errors import CompileError

    try:
        data = bench_compiled_tick(count, repeats)
    except CompileError as exc:
        _say(f"  tick_000  compiled: not measured ({exc})")
        return []
    cases = []
    for key, name in (("c_side", "compiled:c"), ("python_call", "compiled:python-call"),
                      ("python_tick", "pinv:same-measurements")):  # fmt: skip
        cases.append({"name": "tick_000", "resolver": name, "backend": "none", "n": data["n"],
                      "levels": 3, "fallback_fraction": data["fallback_fraction"],
                      **data[key]})  # fmt: skip
        _say(f"  tick_000  {name:28s} {data[key]['median_us']:9.2f} us")
    return cases


def get_sawyer():
    from stc.robots import get_robot

    return get_robot("sawyer", tool_length=0.032)


def scaling_cases(quick: bool, repeats: int) -> tuple[list[dict], dict]:
    """(c) n = 7, 14, 30, 60 variables x 3, 6, 10 levels; growth exponent of the median in n."""
    cases, fits = [], {}
    count = 30 if quick else 100
    for method, backend in (("pinv", None), ("cascade", "daqp")):
        name = "pinv" if method == "pinv" else f"cascade:{backend}"
        r = make_resolver(method, backend=backend)
        for levels in (3, 6, 10):
            ns, meds = [], []
            for n in (7, 14, 30, 60):
                hs = scaled_hierarchies(n, levels, count)

                def solve_one(i: int, r: Resolver = r, hs: list[Hierarchy] = hs) -> Solution:
                    return r.solve(hs[i])

                stats = timed(solve_one, count, repeats, warmup=5)
                cases.append({"name": "scaling", "resolver": name, "backend": backend or "none",
                              "n": n, "levels": levels, **stats})  # fmt: skip
                ns.append(n)
                meds.append(stats["median_us"])
            slope = float(np.polyfit(np.log(ns), np.log(meds), 1)[0])
            fits[f"{name}/levels={levels}"] = slope
            _say(f"  scaling   {name:16s} levels={levels:2d} exponent {slope:.2f} "
                 f"(n=60: {meds[-1]:.0f} us)")  # fmt: skip
    return cases, fits


def closed_loop_speed(seconds: float) -> dict:
    """Simulated seconds per wall second of the 000 polishing run (pinv), per plant engine with
    the Python tick, with the compiled tick (stc.codegen) on the "c" engine, and of bare physics:
    ``physics_only_factor``, the very substeps of the compiled-tick loop replayed on a copy
    between its ticks (sim.plant_engine.PhysicsReplay, its time taken out of the loop's), and
    ``physics_only_factor_final_state``, bare steps from the c run's final state at rest
    (docs/performance.md). Without a C compiler the compiled-tick loop is not measured: its keys
    are absent and ``compiled_not_measured`` says why."""
    from sim.loop import run_loop
    from sim.plant import Plant, PlantConfig
    from sim.plant_engine import PhysicsReplay, physics_only_factor
    from sim.scenes import make_scene
    from stc.codegen.compiled_tick import CompiledTick000
    from stc.config import build_dataclass, load_config
    from stc.errors import CompileError
    from stc.papers.p000_polishing.controller import SurfaceTreatment, SurfaceTreatmentParams

    cfg = load_config(Path(__file__).parents[3] / "examples/configs/polishing_sawyer.toml")
    out: dict = {}
    # the default engine keeps the old keys; (engine, tick, key suffix)
    variants = (("python", "python", ""), ("c", "python", "_c"), ("c", "compiled", "_compiled_c"))
    for engine, tick, key in variants:
        table = {**cfg.plant, "engine": engine}
        plant = Plant(
            make_scene("polishing", cfg.scene), build_dataclass(PlantConfig, table, "plant")
        )
        params = build_dataclass(SurfaceTreatmentParams, cfg.controller, "controller")
        ctrl = SurfaceTreatment(plant.robot, params, make_resolver("pinv"), plant.config.Ts)
        if tick == "compiled":
            try:
                ctrl = CompiledTick000(ctrl)  # type: ignore[assignment]  # a drop-in
            except CompileError as exc:
                out["compiled_not_measured"] = str(exc)
                _say(f"  closed loop polishing, compiled tick: not measured ({exc})")
                continue
        replay = None
        if tick == "compiled":  # the same ticks' bare physics, replayed between them (untimed)
            replay = plant._runner.replay = PhysicsReplay(plant._runner)
        result = run_loop(plant, ctrl, seconds)
        wall = result.wall_time_s - (replay.overhead_s if replay else 0.0)
        steps = result.ticks * plant.substeps
        out.update({f"sim_s{key}": result.sim_time_s, f"wall_s{key}": wall,
                    f"realtime_factor{key}": result.sim_time_s / wall,
                    f"physics_steps_per_s{key}": steps / wall})  # fmt: skip
        _say(
            f"  closed loop polishing ({engine} engine, {tick} tick): "
            f"{result.sim_time_s / wall:.1f} x real time, {steps / wall:.0f} physics steps/s"
        )
        if key == "_c":  # bare mj_step from the end of the run: the tool pressed on the sheet
            out["physics_only_factor_final_state"] = physics_only_factor(
                plant.model, plant.data, seconds
            )
        if replay is not None:  # the limit the target takes: this loop's own ticks, bare
            out["physics_only_factor"] = replay.factor
            _say(
                f"  bare physics of the same ticks (in contact, the tool sliding), replayed "
                f"between them: {replay.factor:.1f} x real time; from the c run's final state "
                f"at rest: {out.get('physics_only_factor_final_state', math.nan):.1f} x"
            )
    return out


def run_bench(out: Path, quick: bool) -> dict:
    t0 = time.time()
    count, repeats = (100, 3) if quick else (300, 5)
    _say("stc bench" + (" --quick" if quick else "") + ": timing ...")
    solve, peers = solve_and_peer_cases(quick, count, repeats)
    cases = solve + tick_cases(quick, repeats)
    cases += compiled_tick_cases(count, repeats)
    scaling, fits = scaling_cases(quick, repeats)
    data = {
        "machine": machine(),
        "quick": quick,
        "cases": cases + scaling,
        "scaling_exponent": fits,
        "peers": peers,
        "closed_loop": closed_loop_speed(2.0 if quick else 10.0),
        "stack": stack_tick_bench(stack_ik_config(), quick),
    }
    data["targets"] = evaluate(data)
    data["wall_s"] = time.time() - t0
    write_json_atomic(out / "bench.json", data)
    from stc.app.bench.plot import plot_bench

    data["plot"] = plot_bench(out, data)
    return data
