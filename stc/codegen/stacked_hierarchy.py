"""The compiled stack's rows as a :class:`Hierarchy` whose rows already are one matrix.

``CompiledStack`` writes the rows of every level into one row-major buffer. For a stack without
switching rows that buffer *is* what :meth:`Hierarchy.stacked` builds (``A``, ``b`` and the
levels' row offsets), so :class:`StackedHierarchy` returns views of it and builds its
:class:`Task` and :class:`Level` objects only when something reads ``levels`` (the recorder, a
QP cascade, the residuals). A resolver that only needs the stacked rows (pinv's compiled
kernel, ``cascade:daqp-c``) checks :attr:`Hierarchy.prestacked` and never pays for the objects:
on the Panda's frame + posture stack they cost ~5 us of a ~20 us tick.
"""

from __future__ import annotations

import numpy as np

from stc.hierarchy import Hierarchy, Level, Task


# The Task, Level and Hierarchy objects are built without their constructors' checks, as the
# compiled rows' always were: the shapes are fixed by the graph (checked when it is built, and by
# every certificate), the rows' finiteness is checked at every call.
def unchecked_task(A: np.ndarray, b: np.ndarray, name: str, switching) -> Task:
    t = Task.__new__(Task)
    t.A, t.b, t.name, t.switching, t.inequality = A, b, name, switching, False
    return t


def unchecked_level(tasks: list[Task], name: str) -> Level:
    lv = Level.__new__(Level)
    lv.tasks, lv.name, lv.has_inequalities = tasks, name, False
    return lv


def unchecked_hierarchy(levels: list[Level], no_switching) -> Hierarchy:
    """The compiled rows have no inequality rows (switching='paper' rows are equalities)."""
    h = Hierarchy.__new__(Hierarchy)
    h.levels, h._no_switching, h.has_inequalities = levels, no_switching, False
    return h


class StackedHierarchy(Hierarchy):
    """Equality rows ``A x = b`` of levels in ``offsets`` (module docstring).

    Args:
        A: ``(m, n)`` every row, C-contiguous; level ``i`` in rows ``offsets[i]:offsets[i+1]``.
        b: ``(m,)``.
        offsets: int64 ``(levels + 1,)``.
        tasks: per level, ``[(name, first row, end row), ...]`` of its tasks.
        names: the levels' names.
        no_switching: ``(empty index array,) * levels``, shared (no switching rows here).
    """

    __slots__ = ("_A", "_b", "_offsets", "_layout", "_names", "_levels")
    prestacked = True

    def __init__(self, A, b, offsets, tasks, names, no_switching):  # no super(): no checks
        self._A, self._b, self._offsets = A, b, offsets
        self._layout, self._names, self._levels = tasks, names, None
        self._no_switching, self.has_inequalities = no_switching, False

    @property
    def levels(self) -> list[Level]:  # type: ignore[override]  # read-only: the buffer's rows
        if self._levels is None:
            A, b = self._A, self._b
            self._levels = [
                unchecked_level(
                    [unchecked_task(A[r0:r1], b[r0:r1], name, None) for name, r0, r1 in spans],
                    lname,
                )
                for spans, lname in zip(self._layout, self._names, strict=True)
            ]
        return self._levels

    @property
    def n(self) -> int:
        return self._A.shape[1]

    def __len__(self) -> int:
        return len(self._names)

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The buffer itself (no copy: a caller must not write into it)."""
        return self._A, self._b, self._offsets

    def __repr__(self) -> str:
        return f"Hierarchy(n={self.n}, levels={np.diff(self._offsets).tolist()})"
