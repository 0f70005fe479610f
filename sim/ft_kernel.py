"""The F/T sensor's tare and first-order filter over a tick's substeps, in one compiled call.

The "c" engine (sim.plant_engine) copies every substep's ``sensordata`` into a ``(nstep, ns)``
buffer; this kernel turns the buffer into the filtered contact wrench at the tick's end. It is
``Plant._raw_wrench`` of every row followed by the discrete filter
``w_{k+1} = w_k + alpha (raw_k - w_k)`` written in closed form, ``w_n = keep w_0 + sum_k
weight_k raw_k`` (``sim.plant_engine.filter_weights``): the same arithmetic as the vectorised
numpy pass it replaces (``SubstepRunner.raw_wrenches`` then ``weights @ raw``), without its ~15
temporary arrays (~30 us a tick on this VM against ~1 us here). Sums run over the substeps in
order, so an answer differs from numpy's (BLAS) sum only by rounding.

Per row, from the sensors ``sim.plant_engine.add_frame_sensors`` adds:

- ``R^T g`` from the F/T site's x, y, z axes in world coordinates (nine consecutive values: the
  rows of ``R^T``), ``f_weight = -mass R^T g`` (the reading of a tool at rest, no contact);
- ``tau_weight = c x f_weight`` with ``c`` the tool's COM in the site frame;
- ``raw = -[f - f_weight; tau - tau_weight]`` (the contact wrench on the tool, tool frame).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def filtered_wrench(
    buf: np.ndarray,  # (nstep, nsensordata): each substep's sensordata
    adr: np.ndarray,  # int64 (4,): force, torque, the axes' first value, tool COM
    mass: float,
    gravity: np.ndarray,  # (3,)
    w0: np.ndarray,  # (6,): the filtered wrench at the tick start
    keep: float,
    weights: np.ndarray,  # (nstep,)
    out: np.ndarray,  # (6,): the filtered wrench at the tick end
) -> None:
    f_adr, t_adr, ax_adr, com_adr = adr[0], adr[1], adr[2], adr[3]
    for j in range(6):
        out[j] = keep * w0[j]
    fw = np.empty(3)
    for k in range(buf.shape[0]):
        w = weights[k]
        if w == 0.0:  # the filter off: only the last row counts
            continue
        row = buf[k]
        for i in range(3):  # f_weight = -mass R^T g
            a = ax_adr + 3 * i
            g_i = row[a] * gravity[0] + row[a + 1] * gravity[1] + row[a + 2] * gravity[2]
            fw[i] = -mass * g_i
        cx, cy, cz = row[com_adr], row[com_adr + 1], row[com_adr + 2]
        tw0 = cy * fw[2] - cz * fw[1]  # tau_weight = c x f_weight
        tw1 = cz * fw[0] - cx * fw[2]
        tw2 = cx * fw[1] - cy * fw[0]
        out[0] += w * -(row[f_adr] - fw[0])
        out[1] += w * -(row[f_adr + 1] - fw[1])
        out[2] += w * -(row[f_adr + 2] - fw[2])
        out[3] += w * -(row[t_adr] - tw0)
        out[4] += w * -(row[t_adr + 1] - tw1)
        out[5] += w * -(row[t_adr + 2] - tw2)
