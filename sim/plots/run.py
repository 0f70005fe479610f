"""Plots of a run folder: every run's log overlaid, one figure per kind of signal."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim.record import read_log  # noqa: E402


def save_figure(fig, out: Path, name: str, written: list[str], grid: bool = True) -> None:
    """Grid, tight layout, save as ``out/name`` at 110 dpi, close, and note the file name."""
    if grid:
        for ax in fig.axes:
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    written.append(name)


def _series(records, key):
    rows = [r[key] for r in records if key in r]
    return np.asarray(rows, dtype=float) if rows else None


def plot_runs(out: Path, labels: list[str]) -> list[str]:
    """Write ``joints.png``, ``solve_time.png`` and, when logged, ``force.png`` and
    ``tip_error.png``; returns the file names."""
    runs = []
    for label in labels:
        stem = out / label.replace(":", "_")
        path, timing = Path(f"{stem}.runlog.jsonl"), Path(f"{stem}.timing.jsonl")
        if path.exists():
            records = read_log(path)[1]
            if timing.exists():  # solve times live in the timing log, tick for tick
                for r, tr in zip(records, read_log(timing)[1], strict=False):
                    r.update(tr)
            if records:  # a run aborted before its first tick has nothing to draw
                runs.append((label, records))
    written = []

    def figure(name, key, ylabel, column=None, transform=None, log=False, robust=False):
        fig, ax = plt.subplots(figsize=(8, 3.5))
        drawn = False
        for label, records in runs:
            y = _series(records, key)
            if y is None:
                continue
            t = _series(records, "t")
            if transform is not None:
                y = transform(y)
            elif column is not None:
                y = y[:, column]
            ax.plot(t, y, label=label, lw=1)
            drawn = True
        if not drawn:
            plt.close(fig)
            return
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        if robust:  # a diverged tail must not flatten the rest of the run
            ys = np.concatenate([line.get_ydata() for line in ax.get_lines()])
            lo, hi = np.percentile(ys, [1, 99])
            pad = 0.2 * (hi - lo + 1e-9)
            ax.set_ylim(lo - pad, hi + pad)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)

    figure("force.png", "wrench", "F_z (tool frame) [N]", column=2, robust=True)
    # 000 Figs. 6, 8: the modified constraint phi_z and the switching gain u_z+ = Wbar_z u+
    figure("phi.png", "phi", "phi_z (first SM row)", column=0, robust=True)
    figure("gain.png", "gain", "switching gain, first row", column=0)
    figure("tip_error.png", "tip_error", "tip error [m]")
    figure("solve_time.png", "solve_us", "solve time [us]", log=True)
    if (
        runs and "pose" in runs[0][1][0] and "pose_ref" in runs[0][1][0]
    ):  # 000 Figs. 11-12: the tool path against its reference
        label, records = runs[0]
        pose, ref = _series(records, "pose"), _series(records, "pose_ref")
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="reference")
        ax.plot(pose[:, 0], pose[:, 1], lw=1, label=f"tool ({label})")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "path_xy.png", dpi=110)
        plt.close(fig)
        written.append("path_xy.png")
    if runs:
        label, records = runs[0]
        q, t = _series(records, "q"), _series(records, "t")
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, q, lw=1)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"q [rad] ({label})")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / "joints.png", dpi=110)
        plt.close(fig)
        written.append("joints.png")
    return written
