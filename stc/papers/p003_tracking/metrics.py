"""003's figures from a tick log of the ``tracking`` controller (003 section 7.4, Figs. 7-12).

Truths are the spray scene's extras (``x_p_true``: the tracked point in MuJoCo); the rest is the
controller's own log. "After the transient" starts when the tracking error ``||p_ref* - p||``
first falls below ``transient_error_m`` (the spray is switched on, 003 section 7.4).
"""

from __future__ import annotations

import numpy as np

from stc.papers.p003_tracking.constraints import LINK_POINTS, PC_NAMES


def _col(records: list[dict], key: str) -> np.ndarray:
    return np.asarray([r[key] for r in records], dtype=float)


def tracking_metrics(records: list[dict], P, Ts: float, initial_q: np.ndarray) -> dict:
    """Flat dict of 003's figures; keys are documented in docs/reproduction_003.md."""
    if not records:
        return {}
    out: dict = {}
    t = _col(records, "t")
    t = t - t[0]
    n = len(P.q_mid)
    out["start_offset_rad"] = float(np.abs(_col(records[:1], "q")[0] - initial_q).max())
    p_true = _col(records, "x_p_true") if "x_p_true" in records[0] else _col(records, "p")
    p_star, p_ref = _col(records, "p_ref_star"), _col(records, "p_ref")
    err = np.linalg.norm(p_star - p_true, axis=1)
    below = err < P.transient_error_m
    k0 = int(np.argmax(below)) if below.any() else len(records)
    after = np.arange(len(records)) >= k0
    out["transient_s"] = float(t[k0]) if k0 < len(t) else float("nan")
    lam = _col(records, "lambda")
    done = lam >= P.lambda_end - 1e-12
    out["cycle_time_s"] = float(t[int(np.argmax(done))]) if done.any() else float("nan")
    out["lambda_final"] = float(lam[-1])

    # PCA (Figs. 7-8): p_ref* inside the canvas planes; which planes were ever active
    s_star = _col(records, "sigma_pc_star_max")
    out["pc_max_violation_m"] = float(max(0.0, s_star.max()))
    for i, name in enumerate(PC_NAMES):
        out[f"pc_max_sigma_m:{name}"] = float(s_star[:, i].max())
    pc_act = _col(records, "pc_active") > 0
    out["active_pc_planes"] = int(pc_act.any(axis=0).sum())
    box_lo, box_hi = np.array([P.y_b, P.z_d]), np.array([P.y_a, P.z_c])
    yz = p_true[:, 1:]
    point_viol = np.maximum(yz - box_hi, box_lo - yz).max(axis=1)
    out["pc_point_max_violation_m"] = (
        float(max(0.0, point_viol[after].max())) if after.any() else 0.0
    )

    # RRS (Figs. 9-10): violations per type, from the measured configuration
    s_rr = _col(records, "sigma_rr")
    planes, joints = s_rr[:, : 2 * LINK_POINTS], s_rr[:, 2 * LINK_POINTS : 2 * LINK_POINTS + n]
    out["rr_max_violation_plane_m"] = float(max(0.0, planes.max()))
    out["rr_max_violation_joint"] = float(max(0.0, joints.max()))  # normalised (eq. 38)
    out["rr_max_violation_orient_rad"] = float(max(0.0, s_rr[:, -1].max()))
    rr_act = _col(records, "rr_active") > 0
    out["active_rr_constraints"] = int(rr_act.any(axis=0).sum())
    out["rr_max_simultaneous"] = int(rr_act.sum(axis=1).max())

    # SAA (Figs. 11-12): the rate reaches lambda_dot_d when no speed limit acts (once the
    # filter has settled, 5 time constants), and the speeds after the transient
    ld = _col(records, "lambda_dot")
    out["lambda_dot_max"] = float(ld.max())
    free = (_col(records, "u_sa_min").min(axis=1) > 0.5) & ~done
    settle = int(np.ceil(5.0 / P.alpha_sa / Ts))
    run = np.convolve(free.astype(float), np.ones(settle), mode="full")[: len(free)]
    settled = run >= settle - 0.5
    out["lambda_dot_free_ticks"] = int(settled.sum())
    out["lambda_dot_free_ratio_min"] = (
        float(ld[settled].min() / P.lambda_dot_d) if settled.any() else float("nan")
    )
    qd_max = np.asarray(P.qd_max)
    pd_meas, qd_meas = _col(records, "pd_meas"), _col(records, "qd")[:, :n]
    pd_cmd, qd_d = _col(records, "pd_cmd"), _col(records, "qd_d")

    def worst(x):
        return float(x[after].max()) if after.any() else float("nan")

    out["speed_violation_workspace"] = worst(np.linalg.norm(pd_meas, axis=1) / P.pd_max - 1.0)
    out["speed_violation_joint"] = worst((np.abs(qd_meas) / qd_max - 1.0).max(axis=1))
    out["speed_violation_workspace_cmd"] = worst(np.linalg.norm(pd_cmd, axis=1) / P.pd_max - 1.0)
    out["speed_violation_joint_cmd"] = worst((np.abs(qd_d) / qd_max - 1.0).max(axis=1))

    # tracking and path faithfulness: the point against p_ref*, and against the part of the
    # original path that is allowed (p_ref clipped to the canvas box; what any scheme can reach)
    on_path = after & ~done
    out["tracking_rmse_m"] = float(np.sqrt(np.mean(err[after] ** 2))) if after.any() else np.nan
    out["tracking_max_m"] = float(err[after].max()) if after.any() else float("nan")
    clipped = p_ref.copy()
    clipped[:, 1:] = np.clip(p_ref[:, 1:], box_lo, box_hi)
    dev = np.linalg.norm(p_true - clipped, axis=1)
    out["path_deviation_rmse_m"] = (
        float(np.sqrt(np.mean(dev[on_path] ** 2))) if on_path.any() else float("nan")
    )
    out["path_deviation_max_m"] = float(dev[on_path].max()) if on_path.any() else float("nan")
    out["failed_substeps"] = int(sum(r.get("failed_substeps", 0) for r in records))
    out["j_cond_min"] = float(_col(records, "j_cond").min())
    out["basis_jump_max"] = float(_col(records, "basis_jump").max())
    return out
