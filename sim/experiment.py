"""`stc run`: one scenario, run with the configured resolver and its comparisons.

The main run records every tick's hierarchy (tick replay); each further resolver of
``[compare] closed_loop`` runs the whole scenario again from the same start; every backend of
``[compare] replay`` re-solves the main run's recorded hierarchies. Everything is written under
``--out`` as it happens: a log per run (flushed every tick), then ``metrics.json``, plots, and
``manifest.json`` last, atomically, also when a run aborts or crashes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from sim.loop import run_loop
from sim.plant import Plant, PlantConfig, SimulationDiverged
from sim.record import RunLog, read_log, write_manifest
from sim.scenes import make_scene
from solvers import available_backends, make_resolver
from solvers.registry import cascade_resolver, compiled_cascades
from solvers.replay import RecordingResolver, replay
from stc import __version__
from stc.atomic import write_json_atomic
from stc.config import Config, ResolverConfig, build_dataclass, resolver_from_spec
from stc.controllers import controller_classes
from stc.errors import ConfigError, RunAborted
from stc.safety import SafetyConfig, SafetyMonitor

#: controller name -> "module:function(out, labels, params) -> [file names]" of its figures
CONTROLLER_PLOTS = {
    "tracking": "sim.plots_tracking:plot_tracking",
    "cooperative_sanding": "sim.plots_002:plot_sanding",
    "belt_grinding": "sim.plots_grinding:plot_grinding",
}


def _label_file(label: str) -> str:
    return label.replace(":", "_")


def _set_aside(path: Path) -> Path | None:
    """Move an interrupted run's file out of the way (never delete it): ``name.interrupted-k``."""
    if not path.exists():
        return None
    k = 1
    while (aside := path.with_name(f"{path.name}.interrupted-{k}")).exists():
        k += 1
    path.rename(aside)
    return aside


def config_hash(cfg: Config) -> str:
    """A fingerprint of everything that shapes a run: a cached run counts only if it matches."""
    text = json.dumps(dataclasses.asdict(cfg), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cached_run(out: Path, label: str, cfg: Config) -> dict | None:
    """The metrics of a run of ``label`` that finished in ``out`` with this config, or ``None``."""
    done = out / f"{_label_file(label)}.metrics.json"
    if not done.exists():
        return None
    metrics = json.loads(done.read_text())
    return metrics if metrics.get("config_hash") == config_hash(cfg) else None


def run_one(cfg: Config, rcfg: ResolverConfig, out: Path, record: bool, progress=None):
    """One closed-loop run; returns ``(metrics, ticks recorded or None)``.

    A log left by an interrupted run of the same resolver is set aside (renamed, not removed)
    and the run starts again; ``metrics["rerun"]`` says so.
    """
    stem = _label_file(rcfg.label)
    set_aside = [_set_aside(out / f"{stem}.{kind}.jsonl") for kind in ("runlog", "timing")]
    plant, controller, resolver, safety = build_closed_loop(cfg, rcfg, record)
    plant_cfg = plant.config
    log_path, timing_path = out / f"{stem}.runlog.jsonl", out / f"{stem}.timing.jsonl"
    header = {"scenario": cfg.scenario.name, "resolver": rcfg.label, "Ts": plant_cfg.Ts}
    aborted = ""
    with RunLog(log_path, header) as log, RunLog(timing_path, header) as timing:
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
    _, records = read_log(log_path)
    metrics = generic_metrics(records, read_log(timing_path)[1])
    if hasattr(controller, "metrics"):  # the paper's own figures, from the tick log
        metrics.update(controller.metrics(records))
    if result is not None:
        metrics["realtime_factor"] = result.realtime_factor
        metrics["failed_ticks"] = result.failed_ticks
    metrics["aborted"] = aborted
    metrics.update({f"safety_{k}": v for k, v in safety.events.items()})
    metrics["log"] = log_path.name
    metrics["rerun"] = any(p is not None for p in set_aside)
    metrics["config_hash"] = config_hash(cfg)
    write_json_atomic(out / f"{stem}.metrics.json", metrics)  # this run is done: reusable
    return metrics, (resolver.ticks if record else None)


def build_closed_loop(cfg: Config, rcfg: ResolverConfig, record: bool = False):
    """``(plant, controller, resolver, safety)`` of one run, as ``stc run`` builds them.

    The resolver is wrapped in a :class:`RecordingResolver` (keeping every tick when
    ``record``, for the replay through the other backends).
    """
    scene = make_scene(cfg.scenario.name, cfg.scene)
    plant_cfg = build_dataclass(PlantConfig, {"seed": cfg.scenario.seed, **cfg.plant}, "plant")
    if "tool" not in cfg.plant and hasattr(scene, "tool"):  # the scene's tool, unless overridden
        plant_cfg.tool = scene.tool
    plant = Plant(scene, plant_cfg)
    inner = make_resolver(rcfg.method, **rcfg.resolver_options())
    resolver = RecordingResolver(inner, keep=record)
    cls, params_cls = controller_classes(cfg.scenario.controller)
    params = build_dataclass(params_cls, cfg.controller, "controller")
    controller = cls(plant.robot, params, resolver, plant_cfg.Ts)
    if rcfg.compiled_tick:
        controller = _compiled(controller, cfg.scenario.controller)
    q0 = getattr(controller, "initial_q", None)  # a controller may start at its paper's q(0)
    if q0 is not None:
        plant.reset(q0)
    safety = SafetyMonitor(
        plant.robot, build_dataclass(SafetyConfig, cfg.safety, "safety"), plant_cfg.Ts
    )
    return plant, controller, resolver, safety


def _compiled(controller, name: str):
    """The C export of the controller's tick (stc.codegen): only 000 has one."""
    if name != "surface_treatment":
        raise ConfigError(
            "resolver.compiled_tick",
            f"only the surface_treatment controller (000) has a C export, got {name!r}",
        )
    from stc.codegen.compiled_tick import CompiledTick000

    return CompiledTick000(controller)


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


def replay_backends(spec: list[str], form: str = "reduced") -> list[str]:
    if spec != ["all"]:
        return list(spec)
    compiled = compiled_cascades() if form == "reduced" else []  # they pose the reduced form
    return available_backends() + compiled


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


def run_experiment(cfg: Config, out: Path, progress_factory=None) -> dict:
    """The whole job; returns the flat metrics dict that is also written to ``metrics.json``."""
    out.mkdir(parents=True, exist_ok=True)
    main = cfg.resolver
    started = time.time()
    manifest = {
        "stc": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "scenario": cfg.scenario.name,
        "resolver": main.label,
        "status": "running",
    }
    metrics: dict = {"reused_runs": []}
    try:
        # the main run and its replay are reused together (the replay needs the recorded ticks)
        replay_path = out / "replay.json"
        main_metrics = cached_run(out, main.label, cfg)
        if main_metrics is not None and replay_path.exists():
            metrics["reused_runs"].append(main.label)
            replayed = json.loads(replay_path.read_text())
        else:
            pg = progress_factory(main.label) if progress_factory else None
            main_metrics, ticks = run_one(cfg, main, out, record=True, progress=pg)
            replayed = replay_all(ticks, cfg, main)
            write_json_atomic(replay_path, replayed)
        metrics.update(main_metrics)
        metrics.update(replayed)
        metrics["scenario"] = cfg.scenario.name
        metrics["resolver"] = main.method
        metrics["backend"] = main.backend or "none"
        for spec in cfg.compare.closed_loop:
            rcfg = resolver_from_spec(spec, main.rtol)
            other = cached_run(out, rcfg.label, cfg)
            if other is None:
                pg = progress_factory(rcfg.label) if progress_factory else None
                other, _ = run_one(cfg, rcfg, out, record=False, progress=pg)
            else:
                metrics["reused_runs"].append(rcfg.label)
            for k, v in other.items():
                metrics[f"{rcfg.label}/{k}"] = v
        write_json_atomic(out / "metrics.json", metrics)
        from sim.plots import plot_runs

        labels = [main.label, *cfg.compare.closed_loop]
        manifest["plots"] = plot_runs(out, labels)
        if cfg.scenario.controller in CONTROLLER_PLOTS:  # the paper's own figures
            module, func = CONTROLLER_PLOTS[cfg.scenario.controller].split(":")
            _, params_cls = controller_classes(cfg.scenario.controller)
            params = build_dataclass(params_cls, cfg.controller, "controller")
            plot = getattr(importlib.import_module(module), func)
            manifest["plots"] += plot(out, labels, params)
        manifest["status"] = "aborted" if metrics.get("aborted") else "finished"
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
