"""What crosses between the plant and a controller, once per control period.

Both types validate on construction, so that a NaN from a sensor or a controller is stopped at
the boundary with a :class:`stc.errors.NonFiniteError` naming the field and the index, before it
reaches MuJoCo (which would silently zero every control on a non-finite ``ctrl``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stc.errors import InputValueError, NonFiniteError
from stc.validate import as_finite


@dataclass(frozen=True)
class Measurement:
    """A sample of the robot and its sensors.

    Attributes:
        t: time of the sample, s.
        q: joint positions, rad.
        qd: joint velocities, rad/s.
        wrench: filtered contact wrench ``[F; tau]`` in the tool frame, N and N m (tool weight
            tared), or ``None`` without an F/T sensor.
        extras: scene-specific readings (vision distance ``d`` and normal ``n``, workpiece pose,
            a 1-D force, true values for metrics), each a float array.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    wrench: np.ndarray | None = None
    extras: dict = field(default_factory=dict)

    def __post_init__(self):
        if not np.isfinite(self.t):
            raise NonFiniteError("measurement.t", (), float(self.t))
        q = as_finite("measurement.q", self.q, ndim=1)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "qd", as_finite("measurement.qd", self.qd, shape=q.shape))
        if self.wrench is not None:
            object.__setattr__(
                self, "wrench", as_finite("measurement.wrench", self.wrench, shape=(6,))
            )
        if not _finite_float_arrays(self.extras):  # the slow path names the field
            for k, v in self.extras.items():
                self.extras[k] = as_finite(f"measurement.extras[{k!r}]", v)


def _finite_float_arrays(extras: dict) -> bool:
    """True when every extra is a float64 ndarray and all of their entries are finite: one
    concatenation and one sum for a scene's dozen small arrays (~3 us against ~25 us for a check
    per field; NaN and Inf propagate through the sum, see stc.validate.is_finite_float_array)."""
    if not extras:
        return True
    values = list(extras.values())
    for v in values:
        if type(v) is not np.ndarray or v.dtype != np.float64:
            return False
    total = np.concatenate([v.ravel() for v in values]).sum()
    return bool(total - total == 0.0)


MODES = ("velocity", "position")


@dataclass(frozen=True)
class Command:
    """A joint command for the robot's own servo, held for one control period.

    Attributes:
        mode: ``"velocity"`` (``value`` is ``qd_cmd``) or ``"position"`` (``value`` is
            ``q_cmd``; ``qd_ff`` the velocity feed-forward that goes with it).
        value: the commanded joint velocities (rad/s) or positions (rad).
        qd_ff: velocity feed-forward for a position command, rad/s (zeros if ``None``).
    """

    mode: str
    value: np.ndarray
    qd_ff: np.ndarray | None = None

    def __post_init__(self):
        if self.mode not in MODES:
            raise InputValueError(f"command.mode: must be one of {MODES}, got {self.mode!r}")
        v = as_finite("command.value", self.value, ndim=1)
        object.__setattr__(self, "value", v)
        if self.qd_ff is not None:
            object.__setattr__(self, "qd_ff", as_finite("command.qd_ff", self.qd_ff, shape=v.shape))
