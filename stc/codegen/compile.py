"""C source from a CasADi function, a compile cache keyed by the source, and ctypes calls.

``generate_source`` writes CasADi's C (``CodeGenerator``) plus a small timing driver;
``compile_library`` builds it with the system compiler (``$CC``, else ``cc``; :data:`FLAGS`)
into ``<cache>/<name>_<key>.so``, ``key`` a SHA-256 of the source and the flags, once: a library
whose key is already there is loaded as is, without a compiler (so a new ``$CC`` alone does not
rebuild; delete the cache for that). ``CompiledFunction`` loads it
and calls CasADi's generated entry point
``<name>(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem)``
on buffers allocated once, sized by the generated ``<name>_work``.

The timing driver, ``stc_time_calls``, calls the function ``count`` times in C and stores the
``clock_gettime(CLOCK_MONOTONIC)`` time of every call, so the compute is measured apart from
the ctypes call.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from stc.errors import CompiledCallError, CompileError, InputValueError, ShapeError

DEFAULT_CACHE = Path("~/.cache/stc/codegen")
# no fused multiply-adds (gcc contracts by default where the target has FMA): the C then rounds
# like numpy, operation by operation, so sign decisions on phi match the Python tick's
FLAGS = ("-O3", "-shared", "-fPIC", "-ffp-contract=off")
_PTR = ctypes.POINTER(ctypes.c_double)

_DRIVER = r"""
/* stc timing driver: per-call wall time of {name}, measured in C */
#include <time.h>
CASADI_SYMBOL_EXPORT int stc_time_calls(const casadi_real** arg_sets, casadi_int n_sets,
    casadi_int sz_arg, casadi_real** res, casadi_int* iw, casadi_real* w, casadi_int count,
    double* ns) {{
  struct timespec a, b;
  casadi_int k;
  int rc = 0;
  for (k = 0; k < count; ++k) {{
    const casadi_real** arg = arg_sets + (k % n_sets) * sz_arg;
    clock_gettime(CLOCK_MONOTONIC, &a);
    rc |= {name}(arg, res, iw, w, 0);
    clock_gettime(CLOCK_MONOTONIC, &b);
    ns[k] = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
  }}
  return rc;
}}
"""


def generate_source(fn: ca.Function) -> str:
    """C source of ``fn`` (CasADi ``CodeGenerator``) with the timing driver appended."""
    cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False, "casadi_int": "long long int"})
    cg.add(fn)
    # clock_gettime is POSIX: declare it before any header, whatever -std the compiler uses
    return "#define _POSIX_C_SOURCE 199309L\n" + cg.dump() + _DRIVER.format(name=fn.name())


def compiler() -> list[str]:
    """The compiler command: ``$CC`` (split like a shell would) or ``cc``."""
    return shlex.split(os.environ.get("CC") or "cc")


def compile_library(source: str, name: str, cache_dir: str | os.PathLike | None = None) -> Path:
    """The shared library of ``source``, compiled once per source hash into ``cache_dir``.

    Raises:
        CompileError: no compiler, or it failed (its stderr is in the message).
    """
    cache = Path(cache_dir if cache_dir is not None else DEFAULT_CACHE).expanduser()
    key = hashlib.sha256(" ".join(FLAGS).encode() + b"\n" + source.encode()).hexdigest()[:20]
    lib = cache / f"{name}_{key}.so"
    if lib.exists():
        return lib
    cache.mkdir(parents=True, exist_ok=True)
    src = cache / f"{name}_{key}.c"
    src.write_text(source)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=cache)  # compile aside, then rename: atomic
    os.close(fd)
    cmd = [*compiler(), *FLAGS, "-o", tmp, str(src), "-lm"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        os.unlink(tmp)
        raise CompileError(f"C compiler {cmd[0]!r} (from $CC or 'cc') not found: {exc}") from exc
    if done.returncode != 0:
        os.unlink(tmp)
        msg = (done.stderr or done.stdout).strip() or "(no output)"
        raise CompileError(
            f"{shlex.join(cmd)} failed with exit status {done.returncode}: {msg[:4000]}"
        )
    os.replace(tmp, lib)
    return lib


class CompiledFunction:
    """A compiled CasADi function: its work arrays, and calls on caller-owned buffers.

    Inputs and outputs are dense float64 vectors of ``fn``'s sizes; ``plan`` binds them once into
    the pointer arrays of a call, so that a call converts nothing.
    """

    def __init__(self, path: Path, fn: ca.Function):
        self.path, self.name = Path(path), fn.name()
        self.lib = ctypes.CDLL(str(self.path))
        self._fn = getattr(self.lib, self.name)
        self._fn.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work = getattr(self.lib, f"{self.name}_work")
        if work(*[ctypes.byref(s) for s in sizes]) != 0:
            raise CompileError(f"{self.path}: {self.name}_work failed")
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(s.value) for s in sizes)
        self.n_in = [fn.nnz_in(i) for i in range(fn.n_in())]
        self.n_out = [fn.nnz_out(i) for i in range(fn.n_out())]
        self._iw = np.zeros(max(self.sz_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(self.sz_w, 1))
        self._iw_p = self._iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong))
        self._w_p = self._w.ctypes.data_as(_PTR)

    def _check(self, arrays, sizes, what: str) -> None:
        if len(arrays) != len(sizes):
            raise InputValueError(f"{self.name}: {len(arrays)} {what}, expected {len(sizes)}")
        for i, (a, k) in enumerate(zip(arrays, sizes, strict=True)):
            ok = a.dtype == np.float64 and a.shape == (k,) and a.flags.c_contiguous
            if not ok:
                raise ShapeError(f"{self.name}: {what} {i} (float64)", f"({k},)", a.shape)

    def plan(self, inputs: list[np.ndarray], outputs: list[np.ndarray]) -> tuple:
        """Pointer arrays for a call reading ``inputs`` and writing ``outputs`` (kept alive by
        the caller; inputs and outputs must not overlap: outputs are written as inputs are read)."""
        self._check(inputs, self.n_in, "inputs")
        self._check(outputs, self.n_out, "outputs")
        arg = (_PTR * self.sz_arg)(*[a.ctypes.data_as(_PTR) for a in inputs])
        res = (_PTR * self.sz_res)(*[a.ctypes.data_as(_PTR) for a in outputs])
        return arg, res, inputs, outputs

    def addresses(self, plan: tuple) -> tuple[np.ndarray, np.ndarray]:
        """For a compiled caller (solvers/pinv_fused.py): int64 ``[function, plan's argument
        pointers, iw, w]`` and a zeroed result-pointer array of the function's size, whose slot 0
        the caller points at its output. Valid while this object and ``plan`` live."""
        fn = ctypes.cast(self._fn, ctypes.c_void_p).value
        addr = [fn, ctypes.addressof(plan[0]), self._iw.ctypes.data, self._w.ctypes.data]
        return np.array(addr, np.int64), np.zeros(max(self.sz_res, 1), np.int64)

    def call(self, plan: tuple) -> None:
        """One call of the compiled function on the buffers of ``plan``."""
        if self._fn(plan[0], plan[1], self._iw_p, self._w_p, 0) != 0:
            raise CompiledCallError(f"{self.name}: the compiled function returned an error")

    def time_calls(self, plans: list[tuple], count: int) -> np.ndarray:
        """Per-call times (ns) of ``count`` calls in C, cycling over ``plans``' inputs; every
        call writes the outputs of ``plans[0]``."""
        sets = (_PTR * (self.sz_arg * len(plans)))()
        for k, p in enumerate(plans):
            for i in range(self.sz_arg):
                sets[k * self.sz_arg + i] = p[0][i]
        ns = np.empty(count)
        rc = self.lib.stc_time_calls(
            sets,
            ctypes.c_longlong(len(plans)),
            ctypes.c_longlong(self.sz_arg),
            plans[0][1],
            self._iw_p,
            self._w_p,
            ctypes.c_longlong(count),
            ns.ctypes.data_as(_PTR),
        )
        if rc != 0:
            raise CompiledCallError(f"{self.name}: the compiled function returned an error")
        return ns
