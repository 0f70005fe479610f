"""What the compiled stack's certificate compares: rows, and the structure a graph baked in.

``stc.codegen.stack_tick.CompiledStack`` certifies its compiled rows against the Python rows
(:func:`rows_disagreement`, to :data:`RTOL`), and watches the structural attributes of its
tasks (``stc.tasks.structure``) with a snapshot taken at the build (:func:`snapshot`,
:func:`changed`).
"""

from __future__ import annotations

import numpy as np

from stc.hierarchy import Hierarchy
from stc.tasks.structure import structural_names

#: the certificate's tolerance: compiled and Python rows equal to this, relative
RTOL = 1e-9


def snapshot(task) -> dict:
    """The task's structural attributes (stc.tasks.structure; copies of arrays), as the graph
    baked them in."""
    return {a: _frozen(getattr(task, a)) for a in structural_names(type(task))}


def changed(task, baked: dict) -> list[tuple[str, object, object]]:
    """``[(attribute, baked value, value now)]`` of what differs from the snapshot."""
    return [(a, v, getattr(task, a)) for a, v in baked.items() if not _same(getattr(task, a), v)]


def _frozen(value):
    return value.copy() if isinstance(value, np.ndarray) else value


def _same(value, baked) -> bool:
    if isinstance(baked, np.ndarray) or isinstance(value, np.ndarray):
        return np.array_equal(value, baked)
    return value == baked


def _relative(x: np.ndarray, ref: np.ndarray) -> float:
    if x.shape != ref.shape:
        return np.inf
    scale = max(1.0, float(np.max(np.abs(ref), initial=0.0)))
    return float(np.max(np.abs(x - ref), initial=0.0)) / scale


def rows_disagreement(h: Hierarchy, ref: Hierarchy) -> float:
    """The largest relative difference of any task's ``A`` or ``b`` (stack_tick's module
    docstring); ``inf`` where a shape or an activation differs."""
    worst = 0.0
    if len(h.levels) != len(ref.levels):
        return np.inf
    for lv, lr in zip(h.levels, ref.levels, strict=True):
        if len(lv.tasks) != len(lr.tasks):
            return np.inf
        for t, r in zip(lv.tasks, lr.tasks, strict=True):
            if (t.switching is None) != (r.switching is None):
                return np.inf
            if t.switching is not None and r.switching is not None:
                if not np.array_equal(t.switching, r.switching):
                    return np.inf
            worst = max(worst, _relative(t.A, r.A), _relative(t.b, r.b))
    return worst
