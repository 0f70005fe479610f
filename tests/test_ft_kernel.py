"""The "c" engine's compiled F/T tare and filter (sim.ft_kernel): its tare against the python
engine's ``Plant._raw_wrench`` (read from MjData's frames, not from sensors), and its filter
against the sequential first-order filter over the tick's substeps."""

import math

import numpy as np

from sim.ft_kernel import filtered_wrench
from sim.plant import Plant, PlantConfig
from sim.plant_engine import filter_weights
from sim.scenes import make_scene
from stc.measurement import Command


def _raw_rows(buf, adr, mass, gravity):
    """Each substep's tared wrench from the sensor rows, plainly (the kernel's arithmetic)."""
    f_adr, t_adr, ax, com = adr
    out = []
    for row in buf:
        R_T = row[ax : ax + 9].reshape(3, 3)  # rows: the site's axes in world coordinates
        f_weight = -mass * (R_T @ gravity)
        tau_weight = np.cross(row[com : com + 3], f_weight)
        out.append(-np.concatenate([row[f_adr : f_adr + 3] - f_weight,
                                    row[t_adr : t_adr + 3] - tau_weight]))  # fmt: skip
    return out


def test_tare_and_filter_match_the_python_engine_arithmetic():
    plant = Plant(make_scene("polishing", {}), PlantConfig(servo="velocity", engine="c"))
    runner, m = plant._runner, plant.model
    mass, gravity = m.body_subtreemass[plant._tool_body], m.opt.gravity
    alpha = 1.0 - math.exp(-2.0 * math.pi * plant.config.ft_filter_hz * plant.config.timestep)
    largest = 0.0
    for k in range(40):  # the tool comes down on the sheet: the wrench changes within a tick
        plant.apply(Command("velocity", np.full(plant.n, 0.2 * math.sin(0.4 * k))))
        w = plant._wrench.copy()
        plant.step()
        rows = _raw_rows(runner.sensordata, runner._adr, mass, gravity)
        # the sensors' tare is the python engine's, at the tick's last state
        np.testing.assert_allclose(rows[-1], plant._raw_wrench(), rtol=1e-12, atol=1e-12)
        for raw in rows:  # the python engine's filter, one substep at a time
            w = w + alpha * (raw - w)
        np.testing.assert_allclose(plant._wrench, w, rtol=1e-12, atol=1e-12)
        out = np.empty(6)  # the filter off: the last substep's wrench alone
        keep, weights = filter_weights(plant.substeps, 1.0)
        filtered_wrench(runner.sensordata, runner._adr, mass, gravity, w, keep, weights, out)
        np.testing.assert_allclose(out, rows[-1], rtol=1e-12, atol=1e-12)
        largest = max(largest, float(np.abs(rows[-1]).max()))
    assert largest > 1.0  # N: a contact wrench, not rounding noise, was compared
