"""`stc run`: one scenario, run with the configured resolver and its comparisons.

The main run records every tick's hierarchy (tick replay); each further resolver of
``[compare] closed_loop`` runs the whole scenario again from the same start; every backend of
``[compare] replay`` re-solves the main run's recorded hierarchies. Everything is written under
``--out`` as it happens: a log per run (flushed every tick), then ``metrics.json``, plots, and
``manifest.json`` last, atomically, also when a run aborts or crashes.
"""

from __future__ import annotations

import dataclasses
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from sim.loop import run_loop
from sim.plant import SimulationDiverged
from sim.record import RunLog, mujoco_log, read_log, write_manifest
from solvers.registry import cascade_resolver
from solvers.replay import replay
from stc import __version__
from stc.app.build import build_closed_loop, preflight, replay_backends
from stc.app.outdir import check_free_space, min_free_mb
from stc.app.plots import MIN_FIGURE_TICKS, run_plots
from stc.app.qpbench import record as hierarchy_record
from stc.app.run_folder import (
    cached_replay,
    cached_run,
    config_hash,
    label_file,
    replay_record,
    set_aside,
)
from stc.atomic import write_json_atomic
from stc.config import Config, ResolverConfig, resolver_from_spec
from stc.errors import Interrupted, RunAborted, StcError

#: free space is checked again after every this many bytes of tick log (a long run must stop
#: cleanly when the disk fills, not only be checked at its start)
SPACE_CHECK_BYTES = 2**20


def run_one(cfg: Config, rcfg: ResolverConfig, out: Path, record: bool, progress=None):
    """One closed-loop run; returns ``(metrics, ticks recorded or None)``.

    A log left by an interrupted run of the same resolver is set aside (renamed, not removed)
    and the run starts again; ``metrics["rerun"]`` says so.
    """
    stem = label_file(rcfg.label)
    plant, controller, resolver, safety = build_closed_loop(cfg, rcfg, record)
    aside = [set_aside(out / f"{stem}.{kind}.jsonl") for kind in ("runlog", "timing")]
    plant_cfg = plant.config
    log_path, timing_path = out / f"{stem}.runlog.jsonl", out / f"{stem}.timing.jsonl"
    header = {"scenario": cfg.scenario.name, "resolver": rcfg.label, "Ts": plant_cfg.Ts}
    aborted = ""
    need_mb = min_free_mb()
    space = lambda: check_free_space(out, need_mb)  # noqa: E731
    with (
        RunLog(log_path, header, space_check=space, check_every=SPACE_CHECK_BYTES) as log,
        RunLog(timing_path, header) as timing,
    ):
        try:
            result = run_loop(
                plant,
                controller,
                cfg.scenario.duration_s,
                log,
                progress=progress,
                timing_log=timing,
                safety=safety,
            )
        except (RunAborted, SimulationDiverged) as exc:
            aborted, result = f"{type(exc).__name__}: {exc}", None
    if record:  # every tick's hierarchy, for `stc export --format qpbenchmark` (replay: memory)
        path = out / f"{stem}{hierarchy_record.SUFFIX}"
        hierarchy_record.save(
            path, resolver.ticks, hierarchy_record.record_meta(cfg, rcfg, plant_cfg.Ts)
        )
    _, records = read_log(log_path)
    metrics = generic_metrics(records, read_log(timing_path)[1])
    if hasattr(controller, "metrics") and len(records) >= MIN_FIGURE_TICKS:
        metrics.update(controller.metrics(records))  # the paper's own figures, from the tick log
    if result is not None:
        metrics["realtime_factor"] = result.realtime_factor
        metrics["failed_ticks"] = result.failed_ticks
    metrics["aborted"] = aborted
    metrics.update({f"safety_{k}": v for k, v in safety.events.items()})
    metrics["log"] = log_path.name
    if record:
        metrics["hierarchies"] = path.name
    metrics["rerun"] = any(p is not None for p in aside)
    metrics["config_hash"] = config_hash(cfg)
    metrics["stc"] = __version__
    write_json_atomic(out / f"{stem}.metrics.json", metrics)  # this run is done: reusable
    return metrics, (resolver.ticks if record else None)


def generic_metrics(records: list[dict], timing: list[dict]) -> dict:
    """Figures every controller run has: solve cost and status, tool error and force if any."""
    out: dict = {"ticks": len(records)}
    if not records:
        return out
    us = np.array([r["solve_us"] for r in timing if "solve_us" in r])
    if us.size:
        out["solve_us_median"] = float(np.median(us))
        out["solve_us_p99"] = float(np.percentile(us, 99))
    out["unsolved_ticks"] = sum(r.get("status", "solved") != "solved" for r in records)
    if "tip_error" in records[0]:
        e = np.array([r["tip_error"] for r in records])
        out["tip_error_rms_m"] = float(np.sqrt(np.mean(e**2)))
        out["tip_error_final_m"] = float(e[-1])
    if "wrench" in records[0]:
        f = np.array([r["wrench"][:3] for r in records])
        out["force_norm_mean_N"] = float(np.mean(np.linalg.norm(f, axis=1)))
    return out


def replay_all(ticks, cfg: Config, main: ResolverConfig) -> dict:
    """Every recorded tick of the main run re-solved by each replay backend."""
    out, worst = {}, 0.0
    for backend in replay_backends(cfg.compare.replay, main.form):
        rep = replay(ticks, cascade_resolver(backend, rtol=main.rtol, form=main.form))
        out[f"replay_max_rel:{backend}"] = rep["max_rel"]
        out[f"replay_failures:{backend}"] = rep["failures"]
        worst = max(worst, rep["max_rel"] if rep["failures"] == 0 else float("inf"))
    out["replay_max_rel"] = worst
    return out


def run_experiment(cfg: Config, out: Path, progress_factory=None, force: bool = False) -> dict:
    """The whole job; returns the flat metrics dict that is also written to ``metrics.json``.

    Everything is built and checked first (:func:`preflight`); ``force`` reuses nothing.
    """
    preflight(cfg)
    out.mkdir(parents=True, exist_ok=True)
    with mujoco_log(out / "mujoco.log"):
        return _run_job(cfg, out, progress_factory, force)


def _run_job(cfg: Config, out: Path, progress_factory, force: bool) -> dict:
    main = cfg.resolver
    key = config_hash(cfg)
    started = time.time()
    manifest: dict[str, Any] = {
        "stc": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "scenario": cfg.scenario.name,
        "resolver": main.label,
        "config_hash": key,
        "status": "running",
    }
    metrics: dict = {"reused_runs": []}
    try:
        # the config as run (--set applied, stc's own tables with their defaults): `stc render`
        # rebuilds the scene from it, `stc report` shows it
        write_json_atomic(out / "config.json", dataclasses.asdict(cfg))
        # the main run and its replay are reused together (the replay needs the recorded ticks)
        backends = replay_backends(cfg.compare.replay, main.form)
        main_metrics = None if force else cached_run(out, main.label, key)
        replayed = None
        if main_metrics is not None:
            replayed = cached_replay(out, key, backends, main_metrics["log"])
        if main_metrics is not None and replayed is not None:  # (a replay only of a cached run)
            metrics["reused_runs"].append(main.label)
        else:
            pg = progress_factory(main.label) if progress_factory else None
            main_metrics, ticks = run_one(cfg, main, out, record=True, progress=pg)
            replayed = replay_all(ticks, cfg, main)
            record = replay_record(replayed, key, backends, main_metrics["log"])
            write_json_atomic(out / "replay.json", record)
        metrics.update(main_metrics)
        metrics.update(replayed)
        metrics["scenario"] = cfg.scenario.name
        metrics["resolver"] = main.method
        metrics["backend"] = main.backend or "none"
        for spec in cfg.compare.closed_loop:
            rcfg = resolver_from_spec(spec, main.rtol)
            other = None if force else cached_run(out, rcfg.label, key)
            if other is None:
                pg = progress_factory(rcfg.label) if progress_factory else None
                other, _ = run_one(cfg, rcfg, out, record=False, progress=pg)
            else:
                metrics["reused_runs"].append(rcfg.label)
            for k, v in other.items():
                metrics[f"{rcfg.label}/{k}"] = v
        write_json_atomic(out / "metrics.json", metrics)
        manifest["plots"] = run_plots(cfg, out, metrics)
        manifest["status"] = "aborted" if metrics.get("aborted") else "finished"
    except (KeyboardInterrupt, Interrupted) as exc:  # files closed on the way out; say so
        manifest["status"] = f"interrupted: {getattr(exc, 'signame', 'SIGINT')}"
        raise
    except StcError as exc:  # a known reason (disk full, a bad value met late)
        manifest["status"] = f"failed: {type(exc).__name__}: {exc}"
        raise
    except BaseException as exc:
        manifest["status"] = f"crashed: {type(exc).__name__}: {exc}"
        raise
    finally:
        manifest["wall_s"] = time.time() - started
        manifest["metrics"] = metrics
        write_manifest(out, manifest)
    return metrics


def metrics_table(metrics: dict, labels: list[str]) -> str:
    """Rows: metric names; columns: the main run and each closed-loop comparison."""
    main = {k: v for k, v in metrics.items() if "/" not in k and not k.startswith("replay")}
    names = [k for k in main if isinstance(main[k], int | float) and not isinstance(main[k], bool)]
    cols = [(labels[0], "")] + [(lab, f"{lab}/") for lab in labels[1:]]
    lines = [f"{'metric':28s}" + "".join(f"{c[0]:>22s}" for c in cols)]
    for name in names:
        row = f"{name:28s}"
        for _, prefix in cols:
            v = metrics.get(f"{prefix}{name}")
            row += f"{v:22.6g}" if isinstance(v, int | float) else f"{'-':>22s}"
        lines.append(row)
    reps = {k: v for k, v in metrics.items() if k.startswith("replay_max_rel:")}
    for k, v in reps.items():
        lines.append(f"{k:44s} {v:10.2e}")
    return "\n".join(lines)
