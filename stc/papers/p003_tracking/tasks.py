"""003's own rows as velocity-form tasks of :mod:`stc.tasks`, for a :class:`stc.tasks.Stack`.

- :class:`NullSpaceTask`: the second level of eq. (5), ``B^T qd = b``: the RRS's performance
  vector ``b`` (eq. (26)) in the coordinates of the null-space basis ``B`` of ``J``. The pseudo-
  inverse of the two levels is ``qd = J^+ pd_d + B b`` (eq. (5)), since ``B`` is orthonormal
  and spans the null space of the first level.
- :class:`RedundancyBarrierTask`: the RR constraints of eq. (36)-(39) as the velocity-form
  barrier rows ``K_RR grad^T qd <= -sigma_RR`` (``phi_RR <= 0`` of eq. (25) on the commanded
  velocity), for the QP-native variant and, posed for the next sample as inequality rows
  (``switching="discrete"``, :func:`stc.tasks.velocity.next_sample_velocity_task`:
  ``(K_RR + Ts) grad^T qd <= -sigma_RR``), for ``controller.switching = "discrete"``; their
  values and gradients are 003's
  (:func:`stc.papers.p003_tracking.constraints.tick_kinematics`, once per robot period).

Both are set by the controller before each solve (``set``) and computed by the stack; their
rows are over the driven joints already (one column each, ``B`` and the gradients being over
them), which a stack with those ``joints`` takes as they are.
"""

from __future__ import annotations

import numpy as np

from stc.errors import ShapeError, StateError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks.base import TaskBase, check_switching
from stc.tasks.velocity import next_sample_velocity_task, velocity_constraint_task


class NullSpaceTask(TaskBase):
    """003 eq. (5), second level: ``B^T qd = b`` (module docstring); order 0, velocity form."""

    form = "velocity"
    order = 0

    def __init__(self, name: str = "null_space", shape: tuple[int, int] | None = None):
        """``shape``: the basis' ``(n_driven, n - m)``, if known ahead (the compiled rows need
        it, :mod:`stc.papers.p003_tracking.compiled_rows`); ``set`` then checks it."""
        super().__init__(name)
        self.shape = None if shape is None else (int(shape[0]), int(shape[1]))
        self.B: np.ndarray | None = None
        self.b: np.ndarray | None = None

    def set(self, B: np.ndarray, b: np.ndarray) -> None:
        """The basis ``(n_driven, n - m)`` and the performance vector ``(n - m,)``."""
        if self.shape is not None and (B.shape != self.shape or b.shape != self.shape[1:]):
            raise ShapeError(f"task {self.name!r} B, b", f"{self.shape}, {self.shape[1:]}",
                             B.shape + b.shape)  # fmt: skip
        self.B, self.b = B, b

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        if self.B is None or self.b is None:
            raise StateError(f"task {self.name!r}: no basis; call set(B, b) first")
        return self.B, self.b

    def compute(self, robot: Robot, m: Measurement) -> Task:
        B, b = self._basis()
        return Task(B.T, b, self.name)  # 003 eq. (5)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """``B^T qd``, the null-space coordinates of the driven joints' velocity."""
        B, _ = self._basis()
        return B.T @ m.qd[: B.shape[0]]

    def reset(self) -> None:
        self.B = self.b = None


class RedundancyBarrierTask(TaskBase):
    """003 eq. (25) on the commanded ``qd``: ``K_RR grad^T qd <= -sigma_RR``, every row always
    posed (a barrier row; module docstring), or with ``switching="discrete"`` the same one
    sample ``Ts`` ahead as inequality rows. Order 0, velocity form."""

    form = "velocity"
    order = 0

    def __init__(self, K: np.ndarray, name: str = "rr", switching: str = "paper", Ts=None):
        super().__init__(name)
        self.switching, _, self.Ts = check_switching(name, switching, 0.0, Ts)
        self.K = np.asarray(K, dtype=float)
        self.sigma: np.ndarray | None = None
        self.grad: np.ndarray | None = None

    def set(self, sigma: np.ndarray, grad: np.ndarray) -> None:
        """003's ``sigma_RR`` and their gradients ``(rows, n_driven)`` at this ``q``."""
        self.sigma, self.grad = sigma, grad

    def _rows(self) -> tuple[np.ndarray, np.ndarray]:
        if self.sigma is None or self.grad is None:
            raise StateError(f"task {self.name!r}: no constraints; call set(sigma, grad) first")
        return self.sigma, self.grad

    def compute(self, robot: Robot, m: Measurement) -> Task:
        sigma, grad = self._rows()
        G = self.K[:, None] * grad  # phi_RR <= 0 (003 eq. (25))
        if self.switching == "discrete":
            assert self.Ts is not None  # check_switching
            return next_sample_velocity_task(G, grad, sigma, self.Ts, 0.0, self.name)
        phi = sigma + G @ m.qd[: grad.shape[1]]
        return velocity_constraint_task(G, sigma, phi, "always", self.name)

    def output(self, robot: Robot, m: Measurement, at=None) -> np.ndarray:
        """``phi_RR = sigma_RR + K_RR grad^T qd`` (003 eq. (25)); discrete: the next sample's,
        ``K_RR + Ts`` in place of ``K_RR``."""
        sigma, grad = self._rows()
        K = self.K + (self.Ts if self.switching == "discrete" and self.Ts else 0.0)
        return sigma + K * (grad @ m.qd[: grad.shape[1]])

    def reset(self) -> None:
        self.sigma = self.grad = None
