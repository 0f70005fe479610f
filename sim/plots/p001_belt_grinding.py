"""Plots of a 001 run (``belt_grinding`` controller or the ODE plant), after 001 Figs. 14-20, 28-34.

``plot_grinding(out, labels)`` has the signature of :func:`sim.plots.run.plot_runs` and reads the
first run's log and metrics in ``out``; ``plot_passes(out, traces, table, ...)`` draws the figures
from per-pass time series (the ODE example calls it directly):

- ``passes_force.png``: the normal force of iterations 0, 2, 4, 6, 8, 10 (001 Figs. 14-19, 28-33);
- ``passes_error_stats.png``: mean, standard deviation and variance of ``|f_x - f_xd|`` and the
  steady peak-to-peak per pass (001 Tables 1 and 3, Figs. 20 and 34);
- ``passes_offset.png``: the offset ``Delta a_p`` and the learned term ``sigma_hat`` per pass.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim.plots import register_plots  # noqa: E402
from sim.plots.run import save_figure  # noqa: E402
from sim.record import read_log  # noqa: E402
from stc.papers.p001_belt_grinding.passes import PHASES  # noqa: E402

SHOWN = (0, 2, 4, 6, 8, 10)  # the iterations 001 plots


def pass_traces(records: list[dict], Ts: float) -> dict[int, dict[str, np.ndarray]]:
    """Per pass (index >= 0), the grind's series: time since the grind began, forces, offset."""
    grind = PHASES.index("grind")
    out: dict[int, dict[str, list]] = {}
    for r in records:
        i = int(r.get("pass", -1))
        if i < 0 or r.get("phase") != grind:
            continue
        d = out.setdefault(i, {"t": [], "force": [], "force_true": [], "offset": [], "sigma": []})
        d["t"].append(r["k"] * Ts)
        d["force"].append(r["f_n"])
        d["force_true"].append(r["x_force_normal"][0])
        d["offset"].append(r["offset_m"])
        d["sigma"].append(r["sigma_hat"])
    return {i: {k: np.asarray(v, dtype=float) for k, v in d.items()} for i, d in out.items()}


def plot_passes(
    out: Path, traces: dict[int, dict], table: dict[str, list], f_xd: float, title: str
) -> list[str]:
    """The three figures of the module docstring; returns the file names written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    shown = [i for i in SHOWN if i in traces] or sorted(traces)[:6]
    if shown:
        fig, axes = plt.subplots(len(shown), 1, figsize=(8, 1.7 * len(shown) + 0.6), sharex=True)
        for ax, i in zip(np.atleast_1d(axes), shown, strict=False):
            d = traces[i]
            ax.plot(d["t"], d["force"], lw=0.6, label="f_x (sensor, eq. 6)")
            ax.plot(d["t"], d["force_true"], lw=0.8, alpha=0.8, label="true F_n")
            ax.axhline(f_xd, color="k", ls="--", lw=0.8)
            ax.set_ylim(0.0, 2.0 * f_xd)
            ax.set_ylabel(f"it. {i} [N]")
        np.atleast_1d(axes)[0].set_title(title, fontsize=9)
        np.atleast_1d(axes)[0].legend(fontsize=7, loc="lower right")
        np.atleast_1d(axes)[-1].set_xlabel("time in the pass [s]")
        save_figure(fig, out, "passes_force.png", written)
    if table.get("mean"):
        it = np.arange(len(table["mean"]))
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.5))
        for key, label in (("mean", "mean"), ("std", "standard deviation"), ("var", "variance")):
            ax.plot(it, table[key], "o-", ms=3, label=label)
        ax.set_xlabel("iteration")
        ax.set_ylabel("|f_x - f_xd| [N, N^2]")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=8)
        bx.bar(it, table["p2p"], color="tab:gray")
        bx.set_xlabel("iteration")
        bx.set_ylabel("steady peak-to-peak [N]")
        save_figure(fig, out, "passes_error_stats.png", written)
    if traces:
        fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        cmap = plt.get_cmap("viridis")
        last = max(traces)
        for i in sorted(traces):
            c = cmap(i / max(last, 1))
            ax.plot(traces[i]["t"], 1e3 * traces[i]["offset"], lw=0.7, color=c)
            bx.plot(traces[i]["t"], traces[i]["sigma"], lw=0.7, color=c, label=f"{i}")
        ax.set_ylabel("offset Delta a_p [mm]")
        bx.set_ylabel("sigma_hat applied [mm]")
        bx.set_xlabel("time in the pass [s]")
        bx.legend(fontsize=6, ncol=6, title="iteration", title_fontsize=7)
        save_figure(fig, out, "passes_offset.png", written)
    return written


@register_plots("belt_grinding")
def plot_grinding(out: Path, labels: list[str], params=None) -> list[str]:
    """Read the first run of ``labels`` in ``out`` and draw its pass figures."""
    out = Path(out)
    stem = out / labels[0].replace(":", "_")
    log, metrics = Path(f"{stem}.runlog.jsonl"), Path(f"{stem}.metrics.json")
    if not log.exists():
        return []
    header, records = read_log(log)
    m = json.loads(metrics.read_text()) if metrics.exists() else {}
    table = {
        "mean": m.get("mean_abs_error_N", []),
        "std": m.get("std_abs_error_N", []),
        "var": m.get("var_abs_error_N2", []),
        "p2p": m.get("p2p_steady_N", []),
    }
    f_xd = float(m.get("f_xd_N", 20.0))
    title = f"001 belt grinding, {m.get('workpiece_gains', '?')} ({labels[0]})"
    return plot_passes(out, pass_traces(records, float(header.get("Ts", 1e-3))), table, f_xd, title)
