"""A stack of library tasks in strict priority: one :class:`stc.hierarchy.Level` per list."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from stc.errors import InputTypeError, InputValueError
from stc.hierarchy import Hierarchy, Level, Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks.base import TaskBase


class Stack:
    """``Stack([[task, task], [task], ...])``: levels in priority order, index 0 the highest.

    :meth:`hierarchy` computes every task's rows for this tick and returns the
    :class:`stc.hierarchy.Hierarchy` any resolver solves; each level is named from its tasks'
    names (``"frame+posture"``). Task names must be unique, and all tasks share one form
    (:attr:`form`: the unknown is ``qdd`` or ``qd``, :mod:`stc.tasks.base`).

    Args:
        levels: lists of tasks, the highest priority first.
        joints: the driven joints (indices, increasing): the unknown holds only their
            accelerations (velocities), the other joints being held (``qdd = 0``, ``qd = 0``),
            so a task's ``A`` over every joint keeps these columns (a task written over the
            driven joints already, one column each, is kept as it is). ``None``: every joint.
    """

    def __init__(self, levels: Sequence[Sequence[TaskBase]], joints: Sequence[int] | None = None):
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
        forms: dict[str, list[str]] = {}
        for t in self.tasks:
            forms.setdefault(t.form, []).append(t.name)
        if len(forms) > 1:
            raise InputValueError(
                "Stack: all tasks must share one form (the unknown qdd or qd); got "
                + ", ".join(f"{f}: {names}" for f, names in forms.items())
            )
        self.form: str = next(iter(forms))
        self.joints = self._joints(joints)
        self._last_joint = -1 if joints is None else int(list(joints)[-1])
        self._driven_count = -1 if joints is None else len(list(joints))

    @staticmethod
    def _joints(joints) -> slice | np.ndarray | None:
        if joints is None:
            return None
        try:
            idx = [int(j) for j in joints]
        except (TypeError, ValueError):
            raise InputTypeError(f"Stack joints: expected joint indices, got {joints!r}") from None
        if not idx or idx[0] < 0 or any(b <= a for a, b in zip(idx, idx[1:], strict=False)):
            raise InputValueError(
                f"Stack joints: expected increasing indices >= 0, got {list(joints)!r}"
            )
        if idx == list(range(idx[0], idx[-1] + 1)):
            return slice(idx[0], idx[-1] + 1)  # a view of each A, no copy
        return np.array(idx)

    def _driven(self, task: Task, robot: Robot) -> Task:
        """``task`` restricted to the columns of the driven joints (as it is if it has one
        column per driven joint)."""
        if task.n == self._driven_count:
            return task
        if task.n != robot.n:
            raise InputValueError(
                f"Stack: task {task.name!r} has {task.n} columns; expected the robot's "
                f"{robot.n} joints or the {self._driven_count} driven ones"
            )
        if self._last_joint >= robot.n:
            raise InputValueError(
                f"Stack joints: joint {self._last_joint} of a robot with {robot.n} joints"
            )
        return Task(
            task.A[:, self.joints], task.b, task.name, task.switching, task.inequality
        )  # the kind kept: an inequality row selected stays one

    @property
    def tasks(self) -> list[TaskBase]:
        return [t for lv in self.levels for t in lv]

    def __getitem__(self, name: str) -> TaskBase:
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(name)

    def hierarchy(self, robot: Robot, m: Measurement) -> Hierarchy:
        """This tick's hierarchy: every task's rows, one level per list (the columns of
        ``joints`` only, if given)."""
        if self.joints is None:
            return Hierarchy(
                [
                    Level([t.compute(robot, m) for t in lv], name="+".join(t.name for t in lv))
                    for lv in self.levels
                ]
            )
        return Hierarchy(
            [
                Level(
                    [self._driven(t.compute(robot, m), robot) for t in lv],
                    name="+".join(t.name for t in lv),
                )
                for lv in self.levels
            ]
        )

    def reset(self) -> None:
        """Reset every task's state (filters, derivative memory, adapted gains)."""
        for t in self.tasks:
            t.reset()

    def __repr__(self) -> str:
        extra = "" if self.form == "acceleration" else f", form={self.form!r}"
        return (
            "Stack("
            + ", ".join("[" + ", ".join(t.name for t in lv) + "]" for lv in self.levels)
            + extra
            + ")"
        )
