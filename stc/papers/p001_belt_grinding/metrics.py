"""001's figures of a ``belt_grinding`` run, from its tick log.

Per complete pass (iteration 0 first): mean, standard deviation and variance of ``|f_x - f_xd|`` and
the steady peak-to-peak (``pass_metrics`` of this package), from the force the controller used (the
1-D reading mapped by eq. 6, as 001 reports its own sensor's force) and, under ``true_``, from the
scene's true normal force; the reductions of the last pass against the first; the force mapping's
error (eq. 6 with the probed theta against the scene's normal force) and the probe's angle against
the scene's.
"""

from __future__ import annotations

import math

import numpy as np

from stc.papers.p001_belt_grinding.pass_metrics import PAPER_REDUCTIONS_PCT, pass_stats, summarize
from stc.papers.p001_belt_grinding.passes import PHASES

GRIND = PHASES.index("grind")


def _col(records: list[dict], key: str, default=np.nan) -> np.ndarray:
    return np.array([np.ravel(r.get(key, default))[0] for r in records], dtype=float)


def grinding_metrics(records: list[dict], ctl) -> dict:
    """The metrics dict of a run of ``ctl`` (a :class:`BeltGrinding`) from its ``records``."""
    P = ctl.p
    out: dict = {"workpiece_gains": ctl.workpiece, "learning": P.law.learning, "f_xd_N": P.law.f_xd}
    out["offset_reading"] = P.law.offset
    if not records:
        return out
    index, phase = _col(records, "pass"), _col(records, "phase")
    active = _col(records, "law_active", 0.0) > 0.5
    f_n, f_true = _col(records, "f_n"), _col(records, "x_force_normal")
    contact = _col(records, "x_contact", 1.0) > 0.5
    steady_from = round(P.steady_after_s / ctl.Ts)
    measured, true = [], []
    for i in range(P.passes):
        done = np.any((index == i) & (phase > GRIND))  # the grind of pass i finished
        sel = (index == i) & (phase == GRIND) & active
        if not (done and sel.any()):
            break
        measured.append(pass_stats(f_n[sel], P.law.f_xd, steady_from))
        true.append(pass_stats(f_true[sel], P.law.f_xd, steady_from))
    out.update(summarize(measured))
    out.update(summarize(true, prefix="true_"))
    paper = PAPER_REDUCTIONS_PCT[ctl.workpiece]
    for key, value in zip(("mean", "std", "var"), paper, strict=True):
        out[f"paper_reduction_{key}_pct"] = value
    on = (index >= 0) & (phase == GRIND) & active
    if on.any():
        err = f_n[on] - f_true[on]
        out["mapping_error_rms_N"] = float(np.sqrt(np.mean(err**2)))
        out["mapping_error_max_N"] = float(np.max(np.abs(err)))
        out["mapping_error_mean_pct"] = float(100.0 * np.mean(err) / np.mean(f_true[on]))
        out["contact_lost_ticks"] = int(np.count_nonzero(~contact[on]))
        out["force_max_N"] = float(np.max(f_true[on]))
        k_rel = _col(records, "k") - _col(records, "k_active", 0.0)
        face = on & (k_rel >= steady_from)  # past the bar's edge, where the normal tilts
        theta_true = float(np.mean(_col(records, "x_theta")[face if face.any() else on]))
        out["theta_true_deg"] = math.degrees(theta_true)
        out["theta_hat_deg"] = math.degrees(ctl.theta_hat)
        out["theta_error_deg"] = math.degrees(ctl.theta_hat - theta_true)
        if P.probe:  # 0 cycles: the probe's steady part was too short, theta stayed 0
            out["theta_probe_cycles"] = int(ctl.theta_cycles.size)
        if ctl.theta_cycles.size:
            out["theta_probe_spread_deg"] = math.degrees(float(np.std(ctl.theta_cycles)))
    out["offset_saturated"] = ctl.law.saturated + ctl.probe_law.saturated
    out["sigma_hat_max_mm"] = float(np.max(ctl.law.memory.stored))
    return out
