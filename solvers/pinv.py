"""The recursive pseudoinverse resolver of 000 eq. (6)-(7).

.. math::
    x_i = x_{i-1} + (A_i N_{i-1})^+ (b_i - A_i x_{i-1}), \\qquad
    N_i = N_{i-1} (I - (A_i N_{i-1})^+ A_i N_{i-1}), \\qquad x_0 = 0,\\; N_0 = I

with ``^+`` the SVD pseudoinverse whose singular values below ``rtol * s_max`` are dropped
(000 section 7, rtol = 1e-2). Optional damping acts on the step only, never on the projector, so
that a damped lower level can never disturb a higher one.
"""

from __future__ import annotations

import time

import numpy as np

from solvers.pinv_active_set import solve_active_set
from solvers.pinv_fused import CALL_FAILED, ROWS_NOT_FINITE, rows_then_pinv
from solvers.pinv_kernel import (
    NOT_CONVERGED,
    OK,
    level_scale,
    pinv_levels_into,
    pinv_recursion_into,
    workspace_size,
)
from stc.errors import ConfigError, InputValueError, StcError
from stc.hierarchy import Capabilities, Hierarchy, Solution, Status
from stc.hierarchy_check import check_hierarchy, require_hierarchy, verify
from stc.rank import NOISE_FLOOR, check_rtol, truncated_svd
from stc.validate import int_option, real_option


class PinvResolver:
    """Recursive pseudoinverse with SVD truncation (000 eq. (6)-(7)).

    Args:
        rtol: relative singular-value tolerance of the truncation (000 section 7: 1e-2).
        damping: damping factor ``lambda`` of the step, ``s / (s^2 + lambda^2)``; 0 is exact.
        kernel: ``"jacobi"`` (compiled recursion on a one-sided Jacobi SVD,
            :mod:`solvers.pinv_kernel`) or ``"lapack"`` (numpy's SVD, the reference).
        max_iter: bound of the active-set loop that solves a hierarchy with inequality rows
            (:mod:`solvers.pinv_active_set`); a loop that hits it is ``Status.MAX_ITER``.
            ``None``: ``50 + 5 m``, ``m`` the hierarchy's inequality rows (each row joins and
            leaves a working set a few times at most on the test draws).
    """

    name = "pinv"
    KERNELS = ("jacobi", "lapack")
    #: not a cascade: no form, no QP-native variant; inequality rows by its active-set loop
    capabilities = Capabilities(inequality_rows=True)
    qp_native = False

    def __init__(
        self,
        rtol: float = 1e-2,
        damping: float = 0.0,
        kernel: str = "jacobi",
        max_iter: int | None = None,
    ):
        if kernel not in self.KERNELS:
            raise ConfigError("resolver.kernel", f"must be one of {self.KERNELS}, got {kernel!r}")
        self.kernel = kernel
        self.rtol = check_rtol(rtol)
        self.damping = real_option("resolver.damping", damping, 0.0)
        self.max_iter = None if max_iter is None else int_option("resolver.max_iter", max_iter, 1)
        self._key: tuple | None = None

    def solve(self, hierarchy: Hierarchy) -> Solution:
        if getattr(hierarchy, "has_inequalities", False):
            return self._solve_inequalities(hierarchy)
        if self.kernel == "jacobi":
            try:
                return self._solve_compiled(hierarchy)
            except Exception as exc:  # not a Hierarchy, or arrays replaced since the Task was
                if isinstance(exc, StcError):  # built (a list, an int or 1-D array): named
                    raise
                require_hierarchy(hierarchy, self.name)
                verify(hierarchy)
                raise
        check_hierarchy(hierarchy, self.name)
        return self._solve_lapack(hierarchy)

    def _solve_inequalities(self, hierarchy: Hierarchy) -> Solution:
        """Inequality rows: the active-set loop around the recursion (numpy's SVD, either
        kernel); its multipliers need an undamped recursion."""
        check_hierarchy(hierarchy, self.name)
        if self.damping:
            raise InputValueError(
                f"pinv: the hierarchy has inequality rows, which take an undamped recursion "
                f"(the active-set multipliers are those of the exact least squares); got "
                f"resolver.damping = {self.damping}"
            )
        try:
            return solve_active_set(hierarchy, self.rtol, self.max_iter)  # None: by the rows
        except np.linalg.LinAlgError:  # NaN or Inf rows, written into a Task after it was built
            verify(hierarchy)
            raise

    def _solve_lapack(self, hierarchy: Hierarchy) -> Solution:
        try:
            return self._lapack(hierarchy)
        except np.linalg.LinAlgError:  # NaN or Inf rows, written into a Task after it was built
            verify(hierarchy)  # raises NonFiniteError naming the task, field and index
            raise

    def _lapack(self, hierarchy: Hierarchy) -> Solution:
        t0 = time.perf_counter()
        n = hierarchy.n
        x = np.zeros(n)  # 000 eq. (6): x_0 = 0
        N = np.eye(n)  # 000 eq. (7): N_0 = I
        ranks = []
        for level in hierarchy.levels:
            A, b = level.stacked()
            cs = level_scale(A)  # a power of two where the squares would over- or underflow
            if cs != 1.0:
                A, b = A * cs, b * cs
            svd = truncated_svd(A @ N, self.rtol, np.linalg.norm(A))
            ranks.append(svd.rank)
            if svd.rank == 0:
                continue
            s = svd.s
            dmp = self.damping * cs  # in the units of the (scaled) rows
            inv_s = s / (s * s + dmp**2) if self.damping else 1.0 / s
            x = x + svd.Vt.T @ (inv_s * (svd.U.T @ (b - A @ x)))  # 000 eq. (6)
            # 000 eq. (7): (A N)^+ (A N) = V_r V_r^T, undamped whatever the step's damping
            N = N - (N @ svd.Vt.T) @ svd.Vt
        ok = bool(np.all(np.isfinite(x)))
        if not ok:
            verify(hierarchy)  # a non-finite input names itself; else the failure is reported
        return Solution(
            x=x if ok else np.full(n, np.nan),
            status=Status.SOLVED if ok else Status.FAILED,
            level_residuals=hierarchy.residuals(x) if ok else np.full(len(hierarchy), np.nan),
            level_ranks=tuple(ranks),
            active_rows=hierarchy.active_switching_rows(),
            solve_time_s=time.perf_counter() - t0,
            failed_level=None if ok else 0,
            message="" if ok else "pinv: the answer is not finite",
        )

    def _solve_compiled(self, hierarchy: Hierarchy) -> Solution:
        t0 = time.perf_counter()
        As, bs, m = (None, None, 0) if hierarchy.prestacked else _level_arrays(hierarchy)
        if As is not None:  # the levels' own arrays: no stacking
            n = As[0].shape[1]
            work = self._buffers(n, len(As), m)
            x, ranks, res = self._x, self._ranks, self._res
            code = pinv_levels_into(
                As, bs, self.rtol, NOISE_FLOOR, self.damping, work, x, ranks, res
            )
        else:
            A, b, offsets = hierarchy.stacked()
            n = A.shape[1]
            work = self._buffers(n, len(offsets) - 1, A.shape[0])
            x, ranks, res = self._x, self._ranks, self._res
            code = pinv_recursion_into(
                A, b, offsets, self.rtol, NOISE_FLOOR, self.damping, work, x, ranks, res
            )
        if code != OK:  # a NaN written into a task after construction: named, not solved
            verify(hierarchy)
        if code == NOT_CONVERGED:  # never seen on the test draws; LAPACK is the safe answer
            return self._solve_lapack(hierarchy)
        ok = code == OK
        return Solution(
            x=x.copy() if ok else np.full(n, np.nan),
            status=Status.SOLVED if ok else Status.FAILED,
            level_residuals=res.copy(),
            level_ranks=tuple(ranks.tolist()),
            active_rows=hierarchy.active_switching_rows(),
            solve_time_s=time.perf_counter() - t0,
            failed_level=None if ok else 0,
            message="" if ok else "pinv: the answer is not finite",
        )

    def solve_fused(self, rows, out: np.ndarray) -> Solution | None:
        """Compute a compiled stack's rows into ``out`` and solve them in one numba call
        (solvers/pinv_fused.py); ``None`` where the rows are not finite or the C call failed
        (the caller then answers with its Python rows).

        ``rows``: what ``stc.codegen.CompiledStack`` hands over (``call``, ``res_ptrs``,
        ``rows``, ``columns``, ``offsets``, ``no_switching`` and ``stacked(out)``, the
        :class:`StackedHierarchy` of a filled buffer). The jacobi kernel only, undamped or not.
        """
        if self.kernel != "jacobi":
            return self.solve(rows.stacked(out)) if rows.fill(out) else None
        t0 = time.perf_counter()
        m, n, offsets = rows.rows, rows.columns, rows.offsets
        work = self._buffers(n, offsets.shape[0] - 1, m)
        x, ranks, res = self._x, self._ranks, self._res
        code = rows_then_pinv(
            rows.call, rows.res_ptrs, out, m, n, offsets, self.rtol, NOISE_FLOOR, self.damping,
            work, x, ranks, res,
        )  # fmt: skip
        if code in (CALL_FAILED, ROWS_NOT_FINITE):
            return None
        if code != OK:  # NOT_CONVERGED or a non-finite answer: the hierarchy path says why
            return self._solve_compiled(rows.stacked(out))
        return Solution(
            x=x.copy(),
            status=Status.SOLVED,
            level_residuals=res.copy(),
            level_ranks=tuple(ranks.tolist()),
            active_rows=rows.no_switching,
            solve_time_s=time.perf_counter() - t0,
        )

    def _buffers(self, n: int, levels: int, m: int) -> np.ndarray:
        """The kernel's work and output arrays, kept while the shape stays (no per-tick churn).

        They make a resolver instance unsafe to share between threads; one per controller.
        """
        key = (n, levels, m)
        if key != self._key:
            self._key = key
            self._work = np.empty(workspace_size(n, m))  # all m rows bound any level's
            self._x, self._res = np.empty(n), np.empty(levels)
            self._ranks = np.empty(levels, np.int64)
        return self._work

    def __repr__(self) -> str:
        return f"PinvResolver(rtol={self.rtol}, damping={self.damping}, kernel={self.kernel!r})"


def _level_arrays(hierarchy: Hierarchy):
    """``(As, bs, rows)``: each level's ``A``, ``b`` as tuples when every level is one task of
    equality rows in C-contiguous writeable arrays (what the controllers build), else
    ``(None, None, 0)`` (then the levels are stacked: several tasks, switching rows, other
    layouts; numba compiles one type of tuple, and a tuple of mixed layouts is not one)."""
    As, bs, rows, n = [], [], 0, -1
    for lv in hierarchy.levels:
        if len(lv.tasks) != 1:
            return None, None, 0
        t = lv.tasks[0]
        A, b = t.A, t.b
        fa, fb = A.flags, b.flags  # one compiled type: C-contiguous, writeable float64
        if t.switching is not None or not (fa.c_contiguous and fb.c_contiguous):
            return None, None, 0
        if not (fa.writeable and fb.writeable):
            return None, None, 0
        # the kernel reads As[i] with b's rows and level 0's columns: a Task's arrays replaced
        # or reshaped since it was built (stc/hierarchy_check.py) must not reach it; the
        # stacked path checks them (dtypes and ranks fail numba's typing, then verify names them)
        shape = A.shape
        if b.size != shape[0] or (n >= 0 and shape[1] != n):
            return None, None, 0
        n = shape[1]
        As.append(A)
        bs.append(b)
        rows += shape[0]
    return tuple(As), tuple(bs), rows
