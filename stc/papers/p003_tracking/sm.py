"""003's three sliding-mode algorithms, each the appendix function with its filter's state.

- :class:`SpeedAutoRegulation` (SAA, 003 eq. (10)-(15)): ``lambda_dot = f_SA lambda_dot_d``.
- :class:`PathConditioning` (PCA, 003 eq. (16)-(21)): ``p_ref* = p_ref + f_PC``.
- :class:`RedundancyResolution` (RRS, 003 eq. (24)-(29)): ``b = b_c + f_RR``.

Each ``step`` is one call of the appendix's function at the algorithm period ``T``; each keeps
what it computed last (switching signals, constraint values) for the tick log.
"""

from __future__ import annotations

import numpy as np

from stc.papers.p003_tracking.constraints import PC_GRAD, pc_sigma
from stc.papers.p003_tracking.filters import ButterworthFilter, FirstOrderFilter


def _unit_action(k: np.ndarray, amplitude: float, zero: float) -> np.ndarray:
    """Pseudo-code lines 5-6 (PCA) and 6-7 (RRS): ``-k ||u_SM|| / ||k||``, 0 when ``k`` vanishes."""
    norm = float(np.linalg.norm(k))
    if norm <= zero:
        return np.zeros_like(k)
    return -k * (amplitude / norm)


class SpeedAutoRegulation:
    """SAA: scale the motion rate while a velocity constraint is violated (003 section 3).

    With ``split`` (003 section 7.1.1) the workspace and joint constraints have their own
    switching signal and filter, ``lambda_dot = f_SA,W f_SA,J lambda_dot_d``; otherwise one signal
    for all (eq. (13)-(15)).
    """

    def __init__(self, P, T: float):
        self.P = P
        self.split = P.saa_split
        self.filter = FirstOrderFilter(P.alpha_sa, T, size=2 if self.split else 1, key="alpha_sa")
        self.qd_max = np.asarray(P.qd_max, dtype=float)
        self.reset()

    def reset(self) -> None:
        self.filter.reset()  # f_SA = 0: the motion starts at rest (003 Fig. 11)
        self.u = np.zeros(self.filter.shape)
        self.sigma = np.zeros(2)

    def step(self, pd_d: np.ndarray, qd_d: np.ndarray) -> float:
        """Return ``lambda_dot``."""
        s_w = float(np.linalg.norm(pd_d)) - self.P.pd_max  # 003 eq. (11)
        s_j = float(np.max(np.abs(qd_d) - self.qd_max))  # 003 eq. (12), the worst joint
        self.sigma = np.array([s_w, s_j])
        if self.split:  # 003 section 7.1.1: u_SA,W and u_SA,J
            self.u = (self.sigma < 0.0).astype(float)
        else:  # 003 eq. (13): 0 if any constraint is reached, else 1
            self.u = np.array([float(self.sigma.max() < 0.0)])
        f = self.filter.update(self.u)  # 003 eq. (15)
        return float(np.prod(f)) * self.P.lambda_dot_d  # 003 eq. (14)

    @property
    def f(self) -> np.ndarray:
        return self.filter.f


class PathConditioning:
    """PCA: bend the reference into the allowed workspace (003 section 4, eq. (17)-(21))."""

    def __init__(self, P, T: float):
        self.P = P
        self.K = np.full(len(PC_GRAD), P.K_pc)
        self.filter = ButterworthFilter(P.alpha_pc, T, size=3, key="alpha_pc")
        self.reset()

    def reset(self) -> None:
        self.filter.reset()
        self.phi = np.full(len(PC_GRAD), -np.inf)
        self.active = np.zeros(len(PC_GRAD), dtype=bool)

    def sigma(self, p: np.ndarray) -> np.ndarray:
        """003 eq. (32)-(35) at ``p``."""
        P = self.P
        return pc_sigma(p, P.y_a, P.y_b, P.z_c, P.z_d)

    def step(self, p_ref: np.ndarray, p_star: np.ndarray, p_star_dot: np.ndarray) -> np.ndarray:
        """Return the new ``p_ref*`` from the previous ``p_ref*`` and its rate."""
        self.phi = self.sigma(p_star) + self.K * (PC_GRAD @ p_star_dot)  # 003 eq. (17)
        self.active = self.phi >= 0.0
        k = PC_GRAD[self.active].sum(axis=0)  # 003 eq. (21): gradients of the active ones
        u = _unit_action(k, self.P.u_pc_norm, self.P.zero_threshold)  # 003 eq. (20)
        return p_ref + self.filter.update(u)  # 003 eq. (19), (18)

    @property
    def f(self) -> np.ndarray:
        return self.filter.f


class RedundancyResolution:
    """RRS: a supervisor in the null space of ``J`` keeps ``q`` allowed (003 section 5).

    The filter state is kept in the coordinates of the null-space basis ``B`` (``n - m`` of them:
    the last ``m`` columns of 003's ``B`` are zero, so those components of ``f_RR`` stay 0).
    """

    def __init__(self, P, T: float, K: np.ndarray, redundancy: int):
        self.P = P
        self.K = np.asarray(K, dtype=float)
        self.filter = FirstOrderFilter(P.alpha_rr, T, size=redundancy, key="alpha_rr")
        self.reset()

    def reset(self) -> None:
        self.filter.reset()
        self.phi = np.full(self.K.shape, -np.inf)
        self.active = np.zeros(self.K.shape, dtype=bool)

    def step(self, sigma: np.ndarray, grad: np.ndarray, qd: np.ndarray, B: np.ndarray):
        """Return ``b`` (null-space coordinates) from the constraints at ``(q, qd)``."""
        self.phi = sigma + self.K * (grad @ qd)  # 003 eq. (25)
        self.active = self.phi >= 0.0
        k = B.T @ grad[self.active].sum(axis=0)  # 003 eq. (29)
        u = _unit_action(k, self.P.u_rr_norm, self.P.zero_threshold)  # 003 eq. (28)
        b_c = 0.0  # 003 section 7.3 ii: no classical RRS
        return b_c + self.filter.update(u)  # 003 eq. (27), (26)

    @property
    def f(self) -> np.ndarray:
        return self.filter.f
