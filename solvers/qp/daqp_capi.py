"""DAQP's C API (``daqp_quadprog``) from the installed daqp 0.11.0 extension, for compiled callers.

The Python wrapper costs ~3 us a call (``Model.update`` + ``solve``); the C solve of a cascade
level takes ~0.5 us. This module binds the C entry point of the very extension module ``daqp``
imports, so that a numba kernel can call it through its address (:func:`call_quadprog`).

Only three structs are needed, with the field layout of daqp 0.11.0 (``include/types.h`` and
``include/api.h`` of darnstrom/daqp; the settings end with ``w_soft, eq_reduction, presolve``):

- ``DAQPProblem`` (80 bytes): ``int n, m, ms; double *H, *f, *A, *bupper, *blower; int *sense;
  int *break_points; int nh; int problem_type``
- ``DAQPSettings`` (136 bytes): 5 doubles (primal, dual, zero, pivot, progress tol), ``int
  cycle_tol, iter_limit``, 11 doubles (fval_bound, eps_prox, eta_prox, rho_soft, rel_subopt,
  abs_subopt, sing_tol, refactor_tol, time_limit, w_soft), ``int eq_reduction, presolve``
- ``DAQPResult`` (64 bytes): ``double *x, *lam; double fval, soft_slack; int exitflag, iter,
  nodes; double solve_time, setup_time``

A wrong layout would make the C code read garbage, so nothing is trusted before it is checked
(:func:`_self_check`, at import): the version must be the one bound, ``daqp_default_settings`` must
write the defaults ``daqp.Model().settings`` reports at the offsets above and nothing past 136
bytes, and a few small QPs (equalities, inequalities, bounds, an infeasible one) must give the
same ``x``, multipliers and exit flag as ``daqp.solve`` to 1e-12. Otherwise :data:`AVAILABLE` is
``False`` and :data:`REASON` says why; callers must then not use the binding.
"""

from __future__ import annotations

import ctypes
import importlib.metadata

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

VERSION = "0.11.0"  # the daqp release whose layout is bound here
PROBLEM_BYTES, SETTINGS_BYTES, RESULT_BYTES = 80, 136, 64
# int32 slots of DAQPProblem and DAQPResult; float64 / int32 slots of DAQPSettings
P_N, P_M, P_MS, P_H, P_F, P_A, P_BU, P_BL, P_SENSE = 0, 1, 2, 2, 3, 4, 5, 6, 7  # ints, then ptrs
R_X, R_LAM, R_FVAL, R_EXITFLAG, R_ITER = 0, 1, 2, 8, 9  # ptr/double slots; int32 slots
S_PRIMAL, S_DUAL, S_ZERO, S_EPS_PROX, S_ITER_LIMIT = 0, 1, 2, 7, 11  # doubles; int32 slot
EQUALITY = 5  # sense flag: active and immutable
_DEFAULTS_F64 = {  # slot -> Model().settings key, every double field with its offset / 8
    0: "primal_tol", 1: "dual_tol", 2: "zero_tol", 3: "pivot_tol", 4: "progress_tol",
    6: "fval_bound", 7: "eps_prox", 8: "eta_prox", 9: "rho_soft", 10: "rel_subopt",
    11: "abs_subopt", 12: "sing_tol", 13: "refactor_tol", 14: "time_limit", 15: "w_soft",
}  # fmt: skip
_DEFAULTS_I32 = {10: "cycle_tol", 11: "iter_limit", 32: "eq_reduction", 33: "presolve"}

AVAILABLE = False
REASON = "not checked"
ADDRESS = 0  # of daqp_quadprog, once checked


def settings_buffer(**overrides) -> np.ndarray:
    """A ``DAQPSettings`` (as 17 float64 slots) with daqp's defaults and ``overrides`` applied.

    ``overrides``: ``primal_tol``, ``dual_tol``, ``zero_tol``, ``eps_prox``, ``iter_limit``.
    """
    buf = np.zeros(SETTINGS_BYTES // 8)
    _lib().daqp_default_settings(ctypes.c_void_p(buf.ctypes.data))
    slots = {"primal_tol": S_PRIMAL, "dual_tol": S_DUAL, "zero_tol": S_ZERO, "eps_prox": S_EPS_PROX}
    for key, value in overrides.items():
        if key == "iter_limit":
            buf.view(np.int32)[S_ITER_LIMIT] = int(value)
        else:
            buf[slots[key]] = float(value)
    return buf


@intrinsic
def call_quadprog(typingctx, fn, res, prob, settings):
    """``daqp_quadprog(res, prob, settings)`` at address ``fn``, from numba (all four integers).

    The address is a runtime value (not a constant baked in), so callers stay cacheable.
    """
    if not all(isinstance(t, types.Integer) for t in (fn, res, prob, settings)):
        return None

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr, ptr])  # api.h: void daqp_quadprog
        target = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(target, [builder.inttoptr(a, ptr) for a in args[1:]])
        return context.get_dummy_value()

    return types.void(fn, res, prob, settings), codegen


def _lib() -> ctypes.CDLL:
    import daqp

    lib = ctypes.CDLL(daqp.__file__)  # the loaded extension itself: dlopen returns its handle
    lib.daqp_default_settings.argtypes = [ctypes.c_void_p]
    lib.daqp_default_settings.restype = None
    lib.daqp_quadprog.argtypes = [ctypes.c_void_p] * 3
    lib.daqp_quadprog.restype = None
    return lib


def quadprog(H, f, A, bupper, blower, sense, settings: np.ndarray):
    """One QP through the binding from Python (the self-check's path): ``(x, lam, flag, iter)``."""
    n, m = H.shape[0], bupper.shape[0]
    H, f, A = (np.ascontiguousarray(a, dtype=float).copy() for a in (H, f, A))
    bu, bl = np.array(bupper, dtype=float), np.array(blower, dtype=float)
    sense = np.array(sense, dtype=np.intc)
    x, lam = np.zeros(n), np.zeros(m)
    prob, res = np.zeros(PROBLEM_BYTES // 8, np.int64), np.zeros(RESULT_BYTES // 8, np.int64)
    prob.view(np.int32)[: P_MS + 1] = (n, m, m - A.shape[0])
    prob[P_H : P_SENSE + 1] = [a.ctypes.data for a in (H, f, A, bu, bl, sense)]
    res[R_X], res[R_LAM] = x.ctypes.data, lam.ctypes.data
    _lib().daqp_quadprog(*(ctypes.c_void_p(a.ctypes.data) for a in (res, prob, settings)))
    ri = res.view(np.int32)
    return x, lam, int(ri[R_EXITFLAG]), int(ri[R_ITER])


def _problems():
    """Small QPs of every kind the check covers: ``(H, f, A, bupper, blower, sense)``."""
    rng = np.random.default_rng(0)
    out = []
    for n, m_eq, m_in in ((3, 1, 0), (5, 2, 3), (7, 4, 0), (6, 0, 4)):
        L = rng.standard_normal((n, n))
        A = rng.standard_normal((m_eq + m_in, n))
        b = rng.standard_normal(m_eq + m_in)
        lower = np.concatenate([b[:m_eq], np.full(m_in, -1e30)])
        sense = np.array([EQUALITY] * m_eq + [0] * m_in, np.intc)
        out.append((L @ L.T + n * np.eye(n), rng.standard_normal(n), A, b, lower, sense))
    n = 4  # simple bounds (ms = 2) and general rows
    out.append((np.eye(n), -np.ones(n), np.ones((1, n)), np.array([0.5, 0.5, 1.0]),
                np.array([-0.5, -0.5, -1.0]), np.zeros(3, np.intc)))  # fmt: skip
    infeasible = np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0])  # x0 <= -1, x0 >= 1
    out.append((np.eye(2), np.zeros(2), *infeasible, np.full(2, -1e30), np.zeros(2, np.intc)))
    return out


def _self_check() -> str:
    """``""`` if the binding agrees with ``daqp`` itself, else the reason it must not be used."""
    import daqp

    version = importlib.metadata.version("daqp")
    if version != VERSION:
        return f"daqp {version} installed; the struct layout bound is that of {VERSION}"
    probe = np.full(64, -7.0)  # sentinel past the struct: default_settings must not reach it
    _lib().daqp_default_settings(ctypes.c_void_p(probe.ctypes.data))
    if np.any(probe[SETTINGS_BYTES // 8 :] != -7.0):
        return "daqp_default_settings writes past the 136-byte DAQPSettings bound here"
    defaults, ints = daqp.Model().settings, probe.view(np.int32)
    for slot, key in _DEFAULTS_F64.items():
        if probe[slot] != defaults[key]:
            return f"DAQPSettings.{key}: {probe[slot]!r} at slot {slot}, daqp says {defaults[key]}"
    for slot, key in _DEFAULTS_I32.items():
        if ints[slot] != defaults[key]:
            return f"DAQPSettings.{key}: {ints[slot]} at int slot {slot}, daqp says {defaults[key]}"
    tol = {"primal_tol": 1e-10, "dual_tol": 1e-12, "zero_tol": 1e-14, "iter_limit": 10_000}
    settings = settings_buffer(eps_prox=0.0, **tol)
    for k, (H, f, A, bu, bl, sense) in enumerate(_problems()):
        x, lam, flag, _ = quadprog(H, f, A, bu, bl, sense, settings)
        x_ref, _, flag_ref, info = daqp.solve(
            H.copy(), f.copy(), A.copy(), bu.copy(), bl.copy(), sense.copy(), eps_prox=0.0, **tol
        )
        if flag != flag_ref:
            return f"check QP {k}: exit flag {flag}, daqp.solve gives {flag_ref}"
        if flag_ref == 1 and not (
            np.allclose(x, x_ref, rtol=0, atol=1e-12)
            and np.allclose(lam, info["lam"], rtol=0, atol=1e-12)
        ):
            return f"check QP {k}: answer differs from daqp.solve by {np.abs(x - x_ref).max():.1e}"
    return ""


def _load() -> None:
    global AVAILABLE, REASON, ADDRESS
    try:
        REASON = _self_check()
    except Exception as exc:  # no daqp, no symbol, an unexpected settings dict: unusable
        REASON = f"{type(exc).__name__}: {exc}"
    AVAILABLE = REASON == ""
    if AVAILABLE:
        address = ctypes.cast(_lib().daqp_quadprog, ctypes.c_void_p).value
        if address is None:  # a NULL symbol: nothing to call
            AVAILABLE, REASON = False, "daqp_quadprog resolved to a NULL address"
        else:
            ADDRESS = address


_load()
