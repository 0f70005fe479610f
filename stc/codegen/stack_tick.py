"""The rows of every level of a :class:`stc.tasks.Stack` from one compiled C call.

``CompiledStack(stack, robot)`` builds one CasADi SX function of the whole stack
(:mod:`stc.codegen.stack_rows`, one compiler per task type, the kinematics of each frame built
once from the CasADi twin :mod:`stc.robot_symbolic`)::

    stc_stack_<key>(q, qd, p) -> (A, b, act, phi, keep, sum)

``A`` holds the rows of all levels, row-major; ``b`` their right-hand sides; ``act`` the switching
activation of every row (``phi > 0`` and the sign terms are computed in the graph); ``phi`` what
the switching tasks keep; ``keep`` what a task carries to the next tick (the Jacobian of a
backward-difference drift), stored back in the task only on a tick whose compiled rows answer
(on a certified tick the Python rows have advanced the task already); ``sum`` the sum of ``A``
and ``b``, not finite if a row is not. ``p`` is every task's parameters of the tick (targets,
gains; the force rows' ``phi`` and ``g``, which the tasks' own Python state update gives),
packed at every call, so one library serves every target. It is generated as C, compiled once
into the compile cache (:mod:`stc.codegen.compile`) and called through ctypes.

:meth:`CompiledStack.hierarchy` is the drop-in of ``Stack.hierarchy``. Its certificate: where
``check`` (every ``check_every``-th tick, the first after a reset included) the Python rows are
computed too (they advance the tasks' state, as the Python tick does), the compiled rows are made
from the same state and compared, to :data:`RTOL` relative per task (``max |dA|, |db|`` over
``max(1, max |A|, |b|)``; the activations exactly); a mismatch, or a non-finite compiled row on
any tick, makes the Python rows answer and is counted in ``failures`` (``failed_checks`` for
mismatches) and logged. A mismatch also marks the graph ``stale``: rows of another graph may
have answered since the last check (a frame changed after the build), so the Python rows answer
every tick until :meth:`CompiledStack.reset`. A task option the graph does not mirror (a
``FrameTask`` with another orientation error, drift or target rates; discrete switching) is
refused at build time (``NotCompilable``), not left to the certificate.
"""

from __future__ import annotations

import hashlib
import logging
import math

import casadi as ca
import numpy as np

import stc.codegen.contact_rows  # noqa: F401 - registers the contact tasks' compilers
import stc.codegen.frame_rows  # noqa: F401 - registers FrameTask's compiler
from stc.codegen.compile import CompiledFunction, compile_library, generate_source
from stc.codegen.stack_certificate import RTOL, changed, rows_disagreement, snapshot
from stc.codegen.stack_rows import Kinematics, TaskRows, task_rows
from stc.codegen.stacked_hierarchy import (
    StackedHierarchy,
    unchecked_hierarchy,
    unchecked_level,
    unchecked_task,
)
from stc.errors import InputValueError, ShapeError
from stc.hierarchy import _NO_ROWS, Hierarchy, Level, Solution
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks import ForceTask, FrameTask, Stack, structure
from stc.tasks.base import TaskBase

log = logging.getLogger(__name__)


def build_stack_function(stack: Stack, robot: Robot) -> tuple[ca.Function, list[TaskRows], int]:
    """The SX function of the stack's rows (module docstring), each task's :class:`TaskRows`
    (in ``stack.tasks`` order) and the columns of ``A`` (the driven joints). Raises
    ``NotCompilable`` for a task no compiler takes."""
    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    kin = Kinematics(robot, q, qd)
    parts = [task_rows(t, kin) for t in stack.tasks]
    cols = stack.joints
    idx = list(range(robot.n))
    if cols is not None:  # the driven joints' columns only (Stack._driven)
        idx = idx[cols] if isinstance(cols, slice) else [int(c) for c in cols]
    for t, part in zip(stack.tasks, parts, strict=True):
        if part.driven and (cols is None or part.A.size2() != len(idx)):  # as Stack._driven
            raise ShapeError(f"compiled rows of task {t.name!r} (over the driven joints)",
                             f"({part.b.numel()}, {len(idx)}) in a stack with joints",
                             part.A.shape)  # fmt: skip
    A = ca.vertcat(*[p.A if p.driven or cols is None else p.A[:, idx] for p in parts])
    b = ca.vertcat(*[p.b for p in parts])
    act = ca.vertcat(*[p.act if p.act is not None else ca.DM.ones(p.b.numel()) for p in parts])
    phis = [p.phi for p in parts if p.phi is not None]
    phi = ca.vertcat(*phis) if phis else ca.SX.zeros(1)
    keeps = [p.keep for p in parts if p.keep is not None]
    keep = ca.vertcat(*keeps) if keeps else ca.SX.zeros(0, 1)
    params = ca.vertcat(*[p.p for p in parts])
    key = hashlib.sha256(repr((robot.name, robot.n, repr(stack))).encode()).hexdigest()[:10]
    A_flat = ca.densify(ca.reshape(A.T, -1, 1))  # A.T column-major: A row-major
    total = ca.sum1(A_flat) + ca.sum1(ca.densify(b))  # NaN or inf if any row is not finite
    out = ca.vertcat(
        A_flat, ca.densify(b), ca.densify(act), ca.densify(phi), ca.densify(keep), total
    )
    fn = ca.Function(f"stc_stack_{key}", [q, qd, params], [out], ["q", "qd", "p"], ["out"],
                     {"cse": True})  # fmt: skip
    return fn, parts, A.size2()


class CompiledStack:
    """One compiled call for the rows of ``stack`` on ``robot`` (module docstring).

    Args:
        stack: the stack; its tasks are read (targets, gains, state) at every call.
        robot: the robot whose kinematics the graph holds.
        check_every: certify one tick in this many (``1``: every tick; the first tick after
            :meth:`reset` always).
        cache_dir: the compile cache (default ``~/.cache/stc/codegen``).

    Raises:
        NotCompilable: a task no compiler takes (naming it).
        CompileError: no C compiler, or it failed.
    """

    def __init__(self, stack: Stack, robot: Robot, check_every: int = 100, cache_dir=None):
        if isinstance(check_every, bool) or not isinstance(check_every, int) or check_every < 1:
            raise InputValueError(f"check_every: expected an int >= 1, got {check_every!r}")
        self.stack, self.robot, self.check_every = stack, robot, check_every
        fn, self.parts, self._columns = build_stack_function(stack, robot)
        self.function = fn
        self.library = compile_library(generate_source(fn), fn.name(), cache_dir)
        self.compiled = CompiledFunction(self.library, fn)
        self._q, self._qd, self._p = (np.zeros(fn.nnz_in(i)) for i in range(3))
        self._out = np.zeros(fn.nnz_out(0))
        self._last_out = self._out  # compiled_rows' last buffer (hierarchy() stores from it)
        self._plan = self.compiled.plan([self._q, self._qd, self._p], [self._out])
        # solve_fused's view of the same call: the addresses, and a result-pointer array of its own
        self.call, self.res_ptrs = self.compiled.addresses(self._plan)
        self._layout(fn)
        self.ticks = self.checks = self.failed_checks = self.failures = 0
        self.stale = False  # set by a failed certificate (module docstring)
        self.last_compiled = False
        self.last_disagreement = 0.0

    def _layout(self, fn: ca.Function) -> None:
        """Slices of ``p``, of the rows and of ``phi`` per task; the levels' structure."""
        tasks = self.stack.tasks
        self._tasks: list[tuple[TaskBase, TaskRows, slice, slice, slice | None]] = []
        p0 = r0 = f0 = k0 = 0
        keeps: list[tuple[TaskBase, TaskRows, slice]] = []
        for t, part in zip(tasks, self.parts, strict=True):
            k, m = part.p.numel(), part.b.numel()
            fs = None
            if part.phi is not None:
                fs = slice(f0, f0 + part.phi.numel())
                f0 += part.phi.numel()
            if part.keep is not None:
                keeps.append((t, part, slice(k0, k0 + part.keep.numel())))
                k0 += part.keep.numel()
            self._tasks.append((t, part, slice(p0, p0 + k), slice(r0, r0 + m), fs))
            p0, r0 = p0 + k, r0 + m
        self.rows, self.columns = r0, self._columns
        na = r0 * self.columns
        nd = na + 2 * r0 + max(f0, 1)
        self._cuts = (na, na + r0, na + 2 * r0, nd, nd + k0)  # A | b | act | phi | keep | sum
        # (store, task, its slice of the buffer): the memory the tasks carry to the next tick
        self._keeps = [
            (part.store, t, slice(nd + ks.start, nd + ks.stop))
            for t, part, ks in keeps
            if part.store is not None
        ]
        # the tasks whose state the tick updates in Python before the pack (advance), and
        # whose Python rows then come from that state (rows_from_state)
        self._stateful = [
            t
            for t in tasks
            if isinstance(t, ForceTask)
            or (isinstance(t, FrameTask) and t.target_rates == "backward")
        ]
        self._views = [self._p[ps] for _, _, ps, _, _ in self._tasks]  # bound once
        self._packers = [
            (part.pack, t, v) for (t, part, *_), v in zip(self._tasks, self._views, strict=True)
        ]
        switching = any(part.act is not None for part in self.parts)
        if any(part.phi is not None and part.act is None for part in self.parts):
            raise AssertionError("a task keeps phi without switching rows")  # see stacked()
        self._no_switching = None if switching else (_NO_ROWS,) * len(self.stack.levels)
        # the structural attributes the graph baked in, per task (stc.tasks.structure)
        self._structure = [(t, snapshot(t)) for t in tasks]
        self._version = structure.version()
        self._names = ["+".join(t.name for t in lv) for lv in self.stack.levels]
        # per level, its tasks' (name, rows); the levels' row offsets (StackedHierarchy)
        self._level_rows, i, offsets = [], 0, [0]
        for lv in self.stack.levels:
            spans = [(t.name, rs.start, rs.stop) for t, _, _, rs, _ in self._tasks[i : i + len(lv)]]
            self._level_rows.append(spans)
            offsets.append(spans[-1][2])
            i += len(lv)
        self._offsets = np.array(offsets, np.int64)

    def reset(self) -> None:
        """Certify the next tick (call after the stack's own reset); a graph found stale is
        tried again (its first certificate decides)."""
        self.ticks = 0
        self.stale = False

    def _pack(self, m: Measurement) -> None:
        np.copyto(self._q, m.q)
        np.copyto(self._qd, m.qd)
        robot = self.robot
        for pack, t, view in self._packers:
            pack(t, robot, m, view)

    def compiled_rows(self, m: Measurement) -> Hierarchy | None:
        """The compiled rows for the tasks' current state (no state update); ``None`` if a row
        is not finite."""
        self._pack(m)
        out = np.empty(self._out.size)  # the tick's own: the recorder keeps hierarchies
        self._last_out = out  # what hierarchy() stores the tasks' memory from
        if not self.fill(out):
            return None
        if self._no_switching is not None:  # no switching rows: the buffer is the stacked rows
            return self.stacked(out)
        na, nb, nc, nd = self._cuts[:4]
        A = out[:na].reshape(self.rows, self.columns)
        b, act, phi = out[na:nb], out[nb:nc], out[nc:nd]
        tasks = []
        for t, part, _, rs, fs in self._tasks:
            sw = act[rs] if part.act is not None else None
            tasks.append(unchecked_task(A[rs], b[rs], t.name, sw))
            if fs is not None and part.unpack is not None:
                part.unpack(t, phi[fs])
        levels, i = [], 0
        for lv, name in zip(self.stack.levels, self._names, strict=True):
            levels.append(unchecked_level(tasks[i : i + len(lv)], name))
            i += len(lv)
        return unchecked_hierarchy(levels, self._no_switching)

    def python_rows(self, m: Measurement) -> Hierarchy:
        """The Python rows, as ``Stack.hierarchy``, except that the stateful tasks, advanced
        already this tick, give the rows of their state (``rows_from_state``)."""
        levels = []
        for lv, name in zip(self.stack.levels, self._names, strict=True):
            tasks = []
            for t in lv:
                task = (
                    t.rows_from_state(self.robot, m)
                    if t in self._stateful
                    else t.compute(self.robot, m)
                )
                tasks.append(
                    task if self.stack.joints is None else self.stack._driven(task, self.robot)
                )
            levels.append(Level(tasks, name=name))
        return Hierarchy(levels)

    def _begin(self, robot: Robot, m: Measurement) -> bool:
        """A tick's start: the checks, the count, the stateful tasks' update; whether to certify."""
        if robot is not self.robot:
            raise InputValueError(f"CompiledStack: built for {self.robot!r}, called with {robot!r}")
        if m.q.shape != self._q.shape or m.qd.shape != self._qd.shape:
            raise ShapeError("measurement q, qd", f"({self.robot.n},)", m.q.shape)
        check = self.ticks % self.check_every == 0
        self.ticks += 1
        self.last_compiled = False  # until this tick's compiled rows answer
        if structure.version() != self._version:  # a structural attribute was set somewhere
            self._check_structure(m)
        for t in self._stateful:
            t.advance(m)
        return check

    def _check_structure(self, m: Measurement) -> None:
        """Compare this stack's tasks' structural attributes with the graph's; one that differs
        makes the graph stale at once (module docstring), before its rows can answer."""
        self._version = structure.version()
        for t, baked in self._structure:
            for a, value, now in changed(t, baked):
                if not self.stale:
                    self.stale = True
                    self.failures += 1
                    log.warning(
                        "task %r: %s changed from %r to %r after its rows were compiled, at "
                        "t=%.4f: the Python rows answer every tick",
                        t.name, a, value, now, m.t,
                    )  # fmt: skip

    def hierarchy(self, robot: Robot, m: Measurement) -> Hierarchy:
        """This tick's hierarchy, as ``stack.hierarchy(robot, m)`` (module docstring)."""
        check = self._begin(robot, m)
        if self.stale:  # a certificate failed: the graph is not trusted again until reset
            return self.python_rows(m)
        h = self.compiled_rows(m)
        if h is not None and not check:
            self.last_compiled = True
            if self._keeps:
                self._store(self._last_out)
            return h
        return self._certify(h, m)

    def solve(self, resolver, robot: Robot, m: Measurement) -> Solution:
        """``resolver.solve(self.hierarchy(robot, m))``; for a resolver with ``solve_fused``
        (pinv) and a stack without switching rows, the rows and the solve in one compiled call
        on ticks that are not certified (solvers/pinv_fused.py; the same answer to rounding)."""
        fused = getattr(resolver, "solve_fused", None)
        if fused is None or self._no_switching is None:
            return resolver.solve(self.hierarchy(robot, m))
        check = self._begin(robot, m)
        if self.stale:  # a failed certificate or a structural change: not trusted until reset
            return resolver.solve(self.python_rows(m))
        if check:  # a certificate tick: the Python rows are computed anyway
            return resolver.solve(self._certify(self.compiled_rows(m), m))
        self._pack(m)
        out = np.empty(self._out.size)  # the buffer a StackedHierarchy would keep
        sol = fused(self, out)
        if sol is None:  # a row is not finite: the Python rows answer
            return resolver.solve(self._certify(None, m))
        self.last_compiled = True
        if self._keeps:
            self._store(out)
        return sol

    def _store(self, out: np.ndarray) -> None:
        """The memory the tasks carry to the next tick, from the tick's buffer (``keep``)."""
        for store, t, ks in self._keeps:
            store(t, out[ks])

    # -- what solve_fused reads (solvers/pinv_fused.py) ------------------------------------
    @property
    def offsets(self) -> np.ndarray:
        return self._offsets

    @property
    def no_switching(self):
        return self._no_switching

    def fill(self, out: np.ndarray) -> bool:
        """The C call (on the packed inputs) into ``out``; whether every row is finite."""
        self.compiled.call(self._plan)
        np.copyto(out, self._out)
        return math.isfinite(out[-1])

    def stacked(self, out: np.ndarray) -> StackedHierarchy:
        """The :class:`StackedHierarchy` of a filled buffer."""
        na, nb = self._cuts[:2]
        A = out[:na].reshape(self.rows, self.columns)
        return StackedHierarchy(
            A, out[na:nb], self._offsets, self._level_rows, self._names, self._no_switching
        )

    def _certify(self, h: Hierarchy | None, m: Measurement) -> Hierarchy:
        """The compiled rows ``h`` if they equal the Python rows, else the Python rows (and the
        failure counted and logged); ``h = None``: a compiled row was not finite."""
        # the Python rows last: the switching tasks keep the phi their compute wrote
        ref = self.python_rows(m)
        if h is None:
            why = "a compiled row is not finite"
        else:
            self.checks += 1
            self.last_disagreement = rows_disagreement(h, ref)
            if self.last_disagreement <= RTOL:
                self.last_compiled = True
                return h
            self.failed_checks += 1
            self.stale = True  # rows of another graph may have answered since the last check
            why = (
                f"compiled rows differ from the Python rows by {self.last_disagreement:.3g}; "
                "the Python rows answer every tick until reset()"
            )
        self.failures += 1
        self.last_compiled = False
        log.warning(
            "%s (relative tolerance %.0e) at t=%.4f: the Python rows answer (%d failures, "
            "%d of %d checks failed)",
            why, RTOL, m.t, self.failures, self.failed_checks, self.checks,
        )  # fmt: skip
        return ref

    def __repr__(self) -> str:
        return (
            f"CompiledStack({self.library.name}, rows={self.rows}, check_every={self.check_every})"
        )
