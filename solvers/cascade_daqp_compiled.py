"""The reduced-form equality cascade on DAQP's C solver, the whole cascade in one compiled call.

It solves the cascade exactly as :mod:`solvers.cascade_projector` poses it (docs/formulations.md,
"The reduced form as it runs"): for each level, :func:`solvers.cascade_kernel._level` takes pinv's
rank decision on ``A_i N_{i-1}`` and gives the QP rows, and a level of rank ``r > 0`` is

    min 1/2 ||dx||^2   s.t.   U_r^T A_i N_{i-1} dx = U_r^T (b_i - A_i x_{i-1})      # 000 eq. (6)

solved by DAQP (``daqp_quadprog`` through :mod:`solvers.qp.daqp_capi`, with the tolerances of
:mod:`solvers.qp.daqp_`), measured with :func:`solvers.qp.kkt.kkt_equality` (the metric of
``base.accuracy_of``) against the accuracy 1e-9 and lifted, ``x_i = x_{i-1} + N_{i-1} dx``, while
``_level`` shrinks ``N`` (000 eq. (7)). What the Python resolver paid per level (daqp's wrapper
~3 us, a crossing into numba ~1.5 us, bookkeeping) is gone: Python stacks the hierarchy, makes one
call and builds the :class:`Solution`. The verdicts and statuses are those of ``base.judge`` and
``CascadeResolver._failure``; DAQP's exit flag is read as ``daqp_._STATUS`` reads it.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

import solvers.cascade_kernel as cascade_kernel
import solvers.pinv_kernel as pinv_kernel
from solvers.cascade_kernel import _level, _measure_and_lift
from solvers.numba_deps import track
from solvers.qp import daqp_, kkt
from solvers.qp import daqp_capi as capi
from solvers.qp.base import QPStatus
from solvers.qp.daqp_ import _GIVEN, _RAW, _STATUS
from stc.errors import ConfigError, SolverNotFound, StcError
from stc.hierarchy import Capabilities, Hierarchy, Solution, Status
from stc.hierarchy_check import require_hierarchy, verify
from stc.rank import NOISE_FLOOR, check_rtol
from stc.validate import bool_option, int_option, real_option

#: exit flags that come with an answer to be judged (daqp_._result keeps ``x`` for these)
GIVEN_FLAGS = tuple(sorted(f for f, (status, _) in _STATUS.items() if status in _GIVEN))
# why a level failed (info[CODE]); the messages are base.check's / base.judge's
OK, NO_ANSWER, NOT_FINITE, PRIMAL, DUAL, NOT_CONVERGED = range(6)
CODE, LEVEL, FLAG, EQ, DUALRES, CUR, ACC, ITERS = range(8)  # slots of the kernel's ``info``
# test hook (``fault``): corrupt the answer of one level, as tests/test_cascade._Corrupting does
FAULT_NAN, FAULT_PRIMAL, FAULT_INFEASIBLE, FAULT_DUAL = 1, 2, 3, 4


def _size(n: int, m: int, levels: int) -> int:
    """Length of the flat float array :func:`_views` slices (``m``: rows of all levels)."""
    K = max(n, m)
    return 5 * K * n + K * K + 4 * K + 2 * n + (3 * n + 6) * n + 8 + levels


@njit(cache=True)
def _views(F, n, m, levels):  # pragma: no cover - compiled
    """``(mats, R, vecs, C, d, xs, qf, out)`` in the flat ``F``: one argument to dispatch instead
    of eight (numba's dispatch is paid per argument); the Python side takes the same views."""
    K = max(n, m)
    o = 0
    mats = F[o : o + 4 * K * n].reshape((4, K, n))
    o += 4 * K * n
    R = F[o : o + K * K].reshape((K, K))
    o += K * K
    vecs = F[o : o + 3 * K].reshape((3, K))
    o += 3 * K
    C = F[o : o + K * n].reshape((K, n))
    o += K * n
    d = F[o : o + K]
    o += K
    xs = F[o : o + 2 * n].reshape((2, n))
    o += 2 * n
    qf = F[o : o + (3 * n + 6) * n].reshape((3 * n + 6, n))
    o += (3 * n + 6) * n
    return mats, R, vecs, C, d, xs, qf, F[o : o + 8 + levels]


@njit(cache=True)
def _cascade(A, b, offsets, F, qi, I, rtol, tol):  # pragma: no cover - compiled
    """Every level of the stacked hierarchy ``A, b`` (rows between ``offsets``); see the module
    docstring. Answers in ``xs[out[CUR]]``, ``ranks``, residuals ``out[8:]``, verdict ``out[:8]``.

    ``F`` holds the float buffers (:func:`_views`); in it ``qf`` packs daqp's float data (``H``,
    its ``A``, ``f``, ``bupper``, ``blower``, ``x``, ``lam``) and the measure's ``P = I``,
    ``q = 0``. ``qi`` holds the problem, result and settings structs and ``sense``; ``I`` the
    addresses of ``daqp_quadprog`` and of the three structs, the fault hook and the ranks.
    """
    n = A.shape[1]
    L = offsets.shape[0] - 1
    mats, R, vecs, C, d, xs, qf, out = _views(F, n, A.shape[0], L)
    addr, fault, ranks = I[:4], I[4:6], I[6:]
    H, Aq, f, bu, bl = qf[:n], qf[n : 2 * n], qf[2 * n], qf[2 * n + 1], qf[2 * n + 2]
    dx, lam, P, q = qf[2 * n + 3], qf[2 * n + 4], qf[2 * n + 5 : 3 * n + 5], qf[3 * n + 5]
    sense = qi[70 : 70 + n]
    info = out[:8]
    info[:] = 0.0
    ranks[:] = 0
    cur, free, worst, iters = 0, n, 0.0, 0
    for i in range(L):
        lo, hi = offsets[i], offsets[i + 1]
        if free == 0:  # the ranks above add up to n: rank 0 without a call, pinv's rule
            continue
        x = xs[cur]  # rank decision, QP rows C, d and N_i: 000 eq. (7), as the projector
        r, converged, alpha = _level(A[lo:hi], b[lo:hi], lo, free == n, x, mats, R, vecs, C, d,
                                     A, b, rtol, NOISE_FLOOR)  # fmt: skip
        if not converged or r > n:  # r > n: only with NaN rows (daqp's buffers hold n rows)
            info[CODE], info[LEVEL] = NOT_CONVERGED, i
            return
        ranks[i] = r
        free -= r
        if r == 0:
            continue
        # daqp gets its own copies (H = I and f = 0 rewritten too): its data is never ours
        for p in range(n):
            for k in range(n):
                H[p, k] = 1.0 if p == k else 0.0
            f[p] = 0.0
        for k in range(r):
            for p in range(n):
                Aq[k, p] = C[k, p]
            bu[k] = d[k]
            bl[k] = d[k]
            sense[k] = capi.EQUALITY
        qi[capi.P_M] = r  # min 1/2 |dx|^2 s.t. C dx = d: the pinv step, 000 eq. (6)
        # an @intrinsic's typing context is numba's first argument, not the caller's
        capi.call_quadprog(addr[0], addr[1], addr[2], addr[3])  # type: ignore[call-arg]
        flag = qi[20 + capi.R_EXITFLAG]
        if fault[0] == i:
            if fault[1] == FAULT_NAN:
                dx[0] = np.nan
            elif fault[1] == FAULT_PRIMAL:
                dx[:] += 1e-3 * C[0]  # along a constraint row: breaks C dx = d
            elif fault[1] == FAULT_DUAL:
                lam[:r] += 1e-3
            elif fault[1] == FAULT_INFEASIBLE:
                flag = -1
        info[LEVEL], info[FLAG], info[CUR] = i, flag, cur
        if flag not in GIVEN_FLAGS:
            info[CODE] = NO_ANSWER
            return
        # the answer measured (base.accuracy_of) and lifted into xs[1 - cur]
        finite, eq, dual = _measure_and_lift(x, xs[1 - cur], mats, P, q, C[:r], d[:r], dx,
                                             lam[:r], True, alpha)  # fmt: skip
        info[EQ], info[DUALRES] = eq, dual
        if not finite:
            info[CODE] = NOT_FINITE
            return
        if not eq <= tol:  # "not <=": a NaN residual fails too
            info[CODE] = PRIMAL
            return
        if not dual <= tol:
            info[CODE] = DUAL
            return
        worst = max(worst, eq, dual)
        iters += qi[20 + capi.R_ITER]
        cur = 1 - cur
    x = xs[cur]
    for i in range(L):
        lo, hi = offsets[i], offsets[i + 1]
        out[8 + i] = pinv_kernel._residual(A[lo:hi], b[lo:hi], x)
    info[CODE], info[CUR], info[ACC], info[ITERS] = OK, cur, worst, iters


# pinv's rotations, the level kernel, check's metric and the flag table are compiled in
track((_views, _cascade), pinv_kernel, cascade_kernel, kkt, daqp_, capi)


class _Buffers:
    """Everything one shape ``(n, rows, levels)`` needs, with daqp's structs pointing into it."""

    def __init__(self, n: int, rows: int, levels: int, settings: np.ndarray):
        self.F = np.zeros(_size(n, rows, levels))
        self.xs, self.qf, self.out = _views(self.F, n, rows, levels)[5:]
        # daqp's structs point into qf: it must be F's memory, as the kernel's views are
        if not all(v.base is not None and np.shares_memory(v, self.F) for v in (self.xs, self.qf)):
            raise RuntimeError("numba returned copies of the buffers, not views")
        self.qf[2 * n + 5 : 3 * n + 5] = np.eye(n)  # the measure's P = I (q = 0 below it)
        self.qi = np.zeros(70 + n + (n % 2), np.int32)  # 8-byte aligned struct slots
        self.I = np.zeros(6 + levels, np.int64)
        self.fault, self.ranks = self.I[4:6], self.I[6:]
        self.fault[0] = -1
        qf, qi, row = self.qf, self.qi, self.qf.strides[0]
        prob, res = qi[:20].view(np.int64), qi[20:36].view(np.int64)
        qi[capi.P_N], qi[capi.P_MS] = n, 0
        at = [qf.ctypes.data + k * row for k in range(3 * n + 6)]  # the rows' addresses
        # H, f, A, bupper, blower, then sense; break_points NULL, nh 0, problem_type 0 (a QP)
        prob[capi.P_H : capi.P_SENSE] = [at[0], at[2 * n], at[n], at[2 * n + 1], at[2 * n + 2]]
        prob[capi.P_SENSE] = qi.ctypes.data + 70 * 4
        res[capi.R_X], res[capi.R_LAM] = at[2 * n + 3], at[2 * n + 4]
        qi[36:70].view(np.float64)[:] = settings
        self.I[:4] = [capi.ADDRESS, *(qi.ctypes.data + 4 * k for k in (20, 0, 36))]


class CompiledDaqpCascade:
    """:class:`solvers.cascade.CascadeResolver` with ``backend="daqp"``, reduced form, compiled.

    Args:
        rtol: the truncation tolerance (as the pinv and cascade resolvers').
        form, qp_native: only the reduced equality cascade is compiled (anything else:
            :class:`ConfigError`; use ``CascadeResolver``).
        accuracy: acceptance tolerance of each level's answer (daqp backend's: 1e-9).
        iter_limit: daqp's iteration limit (the backend's 10 000).
    """

    name = "cascade:daqp-c"
    #: a compiled cascade of the reduced equality form only (no frozen form, no QP-native variant)
    capabilities = Capabilities(forms=("reduced",), compiled=True)
    qp_native = False
    _MAX_SHAPES = 8

    def __init__(self, rtol=1e-2, form="reduced", qp_native=False, accuracy=None, iter_limit=None):
        qp_native = bool_option("resolver.qp_native", qp_native)
        if form not in self.capabilities.forms or (qp_native and not self.capabilities.qp_native):
            raise ConfigError("resolver.form", f"{self.name} solves the reduced equality cascade "
                              f"only, got form={form!r}, qp_native={qp_native!r}")  # fmt: skip
        rtol = check_rtol(rtol)
        if accuracy is not None:  # 0 would accept no answer; NaN every answer
            accuracy = real_option("resolver.accuracy", accuracy, 0.0, 1.0, lo_open=True)
        if iter_limit is not None:
            iter_limit = int_option("resolver.iter_limit", iter_limit, 1)
        if not capi.AVAILABLE:
            raise SolverNotFound(f"{self.name}: daqp's C API is not usable here ({capi.REASON})")
        backend = daqp_.Backend()
        tolerances = dict(backend.tolerances)
        if iter_limit is not None:
            tolerances["iter_limit"] = int(iter_limit)
        self._settings = capi.settings_buffer(**tolerances)
        self.rtol = float(rtol)
        self.accuracy = float(accuracy if accuracy is not None else backend.accuracy)
        self._buffers: dict[tuple, _Buffers] = {}
        self._fault = (-1, 0)  # test hook (level, FAULT_*), copied into every shape's buffers
        self._general = None  # numpy path, when the Jacobi rotations do not converge

    def solve(self, hierarchy: Hierarchy) -> Solution:
        try:
            return self._solve(hierarchy)
        except Exception as exc:  # not a Hierarchy, or arrays replaced since the Task was built
            if isinstance(exc, StcError):  # (a list, another n): the constructors' checks say
                raise
            require_hierarchy(hierarchy, self.name)
            verify(hierarchy)
            raise

    def _solve(self, hierarchy: Hierarchy) -> Solution:
        t0 = time.perf_counter()
        A, b, offsets = hierarchy.stacked()  # checks each task's b against its A's rows
        if A.dtype != np.float64 or b.dtype != np.float64:
            A, b = A.astype(np.float64), b.astype(np.float64)
        key = (A.shape[1], A.shape[0], offsets.shape[0])
        buf = self._buffers.get(key)
        if buf is None:
            if len(self._buffers) >= self._MAX_SHAPES:
                self._buffers.clear()
            buf = self._buffers[key] = _Buffers(*key[:2], key[2] - 1, self._settings)
            buf.fault[:] = self._fault
        out = buf.out
        _cascade(A, b, offsets, buf.F, buf.qi, buf.I, self.rtol, self.accuracy)
        code = out[CODE]
        if code != OK:
            return self._failure(hierarchy, buf, int(code), t0)
        return Solution(
            x=buf.xs[int(out[CUR])].copy(),
            status=Status.SOLVED,
            level_residuals=out[8:].copy(),
            level_ranks=tuple(buf.ranks.tolist()),
            active_rows=hierarchy.active_switching_rows(),
            solve_time_s=time.perf_counter() - t0,
            extras={"accuracy": float(out[ACC]), "iterations": int(out[ITERS]), "backend": "daqp"},
        )

    def _failure(self, hierarchy: Hierarchy, buf: _Buffers, code: int, t0: float) -> Solution:
        """``CascadeResolver._failure``: the higher levels' ``x`` kept, NaN when nothing is."""
        verify(hierarchy)  # a NaN or Inf written into a task after construction: named
        out = buf.out
        if code == NOT_CONVERGED:  # never seen on the test draws: numpy's SVD path answers
            if self._general is None:
                from solvers.cascade import CascadeResolver

                self._general = CascadeResolver("daqp", rtol=self.rtol, accuracy=self.accuracy)
            return self._general._solve_general(hierarchy)
        level, flag = int(out[LEVEL]), int(out[FLAG])
        status = _STATUS.get(flag, (QPStatus.FAILED, ""))[0]
        raw = _RAW.get(flag, f"{flag}: unknown exit flag")
        reason = {
            NO_ANSWER: f"no solution (status {raw})",
            NOT_FINITE: f"non-finite solution (status {raw})",
            PRIMAL: f"primal residual {out[EQ]:.2e} > tolerance {self.accuracy:.1e}",
            DUAL: f"dual residual {out[DUALRES]:.2e} > tolerance {self.accuracy:.1e}",
        }[code]
        if level == 0:
            x = np.full(hierarchy.n, np.nan)  # never a silent zero command
            given = code != NO_ANSWER and status not in (QPStatus.INFEASIBLE, QPStatus.FAILED)
            state = Status.INACCURATE if given else (
                Status.INFEASIBLE if status == QPStatus.INFEASIBLE else Status.FAILED)  # fmt: skip
        else:
            x, state = buf.xs[int(out[CUR])].copy(), Status.DEGRADED
        return Solution(
            x=x,
            status=state,
            level_residuals=hierarchy.residuals(np.nan_to_num(x)),
            level_ranks=tuple(buf.ranks.tolist()),
            active_rows=tuple(lv.active_switching_rows() for lv in hierarchy.levels),
            solve_time_s=time.perf_counter() - t0,
            failed_level=level,
            message=f"{self.name} level {level}: {reason}",
            extras={"raw_status": raw, "backend": "daqp"},
        )

    def _inject(self, level: int = -1, kind: int = 0) -> None:
        """Test hook: corrupt the answer of ``level`` (``FAULT_*``); no arguments: off again."""
        self._fault = (level, kind)
        for buf in self._buffers.values():
            buf.fault[:] = self._fault

    def __repr__(self) -> str:
        return f"CompiledDaqpCascade(rtol={self.rtol})"
