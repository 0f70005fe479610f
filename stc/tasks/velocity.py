"""Velocity-form switching rows: a modified constraint ``phi <= 0`` posed on the unknown ``qd``.

003 works at velocity level (eq. (5)): its modified constraints ``phi = sigma + K grad^T qd``
(eq. (17) for the workspace, eq. (25) for the configuration) are affine in the commanded joint
velocity, so a velocity-form task poses ``phi <= 0`` itself as the rows
``K grad^T qd <= -sigma`` (``A = d phi / d qd``, ``b = -sigma``) instead of the
acceleration-form sliding-mode row ``L_g phi qdd = -u+`` (002 eq. (17)). The rows are switching
rows of :class:`stc.hierarchy.Task`: an equality resolver holds ``phi = 0`` while a row is
active, a QP-native resolver keeps the active rows as inequalities. Which rows are active
(:data:`stc.tasks.base.ACTIVATIONS`):

- ``"violated"``: ``pos(phi)`` at the measured ``qd`` (002 eq. (9)): the row steps in when the
  present motion breaks the constraint, and then commands the velocity at its boundary;
- ``"always"``: every row with a finite ``sigma`` (a control-barrier row, what 003's QP-native
  variant poses).

A row whose ``sigma`` is not finite (a joint without a limit) is a zero row that never switches
on (a :class:`stc.hierarchy.Task` holds finite numbers only).
"""

from __future__ import annotations

import numpy as np

from stc.hierarchy import Task
from stc.smc import pos


def velocity_constraint_task(
    A: np.ndarray, sigma: np.ndarray, phi: np.ndarray, activation: str, name: str
) -> Task:
    """Rows ``A qd <= -sigma`` switched by ``activation`` (module docstring).

    Args:
        A: ``(k, n)`` ``d phi / d qd`` (``K grad sigma^T``).
        sigma: ``(k,)`` the constraint values; ``-inf`` where there is no constraint.
        phi: ``(k,)`` ``sigma + A qd`` at the measured ``qd`` (003 eq. (17), (25)), as the task
            computed it.
        activation: ``"violated"`` or ``"always"``.
        name: the task's name.
    """
    finite = np.isfinite(sigma)
    if finite.all():
        act = pos(phi) if activation == "violated" else np.ones(len(sigma))
        return Task(A, -sigma, name, switching=act)  # 003 eq. (17), (25): phi <= 0
    act = pos(np.where(finite, phi, -np.inf)) if activation == "violated" else finite * 1.0
    b = np.where(finite, -sigma, 0.0)
    return Task(np.where(finite[:, None], A, 0.0), b, name, switching=act)


def next_sample_velocity_task(
    A: np.ndarray, grad_q: np.ndarray, sigma: np.ndarray, Ts: float, margin: float, name: str
) -> Task:
    """Velocity form of :func:`stc.smc.next_sample_task`: ``phi <= -margin`` at the next sample.

    The unknown is the commanded ``qd``, which the velocity-form plant holds over the tick
    (003 eq. (5)): ``q_next = q + Ts qd``, ``qd_next = qd``, so that
    ``phi_next = sigma(q + Ts qd) + A qd = sigma + (A + Ts d sigma/dq) qd`` (003 eq. (17),
    (25) one tick ahead, first order in ``Ts``); rows ``(A + Ts grad_q) qd <= -sigma - margin``,
    present at every tick. A row with a non-finite ``sigma`` is a zero row ``0 <= 0``.

    Args:
        A: ``(k, n)`` ``d phi / d qd`` (``K grad sigma^T``).
        grad_q: ``(k, n)`` ``d sigma / d q`` (zero for a speed limit, whose ``sigma`` has no
            ``q``).
        sigma: ``(k,)`` the constraint values; ``-inf`` where there is no constraint.
        Ts: the sample period, s.
        margin: ``>= 0``, in the units of ``phi``.
        name: the task's name.
    """
    finite = np.isfinite(sigma)
    rows = A + Ts * grad_q
    b = -sigma - margin
    if finite.all():
        return Task(rows, b, name, inequality=True)
    return Task(
        np.where(finite[:, None], rows, 0.0), np.where(finite, b, 0.0), name, inequality=True
    )
