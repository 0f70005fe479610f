"""The plot of a ``bench.json``: the 000 solve per resolver with peers, and the scaling."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_bench(out: Path, data: dict) -> str:
    solve = [c for c in data["cases"] if c["name"] == "solve_000" or c["name"].startswith("tick_")]
    peers = data["peers"]
    labels = [f"{c['name']}\n{c['resolver']}" for c in solve] + [p["name"] for p in peers]
    medians = [c["median_us"] for c in solve] + [p["median_us"] for p in peers]
    p99 = [c["p99_us"] for c in solve] + [p["p99_us"] for p in peers]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5), gridspec_kw={"width_ratios": [3, 2]})
    y = range(len(labels))
    ax1.barh(y, medians, color=["C0"] * len(solve) + ["C3"] * len(peers), label="median")
    ax1.scatter(p99, y, color="k", marker="|", s=80, label="p99")
    ax1.set_yticks(list(y), labels, fontsize=6)
    ax1.set_xscale("log")
    ax1.set_xlabel("time per call [us] (one run)")
    ax1.legend(fontsize=7)
    ax1.invert_yaxis()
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
