"""The flat state of one compiled 000 tick, and its exchange with a ``SurfaceTreatment``.

The compiled tick is a pure function ``(inputs, state) -> (outputs, new state)``; everything the
Python controller keeps between ticks lives in one float vector, in this order:

==============  =========  ===============================================================
field           size       the controller's attribute
==============  =========  ===============================================================
``sigma_prev``  3          ``force.d_sigma.prev`` (000 pseudo-code line 7)
``J_prev``      6 n        ``tracking.d_J.prev``, row-major (line 6)
``pref_prev``   6          ``tracking.d_ref.prev`` (line 4)
``pdref_prev``  6          ``tracking.dd_ref.prev`` (line 5)
``qd_cmd``      n          ``integrator.qd`` (line 23)
``q_cmd``       n          ``integrator.q``
``adapted``     1 or 3     ``gain.adapted`` (M5 only: Wbar per row, or the scalar u+)
``signs``       3 w        the last ``w = relax + 1`` rows of ``gain.signs`` (M5), oldest first,
                           zero-padded in front
``count``       1          ``gain.samples`` (M5): samples seen since ``reset``
``first``       1          1 while the backward differences have no previous sample
==============  =========  ===============================================================

``force`` and ``tracking`` are the controller's tasks (:mod:`stc.tasks`), which own their
derivative memory; ``gain`` is the force task's ``gain_law``.

``SwitchingGain`` keeps its signs in a ring buffer (row ``j % w`` for sample ``j``); the graph
shifts a window instead, which needs no index arithmetic. The zero padding is neutral for
eq. (17): a 0 is neither a positive nor a negative sign, and with fewer than two real samples the
newest-times-previous product is 0, which leaves the gain unchanged, as ``SwitchingGain`` does for
``samples < 2``. ``count`` is kept to rebuild the ring exactly when the Python tick takes over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stc.errors import StateError


@dataclass(frozen=True)
class TickLayout:
    """Sizes and offsets of the state vector (see the module docstring)."""

    n: int
    law: str  # "m5" or "fsg"
    per_row: bool
    window: int  # relax + 1 for M5, 0 for FSG

    @property
    def fields(self) -> tuple[tuple[str, int], ...]:
        n, m5 = self.n, self.law == "m5"
        return (
            ("sigma_prev", 3),
            ("J_prev", 6 * n),
            ("pref_prev", 6),
            ("pdref_prev", 6),
            ("qd_cmd", n),
            ("q_cmd", n),
            ("adapted", (3 if self.per_row else 1) if m5 else 0),
            ("signs", 3 * self.window if m5 else 0),
            ("count", 1 if m5 else 0),
            ("first", 1),
        )

    @property
    def size(self) -> int:
        return sum(k for _, k in self.fields)

    def slices(self) -> dict[str, slice]:
        out, o = {}, 0
        for name, k in self.fields:
            out[name] = slice(o, o + k)
            o += k
        return out


def _differences(c) -> tuple:
    """The backward differences of the controller's tasks, in the layout's order."""
    return (c.force.d_sigma, c.tracking.d_J, c.tracking.d_ref, c.tracking.dd_ref)


def state_from_controller(layout: TickLayout, c, out: np.ndarray) -> None:
    """Write the state of controller ``c`` (a ``SurfaceTreatment``) into ``out``."""
    s, n = layout.slices(), layout.n
    prevs = tuple(f.prev for f in _differences(c))
    first = prevs[0] is None
    if any((p is None) != first for p in prevs):
        raise StateError("compiled tick: the controller's backward differences are out of step")
    out[:] = 0.0
    if not first:
        out[s["sigma_prev"]] = prevs[0]
        out[s["J_prev"]] = np.asarray(prevs[1]).reshape(6 * n)
        out[s["pref_prev"]] = prevs[2]
        out[s["pdref_prev"]] = prevs[3]
    out[s["qd_cmd"]] = c.integrator.qd
    out[s["q_cmd"]] = c.integrator.q
    if layout.law == "m5":
        g, w = c.force.gain_law, layout.window
        out[s["adapted"]] = g.adapted
        k = min(g.samples, w)
        signs = out[s["signs"]].reshape(w, 3)
        for i, j in enumerate(range(g.samples - k, g.samples)):  # chronological
            signs[w - k + i] = g.signs[j % w]
        out[s["count"]] = g.samples
    out[s["first"]] = 1.0 if first else 0.0


def state_to_controller(layout: TickLayout, state: np.ndarray, c) -> None:
    """Load ``state`` into controller ``c`` (a ``SurfaceTreatment``)."""
    s, n = layout.slices(), layout.n
    if state[s["first"]][0] > 0.5:
        for f in _differences(c):
            f.prev = None
    else:
        d_sigma, d_J, d_ref, dd_ref = _differences(c)
        d_sigma.prev = state[s["sigma_prev"]].copy()
        d_J.prev = state[s["J_prev"]].reshape(6, n).copy()
        d_ref.prev = state[s["pref_prev"]].copy()
        dd_ref.prev = state[s["pdref_prev"]].copy()
    c.integrator.qd = state[s["qd_cmd"]].copy()
    c.integrator.q = state[s["q_cmd"]].copy()
    if layout.law == "m5":
        g, w = c.force.gain_law, layout.window
        g.adapted = state[s["adapted"]].copy()
        g.samples = int(state[s["count"]][0])
        k = min(g.samples, w)
        signs = state[s["signs"]].reshape(w, 3)
        g.signs = np.zeros((w, 3))
        for i, j in enumerate(range(g.samples - k, g.samples)):
            g.signs[j % w] = signs[w - k + i]
    # the last gain, only reported by the gain's state: a function of the state, as after reset
    gain = c.force.gain_law
    p = gain.p
    gain.gain = (
        gain.adapted * (p.u_plus if p.per_row else gain.W)
        if layout.law == "m5"
        else (gain.W * p.u_plus)
    )
