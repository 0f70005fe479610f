"""Gain design from the papers' guidelines: 000 section 6 (Table 1) and 002 section 4.2.

000 treats a kinematic pole ``p`` (rad/s) as the "bandwidth" it compares with the SM frequency
``f_SM = 1 / (2 Ts)``: ``f_KC,1 = 1 / K_c ~ f_SM / 4`` (step 3a), the fastest root of
``s^2 + K_Tv s + K_Tp`` with ``K_Tv = 3 sqrt(K_Tp)`` at ``f_SM / 6`` (3b) and of
``s^2 + K_3v s + K_3p`` with ``K_3v = 3 sqrt(K_3p)`` at ``f_SM / 10`` (3c). With
``K_v = 3 sqrt(K_p)`` the fastest root is ``sqrt(K_p) (3 + sqrt 5) / 2``, so
``K_p = (2 f / (3 + sqrt 5))^2``. Step 2 requires ``f_SM`` below the sensor filter and the robot
controller bandwidths. The switching gains (step 5) are empirical and are not designed here.

002 gives the same kind of rules without numbers (its step 2a: every level's kinematic bandwidth
"significantly lower" than ``f_SMC``); :func:`check_002` measures the paper's values against
``f_SMC / 4``, the margin 000 uses for its fastest level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from stc.validate import real_option

GOLDEN = (3.0 + math.sqrt(5.0)) / 2.0  # fastest root of s^2 + 3 sqrt(K) s + K, over sqrt(K)


@dataclass
class Design:
    """A designed parameter set and the warnings raised while designing it."""

    values: dict
    bandwidths: dict
    warnings: list[str] = field(default_factory=list)

    def toml(self, table: str = "controller") -> str:
        lines = [f"[{table}]"]
        for k, v in self.values.items():
            text = f"[{', '.join(f'{x:.4g}' for x in v)}]" if isinstance(v, list) else f"{v:.4g}"
            lines.append(f"{k} = {text}")
        return "\n".join(lines) + "\n"


def fastest_pole(kv: float, kp: float) -> float:
    """Largest |root| of ``s^2 + kv s + kp`` (rad/s)."""
    disc = kv * kv - 4.0 * kp
    if disc >= 0:
        return (kv + math.sqrt(disc)) / 2.0
    return math.sqrt(kp)  # complex pair: |root| = sqrt(kp)


#: control periods the design accepts, s: beyond them the squared bandwidths of step 3 overflow
#: (Ts = 1e-300 gives f_SM = 5e299 Hz, an OverflowError) or underflow to a zero gain; a real
#: controller runs far inside (000: 0.02 s)
TS_RANGE = (1e-9, 1e3)


def check_inputs(Ts: float, filter_hz: float = 73.0, robot_hz: float = 30.0) -> None:
    """Refuse what no design comes from: non-numbers, NaN, Inf, values <= 0, and ``Ts`` outside
    :data:`TS_RANGE`; :class:`ConfigError` names the argument and the value."""
    lo, hi = TS_RANGE
    real_option("Ts", Ts, lo, hi)  # also refuses 0, negatives, NaN and Inf
    for key, v in (("filter_hz", filter_hz), ("robot_hz", robot_hz)):
        real_option(key, v, 0.0, math.inf, lo_open=True, hi_open=True)


def design_000(Ts: float, filter_hz: float = 73.0, robot_hz: float = 30.0) -> Design:
    """000 section 6.2, steps 2 and 3, from the control period ``Ts``."""
    check_inputs(Ts, filter_hz, robot_hz)
    f_sm = 1.0 / (2.0 * Ts)  # 000 section 6.1
    warnings = []
    if f_sm >= filter_hz:
        warnings.append(f"f_SM = {f_sm:.3g} Hz is not below the sensor filter ({filter_hz:g} Hz)")
    if f_sm >= robot_hz:
        warnings.append(f"f_SM = {f_sm:.3g} Hz is not below the robot controller ({robot_hz:g} Hz)")
    kc = 1.0 / (f_sm / 4.0)  # step 3a: 1 / K_c = f_SM / 4
    ktp = (f_sm / 6.0 / GOLDEN) ** 2  # step 3b: fastest pole at f_SM / 6, K_Tv = 3 sqrt(K_Tp)
    k3p = (f_sm / 10.0 / GOLDEN) ** 2  # step 3c: f_SM / 10
    values = {
        "Kc": [kc, kc, kc],
        "K_Tp": ktp,
        "K_Tv": 3.0 * math.sqrt(ktp),
        "K3p": k3p,
        "K3v": 3.0 * math.sqrt(k3p),
    }
    bands = {"f_SM": f_sm, "f_KC1": 1.0 / kc, "f_KC2": f_sm / 6.0, "f_KC3": f_sm / 10.0}
    return Design(values, bands, warnings)


def check_000(values: dict, Ts: float) -> list[str]:
    """Where given 000 gains depart from the section 6.2 rules (for configs written by hand)."""
    check_inputs(Ts)
    f_sm = 1.0 / (2.0 * Ts)
    notes = []
    for name, pole, target in (
        ("Level 1 (1/K_c)", 1.0 / min(values["Kc"]), f_sm / 4.0),
        ("Level 2", fastest_pole(values["K_Tv"], values["K_Tp"]), f_sm / 6.0),
        ("Level 3", fastest_pole(values["K3v"], values["K3p"]), f_sm / 10.0),
    ):
        ratio = pole / target
        if not 0.8 <= ratio <= 1.25:
            notes.append(
                f"{name}: pole {pole:.3g} rad/s is {ratio:.2f}x the guideline {target:.3g}"
            )
    return notes


def check_002(Ts: float, K_d1: float, K_b1: float, K_p2: float, K_d2: float,
              M3: float, C3: float, K_p3: float, K_d3: float) -> Design:  # fmt: skip
    """002 section 4.2 step 2a: each level's kinematic bandwidth well below ``f_SMC``."""
    check_inputs(Ts)
    f_smc = 1.0 / (2.0 * Ts)
    bands = {
        "f_SMC": f_smc,
        "level1_approach": 1.0 / K_d1,  # phi_d = eps - d - K_d1 d_dot: pole 1 / K_d1
        "level1_boundary": 1.0 / K_b1,
        "level2": fastest_pole(K_d2, K_p2),
        "level3_manual": C3 / M3,  # M3 x_dd + C3 x_d = F: pole C3 / M3
        "level3_automatic": fastest_pole(K_d3, K_p3),
    }
    warnings = [
        f"{k}: {v:.3g} rad/s is not well below f_SMC / 4 = {f_smc / 4:.3g}"
        for k, v in bands.items()
        if k != "f_SMC" and v > f_smc / 4.0
    ]
    return Design({}, bands, warnings)
