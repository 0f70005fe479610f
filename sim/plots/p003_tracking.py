"""Plots of a 003 run (``tracking`` controller), after 003 Figs. 5 and 7-12.

``plot_tracking(out, labels)`` has the signature of :func:`sim.plots.run.plot_runs` and reads the
run logs in ``out``; ``plots(out, records)`` draws one run's figures from its records.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim.plots import register_plots  # noqa: E402
from sim.plots.run import save_figure  # noqa: E402
from sim.record import read_log  # noqa: E402
from stc.papers.p003_tracking.constraints import PC_NAMES, rr_names  # noqa: E402
from stc.papers.p003_tracking.params import TrackingParams  # noqa: E402


def _c(records, key):
    return np.asarray([r[key] for r in records], dtype=float)


def _box(ax, P) -> None:
    """The PC planes (front view) as dashed lines."""
    for y in (P.y_a, P.y_b):
        ax.axvline(y, color="k", ls="--", lw=0.8)
    for z in (P.z_c, P.z_d):
        ax.axhline(z, color="k", ls="--", lw=0.8)


def plots(out: Path, records: list[dict], P: TrackingParams | None = None, others=()) -> list[str]:
    """Write 003's figures for one run; ``others`` are ``(label, records)`` overlaid in Fig. 8."""
    out = Path(out)
    P = P or TrackingParams()
    written: list[str] = []
    if not records:
        return written
    t = _c(records, "t")
    p_ref, p_star = _c(records, "p_ref"), _c(records, "p_ref_star")
    p = _c(records, "x_p_true") if "x_p_true" in records[0] else _c(records, "p")
    pts = _c(records, "link_points")

    fig = plt.figure(figsize=(6, 5))  # Fig. 5: paths and the robot at its start
    ax = fig.add_subplot(projection="3d")
    ax.plot(*p_ref.T, "k--", lw=0.8, label="p_ref")
    ax.plot(*p_star.T, lw=1, label="p_ref*")
    chain = np.vstack([[0.0, 0.0, 0.0], pts[0, 1:], p[0]])
    ax.plot(*chain.T, "o-", color="0.3", lw=2, ms=3, label="robot at t = 0")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    save_figure(fig, out, "fig05_paths_3d.png", written)

    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)  # Fig. 7: PCA
    act = _c(records, "pc_active") > 0
    for i, name in enumerate(PC_NAMES):
        axs[0].plot(t, np.where(act[:, i], i + 1, np.nan), "|", ms=6, label=name)
    axs[0].set_yticks(range(1, 5), PC_NAMES)
    axs[0].set_ylabel("active plane")
    axs[1].plot(t, _c(records, "phi_pc").max(axis=1), lw=0.8)
    axs[1].set_ylabel("max phi_PC [m]")
    axs[2].plot(t, _c(records, "f_pc"), lw=0.8)
    axs[2].legend(["x", "y", "z"], fontsize=8)
    axs[2].set_ylabel("f_PC [m]")
    axs[2].set_xlabel("t [s]")
    save_figure(fig, out, "fig07_pca.png", written)

    fig, ax = plt.subplots(figsize=(5.5, 5))  # Fig. 8: front view
    ax.plot(p_ref[:, 1], p_ref[:, 2], "k:", lw=0.8, label="p_ref")
    ax.plot(p_star[:, 1], p_star[:, 2], lw=1, label="p_ref*")
    ax.plot(p[:, 1], p[:, 2], lw=0.8, label="p")
    for label, recs in others:
        q = _c(recs, "x_p_true") if "x_p_true" in recs[0] else _c(recs, "p")
        ax.plot(q[:, 1], q[:, 2], lw=0.8, label=f"p ({label})")
    _box(ax, P)
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    save_figure(fig, out, "fig08_front_view.png", written)

    names = rr_names(len(P.q_mid))
    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)  # Fig. 9: RRS
    act = _c(records, "rr_active") > 0
    used = [i for i in range(len(names)) if act[:, i].any()]
    for row, i in enumerate(used):
        axs[0].plot(t, np.where(act[:, i], row + 1, np.nan), "|", ms=6)
    axs[0].set_yticks(range(1, len(used) + 1), [names[i] for i in used])
    axs[0].set_ylabel("active")
    axs[1].plot(t, _c(records, "phi_rr").max(axis=1), lw=0.8)
    axs[1].set_ylabel("max phi_RR")
    axs[2].plot(t, _c(records, "f_rr"), lw=0.8)
    axs[2].set_ylabel("f_RR [rad/s]")
    axs[2].set_xlabel("t [s]")
    save_figure(fig, out, "fig09_rrs.png", written)

    fig, axs = plt.subplots(3, 1, figsize=(8, 9))  # Fig. 10: the RRS constraints
    for i in (1, 2, 3, 5):  # p2, p3, p4, p6 (003 footnote 7: p1 static, p5 between p4, p6)
        axs[0].plot(pts[:, i, 0], pts[:, i, 1], lw=0.8, label=f"p{i + 1}")
    for y in (P.y_e, P.y_f):
        axs[0].axhline(y, color="k", ls="--", lw=0.8)
    axs[0].set_xlabel("x [m]")
    axs[0].set_ylabel("y [m]")
    axs[0].set_aspect("equal")
    axs[0].legend(fontsize=8)
    axs[1].plot(t, _c(records, "q_norm"), lw=0.8)
    axs[1].axhline(1.0, color="k", ls="--", lw=0.8)
    axs[1].axhline(-1.0, color="k", ls="--", lw=0.8)
    axs[1].set_ylabel("q_norm")
    axs[2].plot(t, _c(records, "beta") - P.beta_max, lw=0.8)
    axs[2].set_ylabel("beta - beta_max [rad]")
    axs[2].set_xlabel("t [s]")
    save_figure(fig, out, "fig10_rrs_constraints.png", written)

    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)  # Fig. 11: SAA
    axs[0].plot(t, _c(records, "lambda_dot"), lw=0.8)
    axs[0].set_ylabel("lambda_dot [rad/s]")
    f = _c(records, "f_sa")
    for k, name in enumerate(("f_SA,W", "f_SA,J")[: f.shape[1]]):
        axs[k + 1].plot(t, f[:, k], lw=0.8)
        axs[k + 1].set_ylabel(name)
    axs[-1].set_xlabel("t [s]")
    save_figure(fig, out, "fig11_saa.png", written)

    fig, axs = plt.subplots(3, 1, figsize=(8, 7), sharex=True)  # Fig. 12: errors and speeds
    axs[0].plot(t, p_star - p, lw=0.8)
    axs[0].legend(["x", "y", "z"], fontsize=8)
    axs[0].set_ylabel("p_ref* - p [m]")
    axs[1].plot(t, np.linalg.norm(_c(records, "pd_meas"), axis=1) / P.pd_max, lw=0.8)
    axs[1].axhline(1.0, color="k", ls="--", lw=0.8)
    axs[1].set_ylabel("||pd|| / pd_max")
    axs[2].plot(t, _c(records, "qd")[:, : len(P.q_mid)], lw=0.8)
    for v in (1.0, -1.0):
        axs[2].axhline(v * max(P.qd_max), color="k", ls="--", lw=0.8)
    axs[2].set_ylabel("qd [rad/s]")
    axs[2].set_xlabel("t [s]")
    save_figure(fig, out, "fig12_speeds.png", written)
    return written


@register_plots("tracking")
def plot_tracking(out: Path, labels: list[str], P: TrackingParams | None = None) -> list[str]:
    """003's figures of the first run in ``out``; the others' paths overlaid in Fig. 8."""
    runs = []
    for label in labels:
        path = Path(out) / f"{label.replace(':', '_')}.runlog.jsonl"
        if path.exists():
            runs.append((label, read_log(path)[1]))
    if not runs:
        return []
    return plots(out, runs[0][1], P, others=runs[1:])
