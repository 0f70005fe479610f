"""The compiled stack's rows and pinv's recursion in one numba call (``PinvResolver.solve_fused``).

``stc.codegen.CompiledStack`` computes every level's rows with one call of a CasADi-generated
C function; ``pinv`` then solves them (000 eq. (6)-(7)) in its numba kernel. Through Python that
is a ctypes call, a copy of the output, a hierarchy object and a second dispatch, ~8 us of a
~20 us stack tick. Here the kernel calls the C function itself, through its address (CasADi's
calling convention, ``int f(const double** arg, double** res, casadi_int* iw, double* w, int
mem)``), reads the rows where the C code wrote them and runs :func:`pinv_recursion_into` on
them: the same recursion, so the same rank decisions and, to rounding, the same answer.

The rows must be equality rows without switching (the stacks ``CompiledStack`` hands over as a
:class:`stc.codegen.stacked_hierarchy.StackedHierarchy`); the C output is ``A`` row-major, then
``b``, then whatever else the graph writes, and its last value is the sum of ``A`` and ``b``
(NaN or Inf where any row is not finite: :data:`ROWS_NOT_FINITE`, and the caller answers with
its Python rows).
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

import solvers.pinv_kernel as pinv_kernel
from solvers.numba_deps import track
from solvers.pinv_kernel import FASTMATH, pinv_recursion_into

#: codes beyond pinv_kernel's OK, NOT_CONVERGED, NOT_FINITE
CALL_FAILED, ROWS_NOT_FINITE = 10, 11


@intrinsic
def _call_casadi(typingctx, fn, arg, res, iw, w):
    """``fn(arg, res, iw, w, 0)`` at address ``fn`` (all five integers), its int result."""
    if not all(isinstance(t, types.Integer) for t in (fn, arg, res, iw, w)):
        return None

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(i32, [ptr, ptr, ptr, ptr, i32])
        target = builder.inttoptr(args[0], fnty.as_pointer())
        call = builder.call(target, [builder.inttoptr(a, ptr) for a in args[1:]] + [i32(0)])
        return builder.sext(call, ir.IntType(64))

    return types.int64(fn, arg, res, iw, w), codegen


@njit(cache=True, fastmath=FASTMATH)
def rows_then_pinv(
    call, res_ptrs, out, rows, cols, offsets, rtol, noise_floor, damping, work, x, ranks, res
):  # pragma: no cover - compiled
    """The C call into ``out``, then pinv's recursion on its rows; returns a code (module
    docstring). ``call``: int64 ``[fn, arg pointers, iw, w]`` addresses; ``res_ptrs``: the
    function's int64 result-pointer array, whose slot 0 is pointed at ``out`` here."""
    res_ptrs[0] = out.ctypes.data
    ptrs = res_ptrs.ctypes.data
    code: int = _call_casadi(call[0], call[1], ptrs, call[2], call[3])  # type: ignore[call-arg]
    if code != 0:
        return CALL_FAILED
    total = out[out.shape[0] - 1]
    if not total - total == 0.0:
        return ROWS_NOT_FINITE
    na = rows * cols
    A = out[:na].reshape((rows, cols))
    b = out[na : na + rows]
    return pinv_recursion_into(A, b, offsets, rtol, noise_floor, damping, work, x, ranks, res)


# the kernel compiles pinv_kernel's functions into itself: recompile when that file changes
track((rows_then_pinv,), pinv_kernel)
