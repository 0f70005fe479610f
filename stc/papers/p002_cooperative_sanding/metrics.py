"""002's figures from a tick log of the cooperative_sanding controller.

Truths come from the scene's extras (``x_d_true``, ``x_n_true``, ``x_panel_pose``): the approach
and boundary figures are scored against the real panel, not against what the controller saw;
the ``_ctrl`` twins use the controller's own signals (the vision estimate). Units: m, m/s, rad;
``sigma`` and ``phi_b`` are dimensionless, ``phi_d`` is in m.

- ``chattering_band``: 000 eq. (12) for a Level-1 row, ``Ts u1+``, in the row's own units (m for
  ``phi_d``, dimensionless for ``phi_b``): ``L_g phi u = -u1+`` moves ``phi`` by at most
  ``Ts u1+`` per tick. ``approach_band_mps = Ts u1+ / K_d1`` is the same band on the ``d_dot``
  bound of Fig. 5b, ``d_dot >= -(d - eps_d) / K_d1``.
- ``approach_bound_violation``: the largest ``-(d - eps_d)/K_d1 - d_dot`` (m/s, 0 if never
  below the bound), ``d_dot`` the backward difference of the true distance (the panel's own
  motion included); ``_eq11``: with ``d_dot = -n^T J_v qd`` (002 eq. (11), robot part only).
- ``resume_correct``: 1 if after every manual interruption of the automatic cycle it resumed the
  stage and target it was in (002 section 3.4.2), 0 if not, NaN without an interruption.
"""

from __future__ import annotations

import math

import numpy as np

from stc.errors import InputValueError
from stc.papers.p002_cooperative_sanding.constraints import superellipse
from stc.rotations import quat_matrix, rpy_to_matrix


def _col(records, key) -> np.ndarray | None:
    if not records or key not in records[0]:
        return None
    return np.asarray([r[key] for r in records], dtype=float)


def _need(records, key) -> np.ndarray:
    """:func:`_col` of a column every tick log of the controller has."""
    col = _col(records, key)
    if col is None:
        raise InputValueError(f"002 tick log: no {key!r} column, not a cooperative_sanding log")
    return col


def _intervals(flag: np.ndarray) -> list[tuple[int, int]]:
    """``[start, end)`` index ranges where ``flag`` is true."""
    edges = np.diff(np.concatenate([[0], flag.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _resume(mode, stage, target) -> tuple[float, int]:
    """Compare the cycle's (stage, target) just before and just after each manual interval."""
    checks = []
    for a, b in _intervals(mode > 0.5):
        if a == 0 or b >= len(mode) or stage[a - 1] < 0:
            continue  # not an interruption of a running cycle
        checks.append(stage[b] == stage[a - 1] and target[b] == target[a - 1])
    return (float(all(checks)) if checks else math.nan), len(checks)


def sanding_metrics(records: list[dict], params, robot, Ts: float) -> dict:
    """The flat metrics dict (see the module docstring)."""
    P = params
    out: dict[str, float] = {}
    if not records:
        return out
    q, qd = _need(records, "q"), _need(records, "qd")
    pose = _need(records, "tool_pose")
    band = Ts * P.u1
    out["chattering_band"] = band
    out["approach_band_mps"] = band / P.K_d1
    phi = _need(records, "phi")
    out["phi_d_max"], out["phi_b_max"] = float(phi[:, 0].max()), float(phi[:, 1].max())
    act = _need(records, "active")
    out["approach_activations"] = len(_intervals(act[:, 0] > 0.5))
    out["boundary_activations"] = len(_intervals(act[:, 1] > 0.5))
    out["approach_bound_violation_ctrl"] = max(0.0, out["phi_d_max"] / P.K_d1)
    out["sigma_b_max_ctrl"] = float(_need(records, "sigma_b").max())
    d_true = _col(records, "x_d_true")
    if d_true is not None:
        n_true = _need(records, "x_n_true")  # the scene gives both truths or neither
        d = d_true[:, 0]
        # the true rate of the true distance, panel motion included (eq. (11) leaves it out)
        d_dot = np.diff(d, prepend=d[0]) / Ts
        out["min_distance_m"] = float(d.min())
        out["final_distance_m"] = float(d[-1])
        gap = -(d - P.eps_d) / P.K_d1 - d_dot  # > 0: below the bound of Fig. 5b
        out["approach_bound_violation"] = max(0.0, float(gap.max()))
        Jv = [robot.jacobian(qi, "world")[:3] for qi in q]
        d_dot11 = np.array([-(n @ J @ v) for n, J, v in zip(n_true, Jv, qd, strict=True)])
        gap11 = -(d - P.eps_d) / P.K_d1 - d_dot11  # eq. (11) with the true n: robot part only
        out["approach_bound_violation_eq11"] = max(0.0, float(gap11.max()))
        z_tool = np.array([rpy_to_matrix(p[3:])[:, 2] for p in pose])
        cos = np.clip(np.einsum("ij,ij->i", z_tool, n_true), -1.0, 1.0)
        out["orientation_rms_rad"] = float(np.sqrt(np.mean(np.arccos(cos) ** 2)))
    n_ctrl = _need(records, "n")
    z_tool = np.array([rpy_to_matrix(p[3:])[:, 2] for p in pose])
    cos = np.clip(np.einsum("ij,ij->i", z_tool, n_ctrl), -1.0, 1.0)
    out["orientation_rms_ctrl_rad"] = float(np.sqrt(np.mean(np.arccos(cos) ** 2)))
    true_pose = _col(records, "x_panel_pose")
    axes = (P.W, P.H, P.M)
    if true_pose is not None:
        sig = [
            superellipse(quat_matrix(tp[3:]).T @ (p[:3] - tp[:3]), P.center, axes, P.m)[0]
            for tp, p in zip(true_pose, pose, strict=True)
        ]
        out["sigma_b_max"] = float(np.max(sig))
    vis = _col(records, "x_panel_pose_vision")
    if vis is not None and true_pose is not None:
        dp = np.linalg.norm(vis[:, :3] - true_pose[:, :3], axis=1) * 1e3
        rot = []
        for a, b in zip(vis, true_pose, strict=True):
            c = (np.trace(quat_matrix(a[3:]).T @ quat_matrix(b[3:])) - 1.0) / 2.0
            rot.append(math.acos(min(1.0, max(-1.0, c))))
        since, count = np.zeros(len(dp)), 0  # ticks since the panel last moved
        for i in range(len(dp)):
            moved = i == 0 or bool(np.any(true_pose[i] != true_pose[i - 1]))
            count = 0 if moved else count + 1
            since[i] = count
        still = since >= 5  # a camera frame (every 3-4 ticks) has seen the panel at rest
        out["registration_error_mm"] = float(dp[still].max()) if still.any() else math.nan
        out["registration_error_moving_mm"] = float(dp.max())
        out["registration_rot_error_mrad"] = (
            float(np.max(np.array(rot)[still]) * 1e3) if still.any() else math.nan
        )  # a run too short for the panel to be seen at rest has no such error
        d_vis = _col(records, "x_d_vision")
        if d_vis is not None and d_true is not None:
            out["d_error_mm"] = float(np.abs(d_vis[:, 0] - d_true[:, 0]).max() * 1e3)
    mode, stage, target = _need(records, "mode"), _need(records, "stage"), _need(records, "target")
    out["mode_switches"] = int(np.count_nonzero(np.diff(mode)))
    out["manual_fraction"] = float(np.mean(mode))
    out["resume_correct"], out["resumes"] = _resume(mode, stage, target)
    dwell = (mode < 0.5) & (stage == 2)
    out["dwells"] = len(_intervals(dwell))
    if dwell.any():
        p_ref = _need(records, "p_ref")
        err = np.linalg.norm(pose[dwell, :3] - p_ref[dwell, :3], axis=1)
        out["dwell_position_error_mm"] = float(np.median(err) * 1e3)
    return out
