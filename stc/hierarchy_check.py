"""Re-checks of a hierarchy when it is solved: a Task's arrays can change after it was built.

:class:`stc.hierarchy.Task` validates its arrays once, at construction, and keeps them without a
copy (a Task is built every control tick, and the pinv fast path hands its very arrays to the
compiled kernel). Nothing stops a caller from then writing ``t.A[0, 0] = nan``, assigning
``t.A = other`` or reshaping ``t.A`` in place. Unchecked, a changed shape gives a wrong answer
marked solved (the kernels trust ``A``'s rows to match ``b``) and a NaN a raw ``LinAlgError``.

So every resolver checks, per solve:

* :func:`require_hierarchy`: the argument is a :class:`Hierarchy` at all (``solve(None)``);
* :func:`fits` (cheap, on the hot path): every task still holds float64 ndarrays whose shapes
  fit together (``A`` 2-D with the hierarchy's ``n`` columns, ``b`` and ``switching`` ``(m,)``);
* :func:`verify` (full, only where a solve did not succeed or :func:`fits` said no): the
  constructors' own checks rerun on the current arrays, so that a NaN written in place raises the
  same :class:`NonFiniteError` naming the task, field and index as it would have at construction.

Finiteness is not checked on the hot path (a pass over every entry per tick): a non-finite entry
cannot give a finite answer that passes the resolvers' own checks, so it surfaces as a failed
solve, and :func:`verify` then names it.
"""

from __future__ import annotations

import numpy as np

from stc.errors import InputTypeError
from stc.hierarchy import Hierarchy, Level, Task

_ND = np.ndarray
_F64 = np.dtype(np.float64)


def require_hierarchy(obj, who: str) -> None:
    """Raise :class:`InputTypeError` unless ``obj`` is a :class:`Hierarchy`."""
    if not isinstance(obj, Hierarchy):
        text = repr(obj)
        text = text if len(text) <= 60 else text[:57] + "..."
        raise InputTypeError(f"{who}.solve: expected a Hierarchy, got {type(obj).__name__} {text}")


def misfit(hierarchy: Hierarchy) -> tuple[int, Task, str] | None:
    """The first ``(level, task, field)`` whose array no longer fits, or ``None`` (cheap)."""
    n = -1
    for i, lv in enumerate(hierarchy.levels):
        for t in lv.tasks:
            A, b, s = t.A, t.b, t.switching
            if type(A) is not _ND or A.dtype is not _F64 or A.ndim != 2:
                return i, t, "A"
            rows = A.shape[:1]
            if type(b) is not _ND or b.dtype is not _F64 or b.shape != rows:
                return i, t, "b"
            if s is not None and (type(s) is not _ND or s.dtype is not _F64 or s.shape != rows):
                return i, t, "switching"
            if n < 0:
                n = A.shape[1]
            elif A.shape[1] != n:
                return i, t, "A"
    return None


def fits(hierarchy: Hierarchy) -> bool:
    """True when every task's arrays still fit together (see :func:`misfit`)."""
    return misfit(hierarchy) is None


def verify(hierarchy: Hierarchy) -> None:
    """Rerun the Task, Level and Hierarchy constructors on the tasks' current arrays.

    Raises their typed errors (``NonFiniteError``, ``ShapeError``, ``InputTypeError``), which
    name the task and field; then, if the arrays would be accepted by a new Task but are not the
    float64 arrays the resolvers read (a list, an int array assigned after construction), an
    :class:`InputTypeError` naming the task and field.
    """
    Hierarchy(
        [
            Level([Task(t.A, t.b, t.name, t.switching, t.inequality) for t in lv.tasks], lv.name)
            for lv in hierarchy.levels
        ]
    )
    bad = misfit(hierarchy)
    if bad is not None:
        level, t, field = bad
        value = getattr(t, field)
        kind = type(value).__name__ + (
            f" {value.dtype} {value.shape}" if isinstance(value, np.ndarray) else ""
        )
        raise InputTypeError(
            f"level {level} task {t.name!r}.{field}: changed after the Task was built to a "
            f"{kind}; build a new Task instead"
        )


def check_hierarchy(hierarchy, who: str) -> None:
    """:func:`require_hierarchy`, then :func:`verify` if :func:`fits` says no: the per-solve
    guard of the resolvers whose hot path has no cheaper place for it."""
    if not isinstance(hierarchy, Hierarchy):
        require_hierarchy(hierarchy, who)
    if misfit(hierarchy) is not None:
        verify(hierarchy)
