"""What a run folder may reuse: artefacts keyed by the whole config and the stc version.

A rerun in the same ``--out`` skips what already finished, but only when the cached artefact
was made by this very config (every table, ``[compare]`` included) with this stc version, and
when the log it was computed from is still there: numbers whose log is gone cannot be checked
and are never shown as current. Every reuse is said on the console (what, from which file).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from pathlib import Path

from stc import __version__
from stc.config import Config


def label_file(label: str) -> str:
    return label.replace(":", "_")


def set_aside(path: Path) -> Path | None:
    """Move an interrupted run's file out of the way (never delete it): ``name.interrupted-k``."""
    if not path.exists():
        return None
    k = 1
    while (aside := path.with_name(f"{path.name}.interrupted-{k}")).exists():
        k += 1
    path.rename(aside)
    return aside


def config_hash(cfg: Config) -> str:
    """A fingerprint of everything that shapes a run (the config and the stc version)."""
    config = dataclasses.asdict(cfg)
    for table in ("robot", "stack"):  # added later: a config without them hashes as before
        if not config[table]:
            del config[table]
    data = {"stc": __version__, "config": config}
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):  # absent, torn or not JSON: not reusable
        return None
    return data if isinstance(data, dict) else None


def reuse_notice(what: str, path: Path) -> None:
    """The one console line of every reuse (stderr: stdout keeps the metrics table)."""
    print(f"stc: reusing {what} from {path}", file=sys.stderr)


def cached_run(out: Path, label: str, key: str) -> dict | None:
    """The metrics of a run of ``label`` finished in ``out`` under config hash ``key``, if its
    log is still there; else ``None``."""
    path = out / f"{label_file(label)}.metrics.json"
    metrics = _read(path)
    if metrics is None or metrics.get("config_hash") != key:
        return None
    if not (out / str(metrics.get("log", ""))).is_file():
        return None
    reuse_notice(f"run {label}", path)
    return metrics


def cached_replay(out: Path, key: str, backends: list[str], log: str) -> dict | None:
    """The replay of the main run (``replay.json``) if made under ``key`` with these backends
    from the main run's log ``log``, which must still be there."""
    path = out / "replay.json"
    data = _read(path)
    if data is None or data.get("config_hash") != key or data.get("backends") != backends:
        return None
    if data.get("log") != log or not (out / log).is_file():
        return None
    reuse_notice("replay", path)
    return data["results"]


def replay_record(results: dict, key: str, backends: list[str], log: str) -> dict:
    """What ``replay.json`` holds: the results and what they were made from."""
    return {"config_hash": key, "backends": backends, "log": log, "results": results}
