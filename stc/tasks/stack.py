"""A stack of library tasks in strict priority: one :class:`stc.hierarchy.Level` per list."""

from __future__ import annotations

from collections.abc import Sequence

from stc.errors import InputTypeError, InputValueError
from stc.hierarchy import Hierarchy, Level
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks.base import TaskBase


class Stack:
    """``Stack([[task, task], [task], ...])``: levels in priority order, index 0 the highest.

    :meth:`hierarchy` computes every task's rows for this tick (acceleration form, the unknown
    ``qdd``) and returns the :class:`stc.hierarchy.Hierarchy` any resolver solves; each level is
    named from its tasks' names (``"frame+posture"``). Task names must be unique.
    """

    def __init__(self, levels: Sequence[Sequence[TaskBase]]):
        if isinstance(levels, (str, TaskBase)) or not isinstance(levels, Sequence):
            raise InputTypeError(
                f"Stack: expected a list of lists of tasks, got {type(levels).__name__}"
            )
        self.levels: list[list[TaskBase]] = []
        for i, lv in enumerate(levels):
            if isinstance(lv, TaskBase) or not isinstance(lv, Sequence):
                raise InputTypeError(
                    f"Stack level {i}: expected a list of tasks, got {type(lv).__name__}"
                )
            if not lv:
                raise InputValueError(f"Stack level {i}: needs at least one task")
            for t in lv:
                if not isinstance(t, TaskBase):
                    raise InputTypeError(
                        f"Stack level {i}: expected a task of stc.tasks, got {type(t).__name__}"
                    )
            self.levels.append(list(lv))
        if not self.levels:
            raise InputValueError("Stack: needs at least one level")
        names = [t.name for lv in self.levels for t in lv]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputValueError(f"Stack: task names must be unique, repeated: {dup}")

    @property
    def tasks(self) -> list[TaskBase]:
        return [t for lv in self.levels for t in lv]

    def __getitem__(self, name: str) -> TaskBase:
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(name)

    def hierarchy(self, robot: Robot, m: Measurement) -> Hierarchy:
        """This tick's hierarchy: every task's rows, one level per list."""
        return Hierarchy(
            [
                Level([t.compute(robot, m) for t in lv], name="+".join(t.name for t in lv))
                for lv in self.levels
            ]
        )

    def reset(self) -> None:
        """Reset every task's state (filters, derivative memory, adapted gains)."""
        for t in self.tasks:
            t.reset()

    def __repr__(self) -> str:
        return (
            "Stack("
            + ", ".join("[" + ", ".join(t.name for t in lv) + "]" for lv in self.levels)
            + ")"
        )
