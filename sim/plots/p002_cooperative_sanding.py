"""Plots of a 002 run folder, after the paper's figures (Figs. 5-8, 10-14, and the cycle of 15).

``plot_sanding(out, labels, params)`` (registered for ``cooperative_sanding``) reads the
run logs of ``out`` (the main run first) and writes:

- ``approach.png`` (Fig. 5a): ``F_z`` and ``C_3z v_n,z``; ``d`` (true, vision); activation.
- ``approach_phase.png`` (Fig. 5b): ``d_dot`` against ``d`` with the bound ``-(d - eps_d)/K_d1``.
- ``orientation.png`` (Figs. 6, 11): roll, pitch against their references from ``n``; yaw.
- ``trajectory.png`` (Figs. 7, 13): the tool path in the panel frame, with the superellipse.
- ``levels.png`` (Figs. 8, 14): the acceleration each level adds (when logged), ``qdd_c``, ``q_c``.
- ``boundary.png`` (Fig. 10): ``phi_b`` and ``sigma_b``; activation.
- ``guidance.png`` (Fig. 12): ``C_3 v_n`` against ``F``: linear x, y, z and angular z.
- ``cycle.png`` (experiment 3): mode, stage and target of the automatic cycle, and ``d``.

Run it on a folder with ``python -m sim.plots.p002_cooperative_sanding DIR [LABEL ...]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim.plots import register_plots  # noqa: E402
from sim.plots.run import save_figure  # noqa: E402
from sim.record import read_log  # noqa: E402
from stc.papers.p002_cooperative_sanding.controller import CooperativeSandingParams  # noqa: E402
from stc.rotations import quat_matrix  # noqa: E402


def _col(records, key):
    rows = [r[key] for r in records if key in r]
    return np.asarray(rows, dtype=float) if len(rows) == len(records) else None


def _stack(n: int, height: float = 2.0):
    fig, axes = plt.subplots(n, 1, figsize=(8, height * n), sharex=True)
    return fig, np.atleast_1d(axes)


@register_plots("cooperative_sanding")
def plot_sanding(
    out: Path, labels: list[str], P: CooperativeSandingParams | None = None
) -> list[str]:
    """Write the figures listed in the module docstring; returns the file names.

    ``P`` (the run's controller parameters, the paper's by default) sets the bounds drawn.
    """
    P = P or CooperativeSandingParams()
    out = Path(out)
    runs = []
    for label in labels:
        path = out / f"{label.replace(':', '_')}.runlog.jsonl"
        if path.exists():
            runs.append((label, read_log(path)[1]))
    if not runs or not runs[0][1] or "phi" not in runs[0][1][0]:
        return []
    label, rec = runs[0]
    t = _col(rec, "t")
    written: list[str] = []
    d_true, d_vis = _col(rec, "x_d_true"), _col(rec, "x_d_vision")
    act, phi = _col(rec, "active"), _col(rec, "phi")
    F, v = _col(rec, "wrench"), _col(rec, "v_n")

    fig, ax = _stack(3)
    ax[0].plot(t, F[:, 2], label="F_z (tool)")
    ax[0].plot(t, P.C3[2] * v[:, 2], label="C_3z v_n,z")
    ax[0].set_ylabel("N")
    ax[1].plot(t, 1e3 * _col(rec, "d"), label=f"d ({label})")
    if d_true is not None:
        ax[1].plot(t, 1e3 * d_true[:, 0], "--", label="d true")
    ax[1].axhline(1e3 * P.eps_d, color="k", lw=0.8, label="eps_d")
    ax[1].set_ylabel("mm")
    ax[2].plot(t, act[:, 0], drawstyle="steps-post")
    ax[2].set_ylabel("pos(phi_d)")
    ax[-1].set_xlabel("t [s]")
    for a in ax[:2]:
        a.legend(fontsize=8)
        a.grid(alpha=0.3)
    save_figure(fig, out, "approach.png", written, grid=False)

    fig, ax = plt.subplots(figsize=(6, 4))
    d, d_dot = _col(rec, "d"), _col(rec, "d_dot")
    ax.plot(1e3 * d, 1e3 * d_dot, lw=0.6, label="d_dot(d)")
    grid = np.linspace(P.eps_d, max(float(d.max()), P.eps_d + 1e-3), 200)
    ax.plot(1e3 * grid, -1e3 * (grid - P.eps_d) / P.K_d1, "r", lw=2, label="-(d - eps_d)/K_d1")
    ax.set_xlabel("d [mm]")
    ax.set_ylabel("d_dot [mm/s]")
    ax.set_xscale("symlog", linthresh=10.0)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save_figure(fig, out, "approach_phase.png", written, grid=False)

    pose, o_ref = _col(rec, "tool_pose"), _col(rec, "o_ref")
    fig, ax = _stack(3)
    for k, name in enumerate(("roll", "pitch")):
        ax[k].plot(t, np.unwrap(o_ref[:, k]), lw=0.8, label="reference (from n)")
        ax[k].plot(t, np.unwrap(pose[:, 3 + k]), lw=1.6, label=name)
        ax[k].set_ylabel(f"{name} [rad]")
        ax[k].legend(fontsize=8)
    ax[2].plot(t, np.unwrap(pose[:, 5]))
    ax[2].set_ylabel("yaw [rad]")
    ax[-1].set_xlabel("t [s]")
    save_figure(fig, out, "orientation.png", written, grid=False)

    panel = _col(rec, "x_panel_pose")
    if panel is not None:
        pairs = zip(pose, panel, strict=True)
        p_w = np.array([quat_matrix(b[3:]).T @ (p[:3] - b[:3]) for p, b in pairs])
        fig = plt.figure(figsize=(6, 6))
        ax3 = fig.add_subplot(projection="3d")
        u, w = np.meshgrid(np.linspace(-np.pi, np.pi, 40), np.linspace(-np.pi / 2, np.pi / 2, 20))
        e = 2.0 / P.m  # superellipsoid |x/W|^m + |y/H|^m + |z/M|^m = 1, parametrised
        sgn = lambda f: np.sign(f) * np.abs(f) ** e  # noqa: E731
        c = np.asarray(P.center)
        X = c[0] + P.W * sgn(np.cos(w)) * sgn(np.cos(u))
        Y = c[1] + P.H * sgn(np.cos(w)) * sgn(np.sin(u))
        Z = c[2] + P.M * sgn(np.sin(w))
        ax3.plot_wireframe(X, Y, Z, color="0.7", lw=0.4)
        ax3.plot(*p_w.T, lw=1.2)
        ax3.scatter(*p_w[0], marker="^", s=40)
        ax3.scatter(*p_w[-1], marker="o", s=40)
        ax3.set_xlabel("x_w [m]")
        ax3.set_ylabel("y_w [m]")
        ax3.set_zlabel("z_w [m]")
        ax3.set_title("tool in the (true) panel frame")
        save_figure(fig, out, "trajectory.png", written, grid=False)

    levels = _col(rec, "qdd_levels")
    fig, ax = _stack(2 if levels is None else 5)  # qdd_c and q_c, after the levels if logged
    k = 0
    if levels is not None:
        for i in range(3):
            ax[i].plot(t, levels[:, i, :], lw=0.7)
            ax[i].set_ylabel(f"level {i + 1} [rad/s2]")
        k = 3
    ax[k].plot(t, _col(rec, "qdd"), lw=0.7)
    ax[k].set_ylabel("qdd_c [rad/s2]")
    ax[k + 1].plot(t, _col(rec, "cmd"), lw=0.7)
    ax[k + 1].set_ylabel("q_c [rad]")
    ax[-1].set_xlabel("t [s]")
    save_figure(fig, out, "levels.png", written, grid=False)

    fig, ax = _stack(2, 2.5)
    ax[0].plot(t, phi[:, 1], label=f"phi_b ({label})")
    ax[0].plot(t, _col(rec, "sigma_b"), label=f"sigma_b ({label})")
    for other, orec in runs[1:]:
        ax[0].plot(_col(orec, "t"), _col(orec, "sigma_b"), lw=0.7, label=f"sigma_b ({other})")
    ax[0].axhline(0.0, color="k", lw=0.8)
    ax[0].set_ylim(-1.2, max(0.2, float(np.max(phi[:, 1])) + 0.05))
    ax[0].legend(fontsize=7)
    ax[1].plot(t, act[:, 1], drawstyle="steps-post")
    ax[1].set_ylabel("pos(phi_b)")
    ax[-1].set_xlabel("t [s]")
    save_figure(fig, out, "boundary.png", written, grid=False)

    fig, ax = _stack(4)
    for a, i, name in zip(ax, (0, 1, 2, 5), ("x", "y", "z", "angular z"), strict=True):
        a.plot(t, P.C3[i] * v[:, i], label="C_3 v_n", color="c")
        a.plot(t, F[:, i], label="F", color="navy", lw=0.8)
        a.set_ylabel(name)
    ax[0].legend(fontsize=8)
    ax[-1].set_xlabel("t [s]")
    save_figure(fig, out, "guidance.png", written, grid=False)

    fig, ax = _stack(3)
    ax[0].plot(t, _col(rec, "mode"), drawstyle="steps-post")
    ax[0].set_ylabel("manual")
    ax[1].plot(t, _col(rec, "stage"), drawstyle="steps-post", label="stage")
    ax[1].plot(t, _col(rec, "target"), drawstyle="steps-post", label="target")
    ax[1].legend(fontsize=8)
    ax[2].plot(t, 1e3 * (d_true[:, 0] if d_true is not None else d))
    if d_vis is not None:
        ax[2].plot(t, 1e3 * d_vis[:, 0], "--", lw=0.7)
    ax[2].set_ylabel("d [mm]")
    ax[-1].set_xlabel("t [s]")
    save_figure(fig, out, "cycle.png", written, grid=False)
    return written


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    print(plot_sanding(folder, sys.argv[2:] or ["pinv", "cascade:daqp", "cascade:daqp:native"]))
