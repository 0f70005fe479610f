"""Parameters of the 003 controller (section 7.3 values as defaults) and its reference path."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stc.controllers.stack_solve import check_compiled_options
from stc.errors import ConfigError

# 003 eq. (40): the flower's centre and petal amplitude, m; sim.scenes.spray draws the same path
# from these (stc may not import sim; tests/test_tracking.py checks the two formulas agree).
FLOWER_CENTRE = (0.7818, -0.1501, 0.0266)
FLOWER_AMPLITUDE = 0.255


def flower_reference(lam: float) -> np.ndarray:
    """``p_ref = v(lambda)`` of 003 eq. (40), m: eight petals in the plane ``x = 0.7818``."""
    x0, y0, z0 = FLOWER_CENTRE
    r = FLOWER_AMPLITUDE * math.sin(4.0 * lam)
    a = lam - math.pi / 8.0
    return np.array([x0, y0 + r * math.cos(a), z0 + r * math.sin(a)])  # 003 eq. (40)


def _list(default):
    return field(default_factory=lambda: list(default))


@dataclass
class TrackingParams:
    """``[controller]`` of ``tracking``; defaults are 003 section 7.3 (item numbers in comments).

    ``rr_velocity`` chooses the ``qd`` of ``phi_RR`` (003 eq. (25)): ``"measured"`` is the
    pseudo-code's sensor reading (held for the robot period), ``"commanded"`` the last ``qd_d``
    (003's kinematic framework, section 5.1: ``qd ~ qd_d``). ``transient_error_m`` only serves the
    metrics: the spray is off (003 section 7.4) until the tracking error first falls below it.
    """

    K_p: float = 20.0  # 1/s (iii)
    K_pc: float = 0.03  # s (iv)
    K_rr_plane: float = 0.1  # s (iv)
    K_rr_joint: float = 0.1  # s (iv)
    K_rr_or: float = 0.03  # s (iv)
    alpha_sa: float = 20.0  # rad/s (v)
    pd_max: float = 0.6  # m/s (v)
    qd_max: list[float] = _list([1.0] * 5)  # rad/s (v)
    lambda_dot_d: float = 1.0  # rad/s (v)
    alpha_pc: float = 20.0  # rad/s (vi)
    u_pc_norm: float = 0.15  # m, ||u_SMp|| (vi)
    alpha_rr: float = 20.0  # rad/s (vii)
    u_rr_norm: float = 5.0  # rad/s, ||u_SMb|| (vii)
    substeps: int = 10  # algorithm periods per robot period: 5 ms / 0.5 ms (i, viii)
    nozzle_distance: float = 0.2  # m, wrist centre to nozzle (ix)
    flange_distance: float = 0.056  # m, wrist centre to flange: 0.2 - 0.144 (ix)
    y_a: float = 0.07  # m (x)
    y_b: float = -0.37
    z_c: float = 0.177
    z_d: float = -0.123
    y_e: float = 0.01  # m (xi)
    y_f: float = -0.26
    beta_max: float = 0.5  # rad (xi)
    canvas_normal: list[float] = _list([1.0, 0.0, 0.0])  # the painted surface x = 0.7818
    q_mid: list[float] = _list([0.0, math.pi / 2, -math.pi / 2, math.pi / 6, 0.0])  # (xii)
    dq_max: list[float] = _list([5.55, 4.643, 4.521, 4.887, 3.491])  # rad (xii)
    q0: list[float] = _list([-0.316, 1.368, -3.821, -0.401, 0.923])  # rad (xiii)
    lambda_end: float = 2.0 * math.pi  # eq. (40): lambda = 0 ... 2 pi
    saa_split: bool = True  # 7.1.1: workspace and joint sub-signals
    zero_threshold: float = 1e-6  # appendix: ||k|| <= 1e-6 means no action
    rr_velocity: str = "measured"  # "measured" or "commanded"
    # "paper": PCA and RRS (003's sliding-mode supervisors); "discrete": the PC and RR constraints
    # posed for the next robot sample as inequality rows of the hierarchy (the controller)
    switching: str = "paper"
    # discrete only: the joint speed rows' margin below qd_max (rad/s), for the servo's lag
    speed_margin: float = 0.0
    align_basis: bool = True  # keep B continuous between ticks (tracking.null_space_basis)
    transient_error_m: float = 0.005  # metrics only: spray on below this error
    # the stack's rows from one compiled call, certified one tick in check_every (counted in
    # algorithm periods; stc.controllers.stack_solve); the default variant only
    compiled: bool = False
    check_every: int = 100

    def __post_init__(self):
        check_compiled_options(self.compiled, self.check_every)
        n = len(self.q_mid)
        for key in ("q_mid", "dq_max", "q0", "qd_max"):
            v = getattr(self, key)
            if len(v) != n or not all(math.isfinite(x) for x in v):
                raise ConfigError(f"controller.{key}", f"needs {n} finite values, got {v!r}")
        if n < 4:
            raise ConfigError("controller.q_mid", f"needs more joints than 3 (redundancy), got {n}")
        positive = (
            "K_p K_pc K_rr_plane K_rr_joint K_rr_or alpha_sa pd_max lambda_dot_d alpha_pc "
            "u_pc_norm alpha_rr u_rr_norm nozzle_distance beta_max lambda_end zero_threshold "
            "transient_error_m"
        ).split()
        for key in positive:
            v = getattr(self, key)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(f"controller.{key}", f"must be a number > 0, got {v!r}")
        for key in ("dq_max", "qd_max"):
            if any(not x > 0 for x in getattr(self, key)):
                raise ConfigError(f"controller.{key}", f"must be > 0, got {getattr(self, key)!r}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ConfigError(
                "controller.substeps", f"must be an integer >= 1, got {self.substeps!r}"
            )
        if not 0.0 <= self.flange_distance <= self.nozzle_distance:
            raise ConfigError(
                "controller.flange_distance",
                f"must be in [0, nozzle_distance = {self.nozzle_distance}], got "
                f"{self.flange_distance!r}",
            )
        for lo, hi in (("y_b", "y_a"), ("z_d", "z_c"), ("y_f", "y_e")):
            if not getattr(self, lo) < getattr(self, hi):
                raise ConfigError(
                    f"controller.{lo}",
                    f"must be < {hi} = {getattr(self, hi)!r}, got {getattr(self, lo)!r}",
                )
        normal = np.asarray(self.canvas_normal, dtype=float)
        if normal.shape != (3,) or not abs(np.linalg.norm(normal) - 1.0) < 1e-9:
            raise ConfigError(
                "controller.canvas_normal", f"must be a unit 3-vector, got {self.canvas_normal!r}"
            )
        if self.switching not in ("paper", "discrete"):
            raise ConfigError(
                "controller.switching", f"must be 'paper' or 'discrete', got {self.switching!r}"
            )
        margin = self.speed_margin
        if not (isinstance(margin, int | float) and 0.0 <= margin < min(self.qd_max)):
            raise ConfigError(
                "controller.speed_margin",
                f"must be a number in [0, min(qd_max) = {min(self.qd_max)}), got {margin!r}",
            )
        if self.rr_velocity not in ("measured", "commanded"):
            raise ConfigError(
                "controller.rr_velocity",
                f"must be 'measured' or 'commanded', got {self.rr_velocity!r}",
            )
