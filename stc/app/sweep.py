"""`stc sweep`: many closed-loop runs over a grid or a random design, on a Dask cluster.

A sweep file names a base config and the keys to vary::

    base = "../configs/polishing_sawyer.toml"     # relative to the sweep file
    [sweep]
    mode = "grid"                                 # or "random" (then: samples, seed)
    [sweep.grid]                                  # key -> list of values (grid or choices)
    "controller.gains.law" = ["fsg", "m5"]
    [sweep.set]                                   # fixed overrides for every point
    "scenario.duration_s" = 20.0

Each point is one ``stc run`` in ``OUT/points/<id>/`` whose ``result.json`` is written
atomically when the point ends (metrics, or the error that stopped it): a failed point is
recorded and the sweep goes on; a second call skips every point that has a result. A point's id
hashes its whole config (base file, fixed and varied keys) and the stc version, so a changed
config makes new points, never reuses old numbers. The table of all points is ``sweep.csv``;
plots show each metric against each swept key.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import sys
import time
import tomllib
import traceback
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stc import __version__
from stc.app.progress import Progress
from stc.atomic import write_json_atomic
from stc.errors import ConfigError, Interrupted, OutOfSpace


def _table(data: dict, key: str, where: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ConfigError(where, f"must be a table, got {type(value).__name__} {value!r}")
    return value


def _int(sw: dict, key: str, default: int, lo: int) -> int:
    value = sw.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ConfigError(f"sweep.{key}", f"must be an integer >= {lo}, got {value!r}")
    return value


def load_sweep(path: Path) -> dict:
    """The sweep file, checked: base config, mode, the varied keys and the fixed ones."""
    if not path.is_file():
        raise ConfigError("SWEEP", f"no such file {str(path)!r}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"not valid TOML: {exc}") from exc
    unknown = set(data) - {"base", "sweep"}
    if unknown:
        raise ConfigError(sorted(unknown)[0], "unknown key; valid keys: ['base', 'sweep']")
    if not isinstance(data.get("base"), str):
        raise ConfigError("base", f"a sweep needs a base config file, got {data.get('base')!r}")
    base = (path.parent / data["base"]).resolve()
    if not base.is_file():
        raise ConfigError("base", f"no such config {str(base)!r}")
    sw = _table(data, "sweep", "sweep")
    unknown = set(sw) - {"mode", "grid", "set", "samples", "seed"}
    if unknown:
        raise ConfigError(f"sweep.{sorted(unknown)[0]}", "unknown key")
    mode = sw.get("mode", "grid")
    if mode not in ("grid", "random"):
        raise ConfigError("sweep.mode", f"must be 'grid' or 'random', got {mode!r}")
    grid = _table(sw, "grid", "sweep.grid")
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ConfigError(f"sweep.grid.{k}", f"needs a non-empty list of values, got {v!r}")
    return {"base": base, "mode": mode, "grid": grid, "set": _table(sw, "set", "sweep.set"),
            "samples": _int(sw, "samples", 10, 1), "seed": _int(sw, "seed", 0, 0)}  # fmt: skip


def _config_key(sweep: dict, params: dict) -> str:
    """The point's whole config (base file, fixed and varied keys) and the stc version, hashed:
    a point is reused only if nothing that shapes it changed."""
    from stc.app.run_folder import config_hash
    from stc.config import load_config

    overrides = [_override(k, v) for k, v in {**sweep["set"], **params}.items()]
    try:
        return config_hash(load_config(sweep["base"], overrides))
    except ConfigError:  # the point will fail and say why; key it by its text
        text = json.dumps([__version__, sweep["base"].read_text(), overrides], default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def points(sweep: dict) -> list[dict]:
    """The design: every combination (grid) or ``samples`` random choices (random)."""
    keys = list(sweep["grid"])
    combos: Iterable[Sequence[Any]]
    if sweep["mode"] == "grid":
        combos = itertools.product(*(sweep["grid"][k] for k in keys))
    else:
        rng = np.random.default_rng(sweep["seed"])
        combos = (
            [sweep["grid"][k][rng.integers(len(sweep["grid"][k]))] for k in keys]
            for _ in range(sweep["samples"])
        )
    out = []
    for values in combos:
        params = dict(zip(keys, values, strict=True))
        key = _config_key(sweep, params)
        text = json.dumps({"params": params, "config": key}, sort_keys=True, default=str)
        out.append({"id": hashlib.sha256(text.encode()).hexdigest()[:12], "params": params})
    return out


def cached_result(out: Path, point: dict) -> dict | None:
    """A point's ``result.json`` if whole and, for a run that ended, its log still there."""
    path = out / "points" / point["id"] / "result.json"
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    log = result.get("metrics", {}).get("log") if isinstance(result, dict) else None
    if result.get("status") != "error" and not (path.parent / str(log)).is_file():
        return None
    print(f"stc: reusing point {point['id']} from {path}", file=sys.stderr)
    return result


def _override(key: str, value) -> str:
    return f"{key}={json.dumps(value)}"


def run_point(base: str, fixed: dict, point: dict, out: str, force: bool = False) -> dict:
    """One point, in a worker: run it, write ``result.json`` atomically, return the result."""
    from stc.app.experiment import run_experiment
    from stc.config import load_config

    folder = Path(out) / "points" / point["id"]
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    result = {"id": point["id"], "params": point["params"]}
    try:
        overrides = [_override(k, v) for k, v in {**fixed, **point["params"]}.items()]
        metrics = run_experiment(load_config(base, overrides), folder, force=force)
        result.update(status="aborted" if metrics.get("aborted") else "ok", metrics=metrics)
    except (OutOfSpace, Interrupted):  # not the point's fault: no result, it runs again later
        raise
    except Exception as exc:  # a failed point is recorded, the sweep goes on
        result.update(status="error", error=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc(limit=5))  # fmt: skip
    result["wall_s"] = time.time() - t0
    write_json_atomic(folder / "result.json", result)
    return result


def run_sweep(
    path: Path, out: Path, scheduler: str | None = None, workers: int = 2, force: bool = False
) -> dict:
    """Run every unfinished point on Dask (a LocalCluster, or the cluster at ``scheduler``);
    ``force`` reruns every point."""
    from dask.distributed import Client, LocalCluster, as_completed

    sweep = load_sweep(path)
    design = points(sweep)
    results, todo = {}, []
    for p in design:
        done = None if force else cached_result(out, p)
        if done is not None:
            results[p["id"]] = done
        else:
            todo.append(p)
    reused = len(results)
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)  # fmt: skip
        client = Client(cluster)
    bar = Progress("sweep")
    try:
        failed = sum(r["status"] != "ok" for r in results.values())
        bar(len(results), len(design), f"{failed} failed")
        futures = [client.submit(run_point, str(sweep["base"]), sweep["set"], p, str(out), force,
                                 key=f"point-{p['id']}", pure=False) for p in todo]  # fmt: skip
        for fut in as_completed(futures):
            r = fut.result()
            results[r["id"]] = r
            failed += r["status"] != "ok"
            bar(len(results), len(design), f"{failed} failed")
    finally:
        bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    rows = [results[p["id"]] for p in design]
    table = write_table(out, rows, list(sweep["grid"]))
    from stc.app.sweep_plot import plot_sweep

    plots = plot_sweep(out, rows, list(sweep["grid"]))
    summary = {
        "points": len(design),
        "executed": len(todo),
        "reused": reused,
        "failed": sum(r["status"] != "ok" for r in rows),
        "failures": [
            {
                "id": r["id"],
                "params": r["params"],
                "status": r["status"],
                "error": r.get("error") or r.get("metrics", {}).get("aborted", ""),
            }
            for r in rows
            if r["status"] != "ok"
        ],  # fmt: skip
        "table": table,
        "plots": plots,
    }
    write_json_atomic(out / "sweep.json", summary)
    return summary


def write_table(out: Path, rows: list[dict], keys: list[str]) -> str:
    """``sweep.csv``: one row per point, its parameters, status and numeric metrics."""
    metric_names = sorted(
        {
            k
            for r in rows
            for k, v in r.get("metrics", {}).items()
            if isinstance(v, int | float) and not isinstance(v, bool) and "/" not in k
        }  # fmt: skip
    )
    path = out / "sweep.csv"
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", *keys, "status", "error", *metric_names])
        for r in rows:
            m = r.get("metrics", {})
            w.writerow([r["id"], *(r["params"][k] for k in keys), r["status"],
                        r.get("error", ""), *(m.get(n, "") for n in metric_names)])  # fmt: skip
    tmp.replace(path)
    return path.name
