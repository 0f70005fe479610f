"""Tasks, levels, hierarchies and solutions: what every resolver takes and returns.

A *task* is a block of rows ``A x = b``; a *level* is a list of tasks of one priority; a
*hierarchy* is the ordered list of levels, level 1 (index 0) highest. A task may be a block of
*switching rows*: each row carries its activation ``pos(phi)`` (002 eq. 9, 17), and an inactive
row is a zero row for every resolver, so that the row count never changes between ticks.

A task may also be a block of *inequality rows* ``A x <= b`` (``Task(A, b, inequality=True)``;
two-sided bounds ``lower <= A x <= upper`` through :meth:`Task.bounds`): at its level the rows
are met where they can be and violated by the least squares of their slack ``w`` where they
cannot (``A x - w <= b``, ``min ||w||^2`` with the level's equality residual), and every level
below keeps what the level reached (docs/formulations.md, "Inequality rows"). Only resolvers
whose :class:`Capabilities` declare ``inequality_rows`` solve such a hierarchy;
:meth:`Level.stacked` and :meth:`Hierarchy.stacked`, the equality resolvers' view, refuse it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from stc.errors import InputTypeError, InputValueError, ShapeError, SolverFailure
from stc.validate import as_finite, is_finite_float_array, plain

_NO_ROWS = np.zeros(0, dtype=int)
_NO_ROWS.flags.writeable = False


class Task:
    """A block of rows ``A x = b`` with an optional switching activation per row, or a block of
    inequality rows ``A x <= b``.

    Args:
        A: ``(m, n)`` task matrix.
        b: ``(m,)`` task vector.
        name: used in error messages and logs.
        switching: ``None`` for equality rows, or an ``(m,)`` activation (0 or 1 per row, the
            ``pos(phi)`` of 002 eq. 9): the rows are switching inequality rows ``A x <= b`` of a
            sliding-mode constraint, present as equalities while active (1), zero rows while
            inactive (0).
        inequality: the rows are inequality rows ``A x <= b`` of the hierarchy (held between
            samples, not switched; see the module docstring). Not with ``switching``.

    Raises:
        InputValueError: ``switching`` given for inequality rows.
    """

    __slots__ = ("A", "b", "name", "switching", "inequality")

    def __init__(self, A, b, name: str = "task", switching=None, inequality: bool = False):
        self.name = str(name)
        if inequality is not False and not isinstance(inequality, bool | np.bool_):
            raise InputTypeError(  # "no" or 1 would pass as truthy
                f"task {self.name!r}.inequality: expected a bool, got {type(inequality).__name__}"
            )
        self.inequality = inequality is not False and bool(inequality)
        if self.inequality and switching is not None:
            raise InputValueError(
                f"task {self.name!r}: inequality rows are held at every sample, they take no "
                "switching activation (a switching row is the other kind: pass one or the other)"
            )
        # the cheap check first: the field names of as_finite's messages cost more to format
        # than a control tick's arrays cost to check
        if not is_finite_float_array(A, 2):
            A = as_finite(f"task {self.name!r}.A", A, ndim=2)
        self.A = A
        m = A.shape[0]
        if not (is_finite_float_array(b, 1) and b.shape[0] == m):
            b = as_finite(f"task {self.name!r}.b", b, shape=(m,))
        self.b = b
        if switching is None:
            self.switching = None
        else:
            act = as_finite(f"task {self.name!r}.switching", switching, shape=(m,))
            if not np.all((act == 0.0) | (act == 1.0)):
                bad = act[(act != 0.0) & (act != 1.0)][0]
                raise InputValueError(
                    f"task {self.name!r}.switching: activations must be 0 or 1, got {plain(bad)}"
                )
            self.switching = act

    @classmethod
    def bounds(cls, A, lower=None, upper=None, name: str = "bounds") -> Task:
        """Two-sided bounds ``lower <= A x <= upper`` as inequality rows: ``A x <= upper`` for
        every finite ``upper``, then ``-A x <= -lower`` for every finite ``lower`` (an infinite
        entry is no bound; a row with neither bound is left out).

        Raises:
            InputValueError: no bound given, a NaN bound, ``lower > upper`` (naming the row), or
                no finite bound at all.
            ShapeError, NonFiniteError: ``A`` or a bound of the wrong shape, ``A`` not finite.
        """
        if lower is None and upper is None:
            raise InputValueError(f"task {name!r}: bounds need a lower or an upper bound")
        A = as_finite(f"task {name!r}.A", A, ndim=2)
        m = A.shape[0]
        lo = _bound(name, "lower", lower, m, -np.inf)
        hi = _bound(name, "upper", upper, m, np.inf)
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            i = int(bad[0])
            raise InputValueError(
                f"task {name!r} row {i}: lower bound {plain(lo[i])} > upper bound {plain(hi[i])}"
            )
        up, dn = np.isfinite(hi), np.isfinite(lo)
        if not (up.any() or dn.any()):
            raise InputValueError(f"task {name!r}: every bound is infinite, no row to hold")
        rows = np.vstack([A[up], -A[dn]])
        return cls(rows, np.concatenate([hi[up], -lo[dn]]), name, inequality=True)

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def m(self) -> int:
        return self.A.shape[0]

    @property
    def kind(self) -> str:
        """``"equality"``, ``"switching"`` or ``"inequality"``."""
        if self.inequality:
            return "inequality"
        return "equality" if self.switching is None else "switching"

    @property
    def inactive(self) -> bool:
        """True when every row is a switching row that is currently off."""
        return self.switching is not None and not self.switching.any()

    def effective(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows as every equality resolver sees them: inactive switching rows zeroed.

        Raises:
            InputValueError: the task is a block of inequality rows (no equality view).
        """
        if self.inequality:
            raise _refused(f"task {self.name!r}")
        if self.switching is None:
            return self.A, self.b
        return self.A * self.switching[:, None], self.b * self.switching

    def __repr__(self) -> str:
        kind = self.kind
        if self.switching is not None:
            kind += f" {int(self.switching.sum())}"
        return f"Task({self.name!r}, m={self.m}, n={self.n}, {kind})"


class Level:
    """Tasks of one priority, stacked in the given order."""

    __slots__ = ("tasks", "name", "has_inequalities")

    def __init__(self, tasks: Sequence[Task], name: str | None = None):
        try:
            self.tasks = list(tasks)
        except TypeError:  # a lone Task, None: not a sequence of tasks
            raise InputTypeError(
                f"level {name!r}: expected a list of Task, got {type(tasks).__name__}"
            ) from None
        if not self.tasks:
            raise InputValueError(f"level {name!r}: needs at least one task")
        for i, t in enumerate(self.tasks):
            if not isinstance(t, Task):
                raise InputTypeError(
                    f"level {name!r} task {i}: expected Task, got {type(t).__name__}"
                )
        n = self.tasks[0].n
        for t in self.tasks[1:]:
            if t.n != n:
                raise ShapeError(f"task {t.name!r}.A (level {name!r})", f"(*, {n})", t.A.shape)
        self.name = name if name is not None else "+".join(t.name for t in self.tasks)
        self.has_inequalities = any(t.inequality for t in self.tasks)

    @property
    def n(self) -> int:
        return self.tasks[0].n

    @property
    def m(self) -> int:
        return sum(t.m for t in self.tasks)

    def stacked(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of the level with inactive switching rows zeroed (002 eq. 9, 17).

        Raises:
            InputValueError: the level has inequality rows (see :meth:`equality_rows`,
                :meth:`inequality_rows`); an equality resolver must not drop them unseen.
        """
        if self.has_inequalities:
            raise _refused(f"level {self.name!r}")
        if len(self.tasks) == 1:
            return self.tasks[0].effective()
        rows = [t.effective() for t in self.tasks]
        return np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows])

    def equality_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)``: the equality and switching rows (inactive ones zeroed), in task order."""
        rows = [t.effective() for t in self.tasks if not t.inequality]
        if not rows:
            return np.zeros((0, self.n)), np.zeros(0)
        return np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows])

    def inequality_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """``(G, h)``: the inequality rows ``G x <= h`` of the level, in task order."""
        rows = [(t.A, t.b) for t in self.tasks if t.inequality]
        if not rows:
            return np.zeros((0, self.n)), np.zeros(0)
        return np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows])

    def split(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A_eq, b_eq, G, h)``: equality rows and the *active* switching rows as ``G x <= h``.

        Used by the QP-native variant, where a sliding-mode constraint stays an inequality.

        Raises:
            InputValueError: the level has inequality rows (the QP-native variant poses
                switching rows only).
        """
        if self.has_inequalities:
            raise _refused(f"level {self.name!r}", "the QP-native split")
        eq = [(t.A, t.b) for t in self.tasks if t.switching is None]
        ineq = [
            (t.A[t.switching > 0], t.b[t.switching > 0])
            for t in self.tasks
            if t.switching is not None
        ]
        n = self.n
        A_eq = np.vstack([a for a, _ in eq]) if eq else np.zeros((0, n))
        b_eq = np.concatenate([b for _, b in eq]) if eq else np.zeros(0)
        G = np.vstack([a for a, _ in ineq]) if ineq else np.zeros((0, n))
        h = np.concatenate([b for _, b in ineq]) if ineq else np.zeros(0)
        return A_eq, b_eq, G, h

    def active_switching_rows(self) -> np.ndarray:
        """Indices (in the stacked level) of switching rows that are active."""
        if all(t.switching is None for t in self.tasks):
            return _NO_ROWS  # the common case, on the per-tick path: no allocation
        idx: list[np.intp] = []
        offset = 0
        for t in self.tasks:
            if t.switching is not None:
                idx.extend(offset + np.flatnonzero(t.switching))
            offset += t.m
        return np.asarray(idx, dtype=int)

    def __repr__(self) -> str:
        return f"Level({self.name!r}, m={self.m}, tasks={len(self.tasks)})"


class Hierarchy:
    """Levels in strict priority order, index 0 the highest."""

    __slots__ = ("levels", "_no_switching", "has_inequalities")
    #: True where :meth:`stacked` costs nothing (the rows already are one matrix, e.g. the
    #: compiled stack's, stc.codegen.stacked_hierarchy): a resolver may then skip the levels
    prestacked = False

    def __init__(self, levels: Sequence[Level]):
        try:
            self.levels = list(levels)
        except TypeError:  # a lone Level, None
            raise InputTypeError(
                f"hierarchy: expected a list of Level, got {type(levels).__name__}"
            ) from None
        if not self.levels:
            raise InputValueError("hierarchy: needs at least one level")
        n = None  # taken from level 0 once its type is checked (None has no .n)
        for i, lv in enumerate(self.levels):
            if not isinstance(lv, Level):
                raise InputTypeError(
                    f"hierarchy level {i}: expected Level, got {type(lv).__name__}"
                )
            if n is None:
                n = lv.n
            elif lv.n != n:
                raise ShapeError(f"hierarchy level {i} ({lv.name!r})", f"(*, {n})", (lv.m, lv.n))
        switching = any(t.switching is not None for lv in self.levels for t in lv.tasks)
        # without switching rows every solve reports the same empty active sets: built once
        self._no_switching = None if switching else (_NO_ROWS,) * len(self.levels)
        self.has_inequalities = any(lv.has_inequalities for lv in self.levels)

    @property
    def n(self) -> int:
        return self.levels[0].n

    def __len__(self) -> int:
        return len(self.levels)

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, b, offsets)``: every level's rows stacked, level ``i`` in rows
        ``offsets[i]:offsets[i+1]``, inactive switching rows zeroed (002 eq. 9, 17).

        Raises:
            InputValueError: the hierarchy has inequality rows (an equality resolver's view
                would drop them).
        """
        if self.has_inequalities:
            raise _refused("hierarchy")
        As, bs, offsets = [], [], [0]
        rows = 0
        for lv in self.levels:
            for t in lv.tasks:
                if t.switching is None:  # the common case, without effective()'s call
                    As.append(t.A)
                    bs.append(t.b)
                else:
                    a, bb = t.effective()
                    As.append(a)
                    bs.append(bb)
                m = t.A.shape[0]
                if t.b.size != m:  # t.b replaced or reshaped after the Task was built:
                    Task(t.A, t.b, t.name, t.switching)  # its checks raise, naming task and field
                rows += m
            offsets.append(rows)
        # one concatenate for all tasks: vstack's atleast_2d and per-level stacks cost on this path
        return np.concatenate(As, axis=0), np.concatenate(bs), np.array(offsets)

    def active_switching_rows(self) -> tuple[np.ndarray, ...]:
        """Per level, the indices of its active switching rows (see :class:`Level`)."""
        if self._no_switching is not None:
            return self._no_switching
        return tuple(lv.active_switching_rows() for lv in self.levels)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Euclidean residual ``||A_i x - b_i||`` of every level (inactive rows zeroed); an
        inequality row counts by its violation ``pos(A x - b)``, its optimal slack."""
        out = np.empty(len(self.levels))
        for i, lv in enumerate(self.levels):
            if not lv.has_inequalities:
                A, b = lv.stacked()
                out[i] = robust_norm(A @ x - b)
                continue
            A, b = lv.equality_rows()
            G, h = lv.inequality_rows()
            out[i] = robust_norm(np.concatenate([A @ x - b, np.maximum(G @ x - h, 0.0)]))
        return out

    def __repr__(self) -> str:
        return f"Hierarchy(n={self.n}, levels={[lv.m for lv in self.levels]})"


def _bound(name: str, which: str, value, m: int, missing: float) -> np.ndarray:
    """A bound of :meth:`Task.bounds` as an ``(m,)`` array: ``None`` is ``missing``, a scalar
    applies to every row, ``+-inf`` means no bound and NaN is refused."""
    if value is None:
        return np.full(m, missing)
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(m, float(v))
    if v.shape != (m,):
        raise ShapeError(f"task {name!r}.{which}", f"({m},)", v.shape)
    if np.isnan(v).any():
        i = int(np.flatnonzero(np.isnan(v))[0])
        raise InputValueError(f"task {name!r}.{which}[{i}]: a bound is a number or +-inf, got nan")
    return v


def _refused(what: str, view: str = "an equality resolver's stacked rows") -> InputValueError:
    return InputValueError(
        f"{what} has inequality rows, which {view} would drop; solve it with a resolver whose "
        "capabilities declare inequality_rows (pinv, a cascade on an inequality-capable backend)"
    )


def robust_norm(v: np.ndarray) -> float:
    """``||v||``, also where its squares would over- or underflow (numpy's ``norm`` returns Inf
    for entries of 1e155 and 0 for entries of 1e-155): scaled by the largest entry there."""
    big = float(np.abs(v).max()) if v.size else 0.0
    if not (big > 1e150 or 0.0 < big < 1e-150) or not math.isfinite(big):
        return float(np.linalg.norm(v))
    return big * float(np.linalg.norm(v / big))


class Status(enum.StrEnum):
    """Outcome of a solve. Only ``SOLVED`` means ``x`` may be applied as computed."""

    SOLVED = "solved"
    INFEASIBLE = "infeasible"  # a QP-native inequality set could not be met
    INACCURATE = "inaccurate"  # the backend answered but its answer failed the accuracy check
    FAILED = "failed"  # the backend raised, returned nothing or non-finite numbers, or cycled
    DEGRADED = "degraded"  # higher levels solved, a lower level failed (x keeps the higher ones)
    MAX_ITER = "max_iter"  # an active-set loop hit its iteration bound before its conditions held


@dataclass
class Solution:
    """What a resolver returns.

    Attributes:
        x: the solution (for a failed lower level, the solution of the levels above it).
        status: see :class:`Status`.
        level_residuals: ``||A_i x - b_i||`` per level, with inactive switching rows zeroed.
        level_ranks: rank used at each level (the rank decision of the ``rtol`` truncation).
        active_rows: per level, indices of the active switching rows.
        solve_time_s: wall time of the solve.
        failed_level: index of the first level that failed, or ``None``.
        message: a human-readable reason when ``status`` is not ``SOLVED``.
        extras: backend-specific figures (iterations, achieved accuracy, ...); for a
            hierarchy with inequality rows, ``"inequality_active"``: per level, the indices (in
            the level's inequality rows, task order) of the rows the answer meets with equality
            or violates (its working sets).
    """

    x: np.ndarray
    status: Status
    level_residuals: np.ndarray
    level_ranks: tuple[int, ...]
    active_rows: tuple[np.ndarray, ...]
    solve_time_s: float
    failed_level: int | None = None
    message: str = ""
    extras: dict = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.status is Status.SOLVED

    def raise_for_status(self) -> Solution:
        """Return self when solved, else raise :class:`SolverFailure` with the reason."""
        if not self.found:
            raise SolverFailure(
                f"solve {self.status.value} at level {self.failed_level}: {self.message}"
            )
        return self


@dataclass(frozen=True)
class Capabilities:
    """What a resolver can be asked to do, declared by its class (``resolver.capabilities``) and
    queryable by name before one is built (``solvers.registry.capabilities("daqp-c")``).

    Attributes:
        forms: the cascade forms it solves (``"reduced"``, ``"frozen"``); empty for a resolver
            that is not a cascade of QPs (the pinv), which takes no ``form`` option.
        qp_native: it offers the QP-native variant (``qp_native=True``: active switching rows as
            hard inequalities, a different controller).
        inequalities: its QPs take inequality rows ``G x <= h``.
        inequality_rows: it solves hierarchies with inequality rows (``Task(..., inequality=True)``)
            exactly, at every level; a resolver without it refuses them (``InputValueError``).
        compiled: the whole cascade is one compiled call (a *compiled cascade*, selected as a
            cascade backend by name, e.g. ``"daqp-c"``).
    """

    forms: tuple[str, ...] = ()
    qp_native: bool = False
    inequalities: bool = False
    inequality_rows: bool = False
    compiled: bool = False


@runtime_checkable
class Resolver(Protocol):
    """Anything that turns a :class:`Hierarchy` into a :class:`Solution`.

    The resolvers of ``solvers`` also declare their :class:`Capabilities` (``capabilities``) and
    say whether they pose switching rows as inequalities (``qp_native``); a controller asks
    those, never the name.
    """

    name: str

    def solve(self, hierarchy: Hierarchy) -> Solution: ...
