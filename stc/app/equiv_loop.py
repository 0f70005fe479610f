"""`stc equiv --config CFG` on a closed loop: every tick of one run, re-solved by every backend.

The random draws of :func:`solvers.equivalence.run_equivalence` test the formulations on
hierarchies of a given shape; this tests them on the hierarchies a controller really asks for.
The config's scenario runs once with its main resolver (``[resolver]``), recording every tick's
hierarchy and solution (:class:`solvers.replay.RecordingResolver`); each cascade backend, in
each form it declares, then solves every recorded hierarchy and is compared with the recorded
solution (:func:`solvers.replay.replay`). The results have the shape of the random check's, so
that the same table, pass mark and exit code apply (a tick is a draw).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from sim.loop import run_loop
from solvers.draws import relative_disagreement
from solvers.equivalence import cascades_to_check
from solvers.pinv import PinvResolver
from solvers.qp import available
from solvers.registry import compiled_cascades
from solvers.replay import replay
from stc.app.build import build_closed_loop, preflight, run_ticks
from stc.config import Config
from stc.errors import ConfigError
from stc.hierarchy import Resolver


def closed_loop_equivalence(
    cfg: Config,
    backends: Iterable[str] | None = None,
    forms: Iterable[str] = ("reduced",),
    progress: Callable[[int, int], None] | None = None,
    replay_progress: Callable[[int, int, str], None] | None = None,
) -> tuple[dict, dict]:
    """``(results, run)``: per resolver the entry :func:`solvers.equivalence.format_table`
    reads, and what the closed loop was (ticks, main resolver, ticks the main run left
    unsolved: those have nothing to compare against and are skipped). ``progress`` follows
    the closed loop's ticks, ``replay_progress(done, total, note)`` the replays (one step for
    the rank decision's reference, one per resolver: with inequality rows a replay takes
    minutes)."""
    preflight(cfg)
    main = cfg.resolver
    plant, controller, recorder, safety = build_closed_loop(cfg, main, record=True)
    total = run_ticks(cfg, plant.config.Ts)
    run_loop(plant, controller, cfg.scenario.duration_s, progress=progress, safety=safety)
    ticks = recorder.ticks
    say = replay_progress or (lambda done, total, note: None)
    exact = PinvResolver(rtol=0.0)
    truncated = [  # ticks where the rank decision of rtol changes the answer (as the draws)
        sol.found and relative_disagreement(exact.solve(h).x, sol.x) > 1e-6 for h, sol in ticks
    ]
    names = list(backends) if backends is not None else available() + compiled_cascades()
    # a run with inequality rows (switching = "discrete") is replayed by the backends that
    # take them; the others are reported skipped, as in the random draws' profile
    rows = any(h.has_inequalities for h, _ in ticks)
    cascades, skipped = cascades_to_check(names, forms, main.rtol, rows)
    resolvers: dict[str, Resolver] = dict(cascades)
    if main.method == "cascade":  # the reference is a cascade: check the pinv against it too
        resolvers = {"pinv": PinvResolver(rtol=main.rtol), **resolvers}
    if not resolvers:
        raise ConfigError("equiv.backend", f"no resolver to check for backends {names}")
    results = {}
    steps = len(resolvers) + 1
    say(1, steps, "rank decision (pinv, rtol = 0)")
    for done, (key, r) in enumerate(resolvers.items(), start=2):
        rep = replay(ticks, r)
        trunc = replay([t for t, tr in zip(ticks, truncated, strict=True) if tr], r)
        results[key] = {
            "draws": rep["ticks"],
            "failures": rep["failures"],
            "max_rel": rep["max_rel"] if rep["ticks"] else float("inf"),
            "median_rel": rep["median_rel"] if rep["ticks"] else float("inf"),
            "max_rel_truncated": trunc["max_rel"] if trunc["ticks"] else 0.0,
            "truncated_draws": sum(truncated),
            "median_solve_us": rep["median_solve_us"],
            "worst_profile": f"tick {rep['worst_tick']}",
            "accuracy": getattr(r, "accuracy", 0.0),
        }
        say(done, steps, key)
    results.update(skipped)
    run = {
        "scenario": cfg.scenario.name,
        "controller": cfg.scenario.controller,
        "reference": main.label,
        "ticks": len(ticks),
        "planned_ticks": total,
        "unsolved_ticks": sum(not sol.found for _, sol in ticks),
    }
    return results, run
