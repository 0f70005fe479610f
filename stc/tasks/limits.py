"""Joint position and speed limits as sliding-mode switching rows, in acceleration or velocity
form.

A limit ``sigma(q, qd) <= 0`` becomes the modified constraint ``phi = sigma + K sigma_dot`` of
003 eq. (25) (002 eq. (10) is the same form), which the switching row drives back while it is
violated: ``L_g phi qdd = -u+`` with activation ``pos(phi)`` (002 eq. (9), (17); stc.smc).

- :class:`JointLimitTask`: ``sigma_u = q - (q_max - margin)``, ``sigma_l = (q_min + margin) - q``
  per joint (003 eq. (38) without its normalisation), so ``phi_u = sigma_u + K qd`` and
  ``L_g phi_u = K e_i``; ``phi_l = sigma_l - K qd``, ``L_g phi_l = -K e_i``. ``2 n`` rows, the
  upper ones first; a joint without a limit (``inf``) never activates its rows.
- :class:`JointSpeedLimitTask`: ``sigma = |qd_i| - s qd_max,i`` (003 eq. (12), per joint as in
  003 section 7.1.1's split form), of relative degree one in ``qdd``: ``phi = sigma`` (``K = 0``
  in eq. (25)) and ``L_g phi = sign(qd_i) e_i``. ``n`` rows.

In velocity form (:mod:`stc.tasks.velocity`) :class:`JointLimitTask` poses ``phi <= 0`` on the
commanded ``qd`` (003 eq. (25)): ``K qd_i <= -sigma_u``, ``-K qd_i <= -sigma_l``; and
:class:`JointSpeedLimitTask`, whose ``|qd_i| - qd_max,i`` is not affine in ``qd``, its two sides:
``qd_i <= qd_max,i`` and ``-qd_i <= qd_max,i`` (``2 n`` rows, ``phi = [qd - lim; -qd - lim]``).
"""

from __future__ import annotations

import numpy as np

from stc.errors import ShapeError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.smc import inequality_smc_task
from stc.tasks.base import (
    TaskBase,
    check_activation,
    check_form,
    gain_vector,
    positive_number,
    required_gain,
)
from stc.tasks.velocity import velocity_constraint_task


def _per_joint(field: str, v: np.ndarray, n: int) -> np.ndarray:
    if v.ndim == 1 and v.shape != (n,):
        raise ShapeError(field, f"() or ({n},)", v.shape)
    return np.broadcast_to(v, (n,))


class JointLimitTask(TaskBase):
    """Joint position limits shrunk by ``margin``, as switching rows (module docstring).

    Args:
        margin: rad (or m), scalar or per joint, ``>= 0``: the rows act from ``q_max - margin``.
        gain: ``u+`` of the rows, rad/s^2 times ``K`` (``K qdd_i = -u+`` while active);
            ``None`` in velocity form.
        K: s, ``> 0``: the approach horizon of 003 eq. (25), the allowed speed towards a limit
            being ``-sigma / K``.
        name: defaults to ``"joint_limits"``.
        form: ``"acceleration"`` or ``"velocity"`` (``K qd_i <= -sigma_u``, 003 eq. (25)).
        activation: velocity form: ``"violated"`` (default) or ``"always"``
            (:mod:`stc.tasks.velocity`).
    """

    order = 1

    def __init__(
        self,
        margin,
        gain=None,
        K: float = 0.5,
        name: str = "joint_limits",
        form: str = "acceleration",
        activation: str | None = None,
    ):
        super().__init__(name)
        self.form = check_form(name, form)
        self.order = 1 if form == "acceleration" else 0
        self.activation = check_activation(name, form, activation)
        self.margin = gain_vector(f"task {name!r}.margin", margin)
        self.gain = required_gain(name, "gain", form, gain)
        self.K = positive_number(f"task {name!r}.K", K)
        self.phi: np.ndarray | None = None  # last value, for a log

    def sigma(self, robot: Robot, m: Measurement) -> np.ndarray:
        """``sigma = [sigma_u; sigma_l]``, ``-inf`` without a limit."""
        margin = _per_joint(f"task {self.name!r}.margin", self.margin, robot.n)
        with np.errstate(invalid="ignore"):
            sigma = np.concatenate([m.q - (robot.upper - margin), (robot.lower + margin) - m.q])
        return np.where(np.isfinite(sigma), sigma, -np.inf)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """``phi = [phi_u; phi_l]`` (003 eq. (25) on the limits); ``-inf`` without a limit."""
        margin = _per_joint(f"task {self.name!r}.margin", self.margin, robot.n)
        with np.errstate(invalid="ignore"):
            phi_u = m.q - (robot.upper - margin) + self.K * m.qd  # 003 eq. (25)
            phi_l = (robot.lower + margin) - m.q - self.K * m.qd
        phi = np.concatenate([phi_u, phi_l])
        return np.where(np.isfinite(phi), phi, -np.inf)

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self.phi = self.output(robot, m)
        eye = self.K * np.eye(robot.n)
        A = np.vstack([eye, -eye])  # L_g phi = d phi / d qd
        if self.form == "velocity":  # phi <= 0 on the commanded qd (003 eq. (25))
            return velocity_constraint_task(
                A, self.sigma(robot, m), self.phi, self.activation, self.name
            )
        return inequality_smc_task(A, self.phi, self.gain, self.name)  # 002 eq. (17)

    def _fields(self) -> str:
        form = f", form={self.form!r}" if self.form != "acceleration" else ""
        return f"margin={self.margin.tolist()}, gain={self.gain}, K={self.K}{form}"


class JointSpeedLimitTask(TaskBase):
    """Joint speed limits ``|qd_i| <= scale qd_max,i`` as switching rows (module docstring).

    Args:
        gain: ``u+``, rad/s^2: ``sign(qd_i) qdd_i = -u+`` while a joint is too fast; ``None``
            in velocity form.
        scale: fraction of the robot's velocity limits, ``> 0``.
        limit: rad/s per joint, instead of ``scale * robot.velocity``.
        name: defaults to ``"joint_speed_limits"``.
        form: ``"acceleration"`` or ``"velocity"`` (``+-qd_i <= qd_max,i``, module docstring).
        activation: velocity form: ``"violated"`` (default) or ``"always"``.
    """

    order = 1

    def __init__(
        self,
        gain=None,
        scale: float = 1.0,
        limit=None,
        name: str = "joint_speed_limits",
        form: str = "acceleration",
        activation: str | None = None,
    ):
        super().__init__(name)
        self.form = check_form(name, form)
        self.order = 1 if form == "acceleration" else 0
        self.activation = check_activation(name, form, activation)
        self.gain = required_gain(name, "gain", form, gain)
        self.scale = positive_number(f"task {name!r}.scale", scale)
        self.limit = (
            None if limit is None else gain_vector(f"task {name!r}.limit", limit, positive=True)
        )
        self.phi: np.ndarray | None = None

    def _limit(self, robot: Robot) -> np.ndarray:
        if self.limit is None:
            return self.scale * robot.velocity
        return _per_joint(f"task {self.name!r}.limit", self.limit, robot.n)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """``phi_i = |qd_i| - qd_max,i`` (003 eq. (12) per joint); in velocity form its two
        sides ``[qd - qd_max; -qd - qd_max]``."""
        lim = self._limit(robot)
        if self.form == "velocity":
            return np.concatenate([m.qd - lim, -m.qd - lim])
        return np.abs(m.qd) - lim  # 003 eq. (12)

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self.phi = self.output(robot, m)
        if self.form == "velocity":  # +-qd_i <= qd_max,i on the command (003 eq. (12))
            eye = np.eye(robot.n)
            lim = self._limit(robot)
            sigma = -np.concatenate([lim, lim])  # phi = A qd - b with b = [lim; lim]
            return velocity_constraint_task(
                np.vstack([eye, -eye]), sigma, self.phi, self.activation, self.name
            )
        A = np.diag(np.sign(m.qd))  # L_g phi = d|qd_i|/dqd_i
        return inequality_smc_task(A, self.phi, self.gain, self.name)  # 002 eq. (17)

    def _fields(self) -> str:
        lim = "robot" if self.limit is None else self.limit.tolist()
        form = f", form={self.form!r}" if self.form != "acceleration" else ""
        return f"gain={self.gain}, scale={self.scale}, limit={lim}{form}"
