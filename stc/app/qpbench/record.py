"""The main run's recorded hierarchies, saved in the run folder: ``<label>.hierarchies.npz``.

:class:`solvers.replay.RecordingResolver` keeps every tick's :class:`~stc.hierarchy.Hierarchy`
in memory for the replay; this module writes them once, at the end of the run, atomically
(``np.savez_compressed`` to a temporary file in the folder, then a rename), and reads them back
as the very same hierarchies: every task's raw ``A`` and ``b`` (switching rows not zeroed) and
its switching activations, so that every resolver and form (the QP-native split included) poses
from them what it posed in the run.

Layout: ticks are grouped by the hierarchy's structure (levels, tasks, rows, each task's kind:
``false`` equality, ``true`` switching, ``"inequality"`` inequality rows ``A x <= b``),
described in ``layouts`` (a JSON string); structure ``k`` holds ``t{k}`` (tick
indices), ``A{k}`` ``(ticks, rows, n)`` and ``b{k}`` ``(ticks, rows)`` (every task's rows
stacked in hierarchy order), ``s{k}`` ``(ticks, switching rows)`` (uint8 activations).
``x`` and ``found`` are the recorded solutions; ``meta`` (a JSON string) says what made them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from stc.atomic import write_atomic
from stc.errors import InputValueError
from stc.hierarchy import Hierarchy, Level, Task

FORMAT = 1
SUFFIX = ".hierarchies.npz"


def record_meta(cfg, rcfg, Ts: float) -> dict:
    """What a recording needs to be posed again: the run's resolver options and its tick."""
    return {
        "format": FORMAT,
        "scenario": cfg.scenario.name,
        "controller": cfg.scenario.controller,
        "resolver": rcfg.label,
        "method": rcfg.method,
        "backend": rcfg.backend or "",
        "rtol": rcfg.rtol,
        "form": rcfg.form,
        "qp_native": bool(rcfg.qp_native),
        "accuracy": rcfg.accuracy or None,
        "Ts": Ts,
        "duration_s": cfg.scenario.duration_s,
    }


#: the layout's kind of a block of inequality rows (equality and switching: false and true, as
#: before inequality rows existed, so that those layouts are written as they were)
INEQUALITY = "inequality"


def _kind(t: Task) -> bool | str:
    return INEQUALITY if t.inequality else t.switching is not None


def _structure(h: Hierarchy) -> tuple:
    return tuple(
        (lv.name, tuple((t.name, t.A.shape[0], _kind(t)) for t in lv.tasks)) for lv in h.levels
    )


def pack(ticks, meta: dict) -> dict[str, np.ndarray]:
    """The arrays of ``ticks`` (``(hierarchy, solution)`` pairs) as :func:`save` writes them."""
    groups: dict[tuple, list[int]] = {}
    for i, (h, _) in enumerate(ticks):
        groups.setdefault(_structure(h), []).append(i)
    arrays: dict[str, np.ndarray] = {}
    layouts = []
    for k, (structure, idx) in enumerate(groups.items()):
        layouts.append([[name, [list(t) for t in tasks]] for name, tasks in structure])
        hs = [ticks[i][0] for i in idx]
        tasks = [[t for lv in h.levels for t in lv.tasks] for h in hs]
        arrays[f"t{k}"] = np.asarray(idx, dtype=np.int32)
        arrays[f"A{k}"] = np.stack([np.concatenate([t.A for t in ts], axis=0) for ts in tasks])
        arrays[f"b{k}"] = np.stack([np.concatenate([t.b for t in ts]) for ts in tasks])
        sw = [[t.switching for t in ts if t.switching is not None] for ts in tasks]
        S = sum(m for _, lv in structure for _, m, s in lv if s is True)
        act = np.stack([np.concatenate(s) for s in sw]) if S else np.zeros((len(idx), 0))
        arrays[f"s{k}"] = act.astype(np.uint8)
    n = ticks[0][0].n if ticks else 0
    xs = [np.asarray(s.x, dtype=float) for _, s in ticks]
    arrays["x"] = np.stack(xs) if xs else np.zeros((0, n))
    arrays["found"] = np.array([bool(s.found) for _, s in ticks], dtype=bool)
    arrays["layouts"] = np.array(json.dumps(layouts))
    arrays["meta"] = np.array(json.dumps({**meta, "ticks": len(ticks), "n": n}))
    return arrays


def save(path: str | Path, ticks, meta: dict) -> Path:
    """Write ``ticks`` to ``path`` atomically (absent or complete, never half-written)."""
    path = Path(path)
    arrays = pack(ticks, meta)
    # numpy's stub types **kwds as allow_pickle's bool
    return write_atomic(path, lambda fh: np.savez_compressed(fh, **arrays))  # type: ignore[arg-type]


def load(path: str | Path) -> tuple[list[Hierarchy], np.ndarray, np.ndarray, dict]:
    """``(hierarchies, x, found, meta)`` of a recording, tick ``i`` at index ``i``."""
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        layouts = json.loads(str(data["layouts"]))
        hierarchies: list[Hierarchy | None] = [None] * meta["ticks"]
        for k, structure in enumerate(layouts):
            T, A, b, S = data[f"t{k}"], data[f"A{k}"], data[f"b{k}"], data[f"s{k}"]
            for j, tick in enumerate(T):
                row = sw = 0
                levels = []
                for level_name, lv in structure:
                    tasks = []
                    for name, m, kind in lv:
                        act = None
                        if kind is True:
                            act = S[j, sw : sw + m].astype(float)
                            sw += m
                        tasks.append(Task(A[j, row : row + m].copy(), b[j, row : row + m].copy(),
                                          name, switching=act,
                                          inequality=kind == INEQUALITY))  # fmt: skip
                        row += m
                    levels.append(Level(tasks, name=level_name))
                hierarchies[int(tick)] = Hierarchy(levels)
        missing = [i for i, h in enumerate(hierarchies) if h is None]
        if missing:  # a recording names its ticks; one not stored is a damaged file
            raise InputValueError(f"{str(path)!r}: ticks {missing[:5]} are not in the recording")
        return [h for h in hierarchies if h is not None], data["x"], data["found"], meta
