"""The plot of a ``bench.json``: the 000 solve per resolver with peers, and the scaling."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_bench(out: Path, data: dict) -> str:
    """Three panels: the 000 solve per resolver beside the peers, each paper's control tick
    split into its solve and the rest, and the scaling in n."""
    solve = [c for c in data["cases"] if c["name"] == "solve_000"]
    ticks = [c for c in data["cases"] if c["name"].startswith("tick_")]
    peers = data["peers"]
    fig, (ax1, ax3, ax2) = plt.subplots(
        1, 3, figsize=(17, 5), gridspec_kw={"width_ratios": [3, 2, 2]}
    )
    labels = [c["resolver"] for c in solve] + [p["name"] for p in peers]
    medians = [c["median_us"] for c in solve] + [p["median_us"] for p in peers]
    p99 = [c["p99_us"] for c in solve] + [p["p99_us"] for p in peers]
    y = range(len(labels))
    ax1.barh(y, medians, color=["C0"] * len(solve) + ["C3"] * len(peers), label="median")
    ax1.scatter(p99, y, color="k", marker="|", s=80, label="p99")
    ax1.set_yticks(list(y), labels, fontsize=6)
    ax1.set_xscale("log")
    ax1.set_xlabel("000-shaped solve, 7 DOF, 3 levels [us] (one run)")
    ax1.legend(fontsize=7)
    ax1.invert_yaxis()
    _plot_ticks(ax3, ticks)
    for (name, slope), style in zip(data["scaling_exponent"].items(), "ox^sdv", strict=False):
        resolver, levels = name.split("/")
        pts = [
            (c["n"], c["median_us"])
            for c in data["cases"]
            if c["name"] == "scaling"
            and c["resolver"] == resolver
            and f"levels={c['levels']}" == levels
        ]
        ax2.plot(*zip(*pts, strict=True), marker=style, label=f"{name} (n^{slope:.2f})")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("variables n")
    ax2.set_ylabel("median solve [us]")
    ax2.legend(fontsize=6)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "bench.png", dpi=110)
    plt.close(fig)
    return "bench.png"


def _plot_ticks(ax, ticks: list[dict]) -> None:
    """Median tick per paper and resolver, the solve's share (same ticks) stacked under it."""
    labels = [f"{c['name']} {c['resolver']}" for c in ticks]
    solve = [c.get("solve_median_us", 0.0) if c["resolver"] != "compiled:c" else c["median_us"]
             for c in ticks]  # fmt: skip
    rest = [max(c["median_us"] - s, 0.0) for c, s in zip(ticks, solve, strict=True)]
    y = range(len(ticks))
    ax.barh(y, solve, color="C0", label="solve")
    ax.barh(y, rest, left=solve, color="C1", label="rest of the tick")
    ax.set_yticks(list(y), labels, fontsize=6)
    ax.set_xlabel("control tick in its closed loop [us] (median)")
    ax.legend(fontsize=7)
    ax.invert_yaxis()
