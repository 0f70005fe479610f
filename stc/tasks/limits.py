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

``switching="discrete"`` (docs/discrete-switching.md) poses ``phi <= -margin`` for the next
sample as inequality rows present at every tick:

- acceleration form (:func:`stc.smc.next_sample_task`, ``phi + Ts (L_f phi + L_g phi qdd)``):
  :class:`JointLimitTask`, ``d phi_u / dt = qd + K qdd`` (003 eq. (25) differentiated), so
  ``L_f phi_u = qd_i``, ``L_f phi_l = -qd_i``; :class:`JointSpeedLimitTask` its two sides
  ``phi = [qd - lim; -qd - lim]`` (``|qd_i|`` is not smooth at 0, and ``qd`` may cross 0 in a
  tick), ``L_f phi = 0``, ``L_g phi = [I; -I]``: ``|qd_i + Ts qdd_i| <= lim_i - margin``
  exactly, ``2 n`` rows;
- velocity form (:func:`stc.tasks.velocity.next_sample_velocity_task`, the command ``qd`` held
  over the tick): :class:`JointLimitTask` ``(K + Ts) qd_i <= -sigma_u - margin`` (and the lower
  side), :class:`JointSpeedLimitTask` ``+-qd_i <= lim_i - margin`` (no ``q`` in ``sigma``).
"""

from __future__ import annotations

import numpy as np

from stc.errors import ShapeError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.smc import inequality_smc_task, next_sample_task
from stc.tasks.base import (
    TaskBase,
    check_activation,
    check_form,
    check_switching,
    gain_vector,
    positive_number,
    required_gain,
)
from stc.tasks.structure import Structural
from stc.tasks.velocity import next_sample_velocity_task, velocity_constraint_task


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
        switching: ``"paper"`` or ``"discrete"`` (module docstring), either form.
        switching_margin: rad, ``>= 0``, discrete only: ``phi_next <= -switching_margin``.
        Ts: s, the sample period, discrete only.
    """

    order = 1
    activation = Structural()  # what a compiled graph bakes in (stc.tasks.structure)
    switching = Structural()

    def __init__(
        self,
        margin,
        gain=None,
        K: float = 0.5,
        name: str = "joint_limits",
        form: str = "acceleration",
        activation: str | None = None,
        switching: str = "paper",
        switching_margin: float = 0.0,
        Ts: float | None = None,
    ):
        super().__init__(name)
        self.form = check_form(name, form)
        self.order = 1 if form == "acceleration" else 0
        self.switching, self.switching_margin, self.Ts = check_switching(
            name, switching, switching_margin, Ts
        )
        self.activation = check_activation(name, form, activation, self.switching)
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
        """``phi = [phi_u; phi_l]`` (003 eq. (25) on the limits); ``-inf`` without a limit.
        Velocity form, discrete: the next sample's, ``sigma + (K + Ts) [qd; -qd]``."""
        margin = _per_joint(f"task {self.name!r}.margin", self.margin, robot.n)
        K = self.K
        if self.switching == "discrete" and self.form == "velocity":
            assert self.Ts is not None
            K = self.K + self.Ts  # q_next = q + Ts qd (stc.tasks.velocity)
        with np.errstate(invalid="ignore"):
            phi_u = m.q - (robot.upper - margin) + K * m.qd  # 003 eq. (25)
            phi_l = (robot.lower + margin) - m.q - K * m.qd
        phi = np.concatenate([phi_u, phi_l])
        return np.where(np.isfinite(phi), phi, -np.inf)

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``L_f phi = [qd; -qd]`` of the acceleration form's discrete rows, else ``None``."""
        if self.switching != "discrete" or self.form != "acceleration":
            return None
        return self._Lf_phi(m)

    @staticmethod
    def _Lf_phi(m: Measurement) -> np.ndarray:
        return np.concatenate([m.qd, -m.qd])  # 003 eq. (25) differentiated

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self.phi = self.output(robot, m)
        eye = self.K * np.eye(robot.n)
        A = np.vstack([eye, -eye])  # L_g phi = d phi / d qd
        if self.switching == "discrete":
            assert self.Ts is not None  # check_switching
            if self.form == "velocity":
                grad_q = np.vstack([np.eye(robot.n), -np.eye(robot.n)])  # d sigma / d q
                return next_sample_velocity_task(
                    A, grad_q, self.sigma(robot, m), self.Ts, self.switching_margin, self.name
                )
            return next_sample_task(
                A, self.phi, self._Lf_phi(m), self.Ts, self.switching_margin, self.name
            )  # phi one tick ahead (module docstring)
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
        switching: ``"paper"`` or ``"discrete"`` (module docstring; ``2 n`` rows in both
            forms).
        switching_margin: rad/s, ``>= 0``, discrete only.
        Ts: s, the sample period, discrete only.
    """

    order = 1
    activation = Structural()  # what a compiled graph bakes in (stc.tasks.structure)
    switching = Structural()

    def __init__(
        self,
        gain=None,
        scale: float = 1.0,
        limit=None,
        name: str = "joint_speed_limits",
        form: str = "acceleration",
        activation: str | None = None,
        switching: str = "paper",
        switching_margin: float = 0.0,
        Ts: float | None = None,
    ):
        super().__init__(name)
        self.form = check_form(name, form)
        self.order = 1 if form == "acceleration" else 0
        self.switching, self.switching_margin, self.Ts = check_switching(
            name, switching, switching_margin, Ts
        )
        self.activation = check_activation(name, form, activation, self.switching)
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
        sides ``[qd - qd_max; -qd - qd_max]``, as in discrete switching (both forms)."""
        lim = self._limit(robot)
        if self.form == "velocity" or self.switching == "discrete":
            return np.concatenate([m.qd - lim, -m.qd - lim])
        return np.abs(m.qd) - lim  # 003 eq. (12)

    def drift(self, robot: Robot, m: Measurement) -> np.ndarray | None:
        """``L_f phi = 0`` of the acceleration form's discrete rows, else ``None``."""
        if self.switching != "discrete" or self.form != "acceleration":
            return None
        return self._Lf_phi(robot)

    @staticmethod
    def _Lf_phi(robot: Robot) -> np.ndarray:
        return np.zeros(2 * robot.n)  # phi = [qd - lim; -qd - lim]: no drift

    def compute(self, robot: Robot, m: Measurement) -> Task:
        self.phi = self.output(robot, m)
        if self.switching == "discrete":
            assert self.Ts is not None  # check_switching
            eye = np.eye(robot.n)
            sides = np.vstack([eye, -eye])  # L_g phi of [qd - lim; -qd - lim]
            if self.form == "velocity":  # +-qd_i <= lim_i - margin on the command
                lim = self._limit(robot)
                sigma = -np.concatenate([lim, lim])
                return next_sample_velocity_task(
                    sides, np.zeros_like(sides), sigma, self.Ts, self.switching_margin, self.name
                )
            return next_sample_task(
                sides, self.phi, self._Lf_phi(robot), self.Ts, self.switching_margin, self.name
            )  # |qd_i + Ts qdd_i| <= lim_i - margin (module docstring)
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
