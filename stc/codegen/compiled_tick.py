"""``CompiledTick000``: the 000 controller's tick as compiled C, with the Python tick as fallback.

It wraps a ``SurfaceTreatment`` (its parameters, robot, ``Ts`` and pinv resolver) and has the
controller's contract: ``reset(measurement)``, ``step(measurement) -> Command``, ``info``. Each
step runs the compiled graph of :mod:`stc.codegen.tick_000`; when its certificate ``valid`` is 0
(the pinv would not take ranks ``(3, 3, n - 6)``: a singular or badly conditioned posture, a
non-finite answer) the compiled outputs are discarded, the state is handed to the wrapped
controller and its own ``step`` answers (with its own ``RunAborted`` at a rank loss, 000 section
4.4), then the state is read back. A compiled answer is therefore either the pinv's answer (to
rounding) or not given at all.

The hot path copies the measurement into buffers bound once to the C call, calls it, and builds
the ``Command`` (one array copy). The state is double-buffered: the C function reads one buffer
and writes the other, and the two swap roles only when the tick is valid, so an invalid tick
leaves the state untouched. ``info`` is built when read, from the outputs of the last step.
"""

from __future__ import annotations

import math
import time

import numpy as np

from stc.codegen.compile import CompiledFunction, compile_library, generate_source
from stc.codegen.layout import state_from_controller, state_to_controller
from stc.codegen.tick_000 import IN_NAMES, OUT_NAMES, build_tick_000
from stc.errors import ConfigError, StateError
from stc.gains import chattering_band
from stc.measurement import Command, Measurement


def _pinv_rtol(resolver) -> float:
    """The rtol of the wrapped controller's resolver, which must be the undamped pinv."""
    resolver = getattr(resolver, "inner", resolver)  # a RecordingResolver of `stc run`
    if getattr(resolver, "name", None) != "pinv":
        raise ConfigError(
            "resolver.method",
            f"the compiled 000 tick reproduces the pinv resolver, got {resolver!r}",
        )
    if getattr(resolver, "damping", 0.0) != 0.0:
        raise ConfigError(
            "resolver.damping", f"the compiled 000 tick is undamped, got {resolver.damping!r}"
        )
    return float(resolver.rtol)


class CompiledTick000:
    """The compiled tick of a ``SurfaceTreatment`` controller (module docstring).

    Args:
        controller: the ``SurfaceTreatment`` to reproduce; it runs the fallback ticks.
        cache_dir: where compiled libraries are kept (default ``~/.cache/stc/codegen``).

    Raises:
        ConfigError: a gain law other than ``m5``/``fsg``, or a resolver other than the
            undamped pinv.
        CompileError: no C compiler, or it failed.
    """

    name = "surface_treatment"

    def __init__(self, controller, cache_dir=None):
        self.controller = c = controller
        self.Ts = float(c.Ts)
        graph = build_tick_000(c.robot, c.p, self.Ts, _pinv_rtol(c.resolver))
        self.layout, self.rtol = graph.layout, graph.rtol
        self.library = compile_library(
            generate_source(graph.function), graph.function.name(), cache_dir
        )
        fn = graph.function
        self.compiled = CompiledFunction(self.library, fn)
        # every buffer is allocated here, once; the C call reads and writes them in place
        ins = {k: np.zeros(fn.nnz_in(i)) for i, k in enumerate(IN_NAMES)}
        outs = {k: np.zeros(fn.nnz_out(i)) for i, k in enumerate(OUT_NAMES)}
        self._state = (ins["state"], outs["state_next"])
        self._t, self._q, self._qd, self._wrench, self._ref = (
            ins[k] for k in ("t", "q", "qd", "wrench", "ref")
        )
        self._cmd, self._qdd, self._phi, self._gain, self._valid, self._info = (
            outs[k] for k in ("cmd", "qdd", "phi", "gain", "valid", "info")
        )

        def plan(k: int) -> tuple:  # phase k: read state k, write state 1 - k
            ins["state"], outs["state_next"] = self._state[k], self._state[1 - k]
            return self.compiled.plan([ins[n] for n in IN_NAMES], [outs[n] for n in OUT_NAMES])

        self._plans = [plan(0), plan(1)]
        self._phase = 0  # self._state[self._phase] is the current state
        self._compiled = self._ready = False
        self._solve_us = 0.0
        self.last_valid = False  # the certificate of the last compiled call
        self.ticks = self.fallbacks = 0  # steps since reset, and those the Python tick answered

    @property
    def state(self) -> np.ndarray:
        """The current flat state (a view; see :mod:`stc.codegen.layout`)."""
        return self._state[self._phase]

    @property
    def reference_params(self) -> np.ndarray:
        """The ``ref`` input set by ``reset``: ``[t0, start(6), center(2), a0]`` (a view)."""
        return self._ref

    def reset(self, m: Measurement) -> None:
        c = self.controller
        c.reset(m)
        center = c.start[:2] + np.asarray(c.p.center_offset)
        a0 = math.atan2(*(c.start[:2] - center)[::-1])  # as SurfaceTreatment.reference
        self._ref[:] = [c.t0, *c.start, *center, a0]
        state_from_controller(self.layout, c, self.state)
        self._compiled, self._ready = False, True
        self.ticks = self.fallbacks = 0

    def step(self, m: Measurement) -> Command:
        if not self._ready:
            raise StateError("CompiledTick000.step before reset: the state is not initialised")
        self.ticks += 1
        if m.wrench is None or m.q.shape != self._q.shape:  # the controller's own errors
            return self._python_step(m)
        self._t[0] = m.t
        np.copyto(self._q, m.q)
        np.copyto(self._qd, m.qd)
        np.copyto(self._wrench, m.wrench)
        t0 = time.perf_counter_ns()
        self.compiled.call(self._plans[self._phase])
        self._solve_us = (time.perf_counter_ns() - t0) * 1e-3
        self.last_valid = self._valid[0] == 1.0
        if not self.last_valid:
            return self._python_step(m)
        self._phase ^= 1  # the new state becomes the current one
        self._compiled = True
        return Command("velocity", self._cmd.copy())

    def _python_step(self, m: Measurement) -> Command:
        """The wrapped controller's tick on the current state, which is then read back (also
        after an exception, so that the two never drift apart)."""
        c = self.controller
        self.fallbacks += 1
        self._compiled = False
        state_to_controller(self.layout, self.state, c)
        try:
            return c.step(m)
        finally:
            state_from_controller(self.layout, c, self.state)

    @property
    def info(self) -> dict:
        """The figures of the last step, with the controller's keys (``solve_us``: the whole
        compiled tick) plus ``compiled``, False where the Python tick answered."""
        if not self._compiled:
            return {**self.controller.info, "compiled": False}
        i, n = self._info, self.layout.n
        return {
            "status": "solved",
            "solve_us": self._solve_us,
            "residuals": i[15:18].copy(),
            "ranks": [3, 3, n - 6],
            "failed_level": -1,
            "phi": self._phi.copy(),
            "sigma": i[0:3].copy(),
            "gain": self._gain.copy(),
            "band": chattering_band(self._gain, self.Ts),  # 000 eq. (12)
            "pose": i[3:9].copy(),
            "pose_ref": i[9:15].copy(),
            "compiled": True,
        }

    def metrics(self, records: list[dict]) -> dict:
        """The wrapped controller's metrics (000's figures from a tick log)."""
        return self.controller.metrics(records)

    def __repr__(self) -> str:
        return f"CompiledTick000({self.library.name}, rtol={self.rtol})"
