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
    """Median tick per paper and resolver, the solve's share (same ticks) stacked under it; the
    compiled and same-measurement 000 ticks (no separate solve) as whole bars. Each bar is
    labelled with its median (and tick / solve)."""
    labels = [f"{c['name']} {c['resolver']}" for c in ticks]
    solve = [c.get("solve_median_us", 0.0) for c in ticks]
    whole = [c["median_us"] if "solve_median_us" not in c else 0.0 for c in ticks]
    rest = [max(c["median_us"] - s, 0.0) if "solve_median_us" in c else 0.0
            for c, s in zip(ticks, solve, strict=True)]  # fmt: skip
    y = range(len(ticks))
    ax.barh(y, solve, color="C0", label="solve")
    ax.barh(y, rest, left=solve, color="C1", label="rest of the tick")
    ax.barh(y, whole, color="C2", label="whole tick (compiled / same measurements)")
    for k, c in enumerate(ticks):
        text = f" {c['median_us']:.1f} us"
        if "tick_over_solve" in c:
            text += f" (x{c['tick_over_solve']:.1f})"
        ax.text(c["median_us"], k, text, va="center", fontsize=6)
    ax.set_yticks(list(y), labels, fontsize=6)
    ax.set_xlabel("control tick [us] (median; paper ticks inside their closed loop)")
    ax.legend(fontsize=6, loc="lower right")
    ax.invert_yaxis()
