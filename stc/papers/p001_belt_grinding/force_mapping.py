"""001 section 2: the grinding normal force from a one-dimensional sensor (eq. 1-6).

The sensor reads the contact force along one axis at the angle ``theta`` to the grinding
normal, turned away from the belt direction (001 Fig. 2):

.. math::
    F_x = F_n \\cos\\theta - F_t \\sin\\theta \\quad (1), \\qquad F_n = \\eta F_t \\quad (4)
    \\;\\Rightarrow\\; F_n = \\frac{F_x}{\\cos\\theta - \\sin\\theta / \\eta} \\quad (5), (6)

Eq. (5) is printed as ``F_x = (cos theta - sin theta) / eta F_n``; eq. (1)-(2) with (4) give
``cos theta - sin theta / eta``, which is eq. (6) for ``eta = 2.5`` (the ``0.4``), so (5) is read
that way.

``theta`` cannot be taken from the robot pose during grinding (001: pose and force are not
sampled together), so it is estimated beforehand by a probing pass that follows the surface
under force control (eq. 3, after 001's ref. [27]): per cycle the robot moves ``V_x dt`` along
the sensor's tangent axis and the force loop moves it ``dy`` along the sensor axis, so the
traced surface is inclined by ``atan(dy / (V_x dt))`` in the sensor frame, and that inclination
is the angle between the sensor axis and the surface normal. Eq. (3) is printed as
``atan(V_x dt / dy)``, the complement (the angle between the trace and the sensor axis); we
take the inclination so that ``theta = 0`` is a sensor along the normal, the ``theta`` of (1).
"""

from __future__ import annotations

import math

import numpy as np

from stc.errors import ConfigError

ETA = 2.5  # 001 section 2: F_n / F_t measured on Q235 at 20 +- 5 N (Fig. 6)


def normal_force(f_x: float, theta: float, eta: float = ETA) -> float:
    """001 eq. (6): the grinding normal force from the 1-D reading ``f_x`` (N)."""
    den = math.cos(theta) - math.sin(theta) / eta  # 001 eq. (5), read as above
    if not den > 0:
        raise ConfigError("controller.theta", f"cos - sin/eta must be > 0, got theta = {theta!r}")
    return f_x / den


def sensor_reading(f_n: float, f_t: float, theta: float) -> float:
    """001 eq. (1): what the 1-D sensor reads for normal and tangential forces (N)."""
    return f_n * math.cos(theta) - f_t * math.sin(theta)


def sensor_frame_trace(points: np.ndarray, axis: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Probe positions (``(k, 3)``, world) in the sensor frame: ``(x_s, y_s)`` per sample.

    ``axis`` is the sensor axis, ``tangent`` the sensor's x axis (perpendicular to it in the
    plane of the feed and the normal), both in the world at the probe's constant orientation.
    """
    p = np.asarray(points, dtype=float)
    return np.column_stack([p @ np.asarray(tangent), p @ np.asarray(axis)])


def estimate_theta(trace: np.ndarray, cycle: int) -> tuple[float, np.ndarray]:
    """001 eq. (3) over a probe trace in the sensor frame, one estimate per cycle.

    Args:
        trace: ``(k, 2)`` probe positions ``(x_s, y_s)``, one per sample.
        cycle: samples per cycle (``Delta t`` of eq. 3 over the sampling time).

    Returns:
        ``(theta_hat, per_cycle)``: the mean of the per-cycle estimates (001 compares the mean,
        "the average error of the angle is less than 5 deg") and the estimates themselves.
    """
    trace = np.asarray(trace, dtype=float)
    if trace.ndim != 2 or trace.shape[1] != 2 or len(trace) <= cycle or cycle < 1:
        raise ConfigError("probe", f"needs more than {cycle} trace samples, got {trace.shape}")
    d = trace[cycle::cycle] - trace[:-cycle:cycle]
    moving = np.abs(d[:, 0]) > 1e-9  # cycles with a feed (V_x dt) only
    if not moving.any():
        raise ConfigError("probe", "the probe did not move along the sensor's x axis")
    # eq. (3): the sensor axis turned away from the feed reads the trace rising against it
    per_cycle = np.arctan(-d[moving, 1] / d[moving, 0])
    return float(np.mean(per_cycle)), per_cycle
