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


#: how a one-sided sliding-mode row is posed: ``"paper"``, 002's switched row (eq. (9), (17));
#: ``"discrete"``, the same condition held at the next sample (:func:`next_sample_task`)
SWITCHING = ("paper", "discrete")


def next_sample_task(
    Lg_phi: np.ndarray, phi: ArrayLike, Lf_phi: ArrayLike, Ts: float, margin: float, name: str
) -> Task:
    """``phi <= 0`` posed for the next sample, as inequality rows present at every tick.

    ``phi(q, qd)`` one tick ahead under the commanded acceleration (the state ``[q; qd]``, the
    input ``qdd``, 002 eq. (16)): ``phi_next = phi + Ts (L_f phi + L_g phi qdd)`` (first order
    in ``Ts``), required ``<= -margin``. Divided by ``Ts``, so that ``A`` is the paper row's
    ``L_g phi`` (002 eq. (18)) and ``b`` a rate of ``phi`` like its ``-u+``:
    ``L_g phi qdd <= -(phi + margin) / Ts - L_f phi``. The resolver decides whether a row binds;
    with ``phi`` well below ``-margin`` it does not. A row whose ``phi`` is ``-inf`` (no
    constraint, a joint without a limit) is a zero row ``0 <= 0``.
    """
    phi = np.asarray(phi, dtype=float)
    b = -(phi + margin) / Ts - np.asarray(Lf_phi, dtype=float)  # phi_next <= -margin
    finite = np.isfinite(phi)
    if finite.all():
        return Task(Lg_phi, b, name, inequality=True)
    A = np.where(finite[:, None], Lg_phi, 0.0)
    return Task(A, np.where(finite, b, 0.0), name, inequality=True)
