"""`stc bench --config CFG`: the cost of one config's stack, per resolver and backend.

Everything in one process, interleaved where ratios are the figures:

- *solve*: the hierarchies of a recorded closed loop of the config (its main resolver, as
  ``stc run`` makes them), re-solved by every resolver of the solve bench (pinv kernels, the
  cascade backends; :func:`stc.app.bench.cases.resolver_specs`), each answer's largest relative
  disagreement with the recorded one beside its time;
- *tick*: the whole ``controller.step`` (targets, rows, solve, integration) in the config's
  closed loop, per resolver (:func:`stc.app.bench.ticks.config_tick`);
- *peers*: where the stack is one pink and mink can express (FrameTasks and a PostureTask
  only), their ``solve_ik`` on the same robot with the same frames; otherwise the reason;
- *whole ticks* (``ticks``, ``tick_ratios``): stc's stack tick (targets, rows, solve) with
  pinv and cascade:daqp-c, with Python rows and with compiled rows, and pink's and mink's whole
  tick (``update`` + ``solve_ik``) on the same recorded states and targets, interleaved;
  median, p99 and worst call of each and ``pink tick / stc tick`` (:mod:`.peer_ticks`).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

from sim.loop import run_loop
from solvers import make_resolver
from solvers.draws import relative_disagreement
from solvers.registry import compiled_cascades
from stc.app.bench.cases import label, machine, resolver_specs, timed_interleaved
from stc.app.bench.peer_ticks import (
    Capture,
    certify_rows,
    frame_targets,
    peer_ticks,
    stc_ticks,
    tick_ratios,
)
from stc.app.bench.peers import ik_peers
from stc.app.bench.ticks import config_tick
from stc.app.build import build_closed_loop, preflight
from stc.atomic import write_json_atomic
from stc.config import Config, ResolverConfig
from stc.errors import CompileError
from stc.hierarchy import Resolver, Solution
from stc.tasks import FrameTask, PostureTask

#: ticks of the recorded loop (solve cases) and of each timed loop (tick cases)
TICKS = {True: 100, False: 500}


def _say(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def peer_expressible(controller) -> tuple[bool, str]:
    """Whether pink and mink can pose the stack: FrameTasks and PostureTasks only."""
    stack = getattr(controller, "stack", None)
    if stack is None:
        return False, f"controller {controller.name!r} has no stc.tasks stack"
    other = sorted({type(t).__name__ for t in stack.tasks} - {"FrameTask", "PostureTask"})
    if other:
        return False, f"the stack has tasks pink and mink do not pose: {other}"
    if not any(isinstance(t, FrameTask) for t in stack.tasks):
        return False, "the stack has no FrameTask"
    if not any(isinstance(t, PostureTask) for t in stack.tasks):
        return False, "the stack has no PostureTask"
    return True, ""


def _record(cfg: Config, ticks: int):
    plant, controller, recorder, safety = build_closed_loop(cfg, cfg.resolver, record=True)
    capture = Capture(controller)
    run_loop(plant, capture, ticks * plant.config.Ts, safety=safety)
    recorded = [(h, s) for h, s in recorder.ticks if s.found]
    return plant.robot, controller, recorded, capture.measurements


def _whole_ticks(cfg: Config, robot, controller, ms, repeats: int, peers_ok: bool) -> dict:
    """stc's stack tick (Python and compiled rows, pinv and cascade:daqp-c) and, where the stack
    is theirs, pink's and mink's, interleaved on the recorded states (stc.app.bench.peer_ticks)."""
    fns: dict[str, Callable[[int], object]] = {}
    metas: dict[str, dict] = {}
    certificate = certify_rows(cfg, robot, ms)
    rel, fails = certificate["max_rel_vs_python"], certificate["failures"]
    _say(f"  compiled rows vs Python rows on {certificate['checks']} ticks: {rel:.2g} relative, "
         f"{fails} failures")  # fmt: skip
    check_every = getattr(controller.params, "check_every", 100)
    for meta, fn in stc_ticks(cfg, robot, ms, check_every):
        fns[meta["name"]], metas[meta["name"]] = fn, meta
    stc_keys = [k for k in fns if "tick" in k]
    if peers_ok:
        frame = next(t.frame for t in controller.stack.tasks if isinstance(t, FrameTask))
        targets = frame_targets(cfg, robot, ms)
        for meta, fn in peer_ticks(robot, frame, ms, targets, float(cfg.plant["Ts"])):
            fns[meta["name"]], metas[meta["name"]] = fn, meta
    stats = timed_interleaved(fns, len(ms), repeats, warmup=20)
    ticks = [{**metas[k], **stats[k]} for k in fns]
    _say(f"  {'whole tick':36s} {'median':>9s} {'p99':>9s} {'worst':>9s} {'p99/med':>8s} (us)")
    for e in ticks:
        _say(f"  {e['name']:36s} {e['median_us']:9.1f} {e['p99_us']:9.1f} {e['max_us']:9.1f} "
             f"{e['p99_us'] / e['median_us']:8.2f}")  # fmt: skip
    ratios = tick_ratios(stats, stc_keys)
    for peer, per in ratios.items():
        for k, r in per.items():
            _say(f"  {peer} / {k:30s} x{r['median']:.1f} (best repeats x{r['best_repeat']:.1f})")
    return {"ticks": ticks, "tick_ratios": ratios, "compiled_rows": certificate}


#: the frame + posture stack of plain `stc bench` (the problem pink and mink pose)
STACK_IK_CONFIG = Path(__file__).parents[3] / "examples" / "configs" / "stack_panda_ik.toml"


def stack_ik_config() -> Config:
    """:data:`STACK_IK_CONFIG` on the Panda, or, without example-robot-data, the same stack on
    the Sawyer (tool frame ``tool``, built in)."""
    import tomllib

    from stc.config import load_config
    from stc.errors import MissingExtra
    from stc.robots.example_robots import urdf_path

    data = tomllib.loads(STACK_IK_CONFIG.read_text(encoding="utf-8"))
    try:
        urdf_path("panda")
    except MissingExtra:
        data["robot"] = {"name": "sawyer", "options": {"tool_length": 0.032}}
    return load_config(data)


def stack_tick_bench(cfg: Config, quick: bool) -> dict:
    """The whole ticks alone (no solve or closed-loop tick cases), for plain `stc bench`: the
    config, stc's stack tick per variant, pink's and mink's, ``pink tick / stc tick``. Without a
    C compiler (the compiled rows, the config's own ``compiled = true``): ``not_measured``."""
    ticks, repeats = TICKS[quick], 3 if quick else 5
    _say(f"  stack tick ({cfg.scenario.name}/{cfg.scenario.controller}): recording ...")
    config: dict = {"path": STACK_IK_CONFIG.name}
    try:
        preflight(cfg)
        robot, controller, recorded, measurements = _record(cfg, ticks)
        config.update({"robot": robot.name, "n": robot.n,
                       "levels": len(recorded[0][0].levels) if recorded else 0,
                       "recorded_ticks": len(measurements)})  # fmt: skip
        ok, why = peer_expressible(controller)
        if not ok:
            _say(f"  peers     not timed: {why}")
        whole = _whole_ticks(cfg, robot, controller, measurements, repeats, ok)
    except CompileError as exc:  # the compiled rows need a C compiler: the stack tick unmeasured
        _say(f"  stack tick: not measured ({exc})")
        return {"config": config, "not_measured": str(exc)}
    return {"config": config, "peers_skipped": why, **whole}


def run_stack_bench(cfg: Config, out: Path, quick: bool) -> dict:
    """The job (module docstring); writes and returns ``bench.json``'s data."""
    t0 = time.time()
    preflight(cfg)
    ticks, repeats = TICKS[quick], 3 if quick else 5
    _say(f"stc bench --config ({cfg.scenario.name}/{cfg.scenario.controller}): recording ...")
    robot, controller, recorded, measurements = _record(cfg, ticks)
    hs = [h for h, _ in recorded]
    count = len(hs)
    fns: dict[str, Callable[[int], object]] = {}
    metas: dict[str, dict] = {}
    levels = len(hs[0].levels) if hs else 0
    for method, backend, opts in resolver_specs(quick):
        r = make_resolver(method, backend=backend, rtol=cfg.resolver.rtol, **opts)
        key = label(method, backend, opts)
        rel = max(relative_disagreement(r.solve(h).x, s.x) for h, s in recorded)

        def solve_one(i: int, r: Resolver = r) -> Solution:
            return r.solve(hs[i])

        fns[key] = solve_one
        metas[key] = {"name": "solve_stack", "resolver": key, "backend": backend or "none",
                      "n": robot.n, "levels": levels, "max_rel_vs_recorded": rel}  # fmt: skip
    ok, why = peer_expressible(controller)
    peer_keys: list[str] = []
    if ok:
        frames = tuple(t.frame for t in controller.stack.tasks if isinstance(t, FrameTask))
        for meta, fn in ik_peers(robot, frames):
            fns[meta["name"]], metas[meta["name"]] = fn, meta
            peer_keys.append(meta["name"])
    else:
        _say(f"  peers     not timed: {why}")
    stats = timed_interleaved(fns, count, repeats, warmup=20)
    cases: list[dict] = []
    peers: list[dict] = []
    for key, meta in metas.items():
        entry = {**meta, **stats[key]}
        (peers if key in peer_keys else cases).append(entry)
        _say(f"  {'peer' if key in peer_keys else 'solve':9s} {key:36s} "
             f"{entry['median_us']:9.1f} us")  # fmt: skip
    whole = _whole_ticks(cfg, robot, controller, measurements, repeats, ok)
    rcfgs = [ResolverConfig(rtol=cfg.resolver.rtol)]
    backends = ["daqp"] + compiled_cascades()
    rcfgs += [ResolverConfig(method="cascade", backend=b, rtol=cfg.resolver.rtol) for b in backends]
    for rcfg in rcfgs:
        c = config_tick(cfg, "tick_stack", rcfg, ticks, repeats)
        cases.append(c)
        _say(f"  tick      {c['resolver']:36s} {c['median_us']:9.1f} us "
             f"(solve {c['solve_median_us']:.1f} us, x{c['tick_over_solve']:.1f})")  # fmt: skip
    data = {
        "machine": machine(),
        "quick": quick,
        "config": {
            "scenario": cfg.scenario.name,
            "controller": cfg.scenario.controller,
            "robot": robot.name,
            "n": robot.n,
            "levels": levels,
            "recorded_ticks": count,
        },  # fmt: skip
        "cases": cases,
        "peers": peers,
        "peers_skipped": why,
        **whole,
        "wall_s": time.time() - t0,
    }
    write_json_atomic(out / "bench.json", data)
    return data
