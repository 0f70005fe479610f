"""Sliding-mode rows: what a sliding-mode constraint contributes to a hierarchy level.

- Equality SMC (000 Theorem 1, eq. (10), (27)): ``L_g phi u = -W sign(phi) u+`` drives
  ``phi -> 0`` and keeps it there within the chattering band of eq. (12); as a task,
  ``A = L_g phi``, ``b = -g o sign(phi)`` with the per-row gain ``g = Wbar u+``.
- Inequality SMC (002 eq. (9), (17)-(18)): for ``phi <= 0`` the same row is present only while
  the constraint is violated, ``pos(phi)``; it is a switching row of the hierarchy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from stc.hierarchy import Task


def pos(phi: ArrayLike) -> np.ndarray:
    """002 eq. (9): 1 where ``phi > 0`` (violated), else 0."""
    return (np.asarray(phi, dtype=float) > 0.0).astype(float)


def equality_smc_task(Lg_phi: np.ndarray, phi: np.ndarray, gain: np.ndarray, name: str) -> Task:
    """000 eq. (10), (27): ``Lg_phi qdd = -g o sign(phi)``."""
    return Task(Lg_phi, -np.asarray(gain) * np.sign(phi), name)  # 000 eq. (27)


def inequality_smc_task(Lg_phi: np.ndarray, phi: ArrayLike, u_plus, name: str) -> Task:
    """002 eq. (9), (17): rows ``Lg_phi qdd = -u+`` switched on while ``phi > 0``.

    The activation ``pos(phi)`` is carried by the task, so an inactive row is a zero row for the
    equality resolvers and is dropped by the QP-native variant, which reads the active rows as
    ``Lg_phi qdd <= -u+``.
    """
    m = Lg_phi.shape[0]
    b = -np.broadcast_to(np.asarray(u_plus, dtype=float), (m,)).copy()
    return Task(Lg_phi, b, name, switching=pos(phi))  # 002 eq. (9), (17)
