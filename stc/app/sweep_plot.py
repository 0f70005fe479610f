"""Plots of a sweep: chosen metrics against each swept key, one marker per point."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

#: the metrics worth a figure when a run has them (000's, and the generic ones otherwise)
PREFERRED = ("force_rmse_N", "contact_lost_s", "gain_soft_phase", "tracking_rmse_m",
             "tip_error_rms_m", "solve_us_median")  # fmt: skip


def plot_sweep(out: Path, rows: list[dict], keys: list[str]) -> list[str]:
    ok = [r for r in rows if r["status"] in ("ok", "aborted") and "metrics" in r]
    if not ok or not keys:
        return []
    names = [m for m in PREFERRED if any(m in r["metrics"] for r in ok)][:4]
    written = []
    for metric in names:
        fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.2), squeeze=False)
        for ax, key in zip(axes[0], keys, strict=True):
            values = [r["params"][key] for r in ok if metric in r["metrics"]]
            ys = [r["metrics"][metric] for r in ok if metric in r["metrics"]]
            cats = sorted({str(v) for v in values})
            xs = [cats.index(str(v)) for v in values]
            ax.scatter(xs, ys, alpha=0.7)
            ax.set_xticks(range(len(cats)), cats, rotation=30, fontsize=7)
            ax.set_xlabel(key, fontsize=8)
            ax.set_ylabel(metric, fontsize=8)
            ax.grid(alpha=0.3)
        fig.tight_layout()
        name = f"sweep_{metric}.png"
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        written.append(name)
    return written
