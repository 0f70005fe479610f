"""The plot of a ``bench.json``: the 000 solve per resolver with peers, and the scaling."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_bench(out: Path, data: dict) -> str:
    """Five panels: the 000 solve per resolver beside the peers, each paper's control tick
    split into its solve and the rest, the scaling in n; below, the whole stack tick beside
    pink's and mink's (median, p99, worst) and the closed loop's real-time factors."""
    solve = [c for c in data["cases"] if c["name"] == "solve_000"]
    ticks = [c for c in data["cases"] if c["name"].startswith("tick_")]
    peers = data["peers"]
    fig = plt.figure(figsize=(17, 9.5))
    grid = fig.add_gridspec(2, 3, width_ratios=[3, 2, 2], height_ratios=[5, 3.5])
    ax1, ax3, ax2 = (fig.add_subplot(grid[0, i]) for i in range(3))
    _plot_stack_ticks(fig.add_subplot(grid[1, 0:2]), data.get("stack", {}))
    _plot_closed_loop(fig.add_subplot(grid[1, 2]), data.get("closed_loop", {}))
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


def _plot_stack_ticks(ax, stack: dict) -> None:
    """The whole stack tick (targets written, rows, solve) of stc's variants beside pink's and
    mink's on the same states: median bars, p99 and the worst call marked."""
    ticks = [t for t in stack.get("ticks", []) if "tick" in t["name"]]
    if not ticks:
        ax.text(0.5, 0.5, stack.get("not_measured", "stack tick not measured"), ha="center")
        ax.set_axis_off()
        return
    y = list(range(len(ticks)))
    peer = ["pink" in t["name"] or "mink" in t["name"] for t in ticks]
    ax.barh(y, [t["median_us"] for t in ticks], color=["C3" if p else "C0" for p in peer],
            label="median")  # fmt: skip
    ax.scatter([t["p99_us"] for t in ticks], y, color="k", marker="|", s=90, label="p99")
    ax.scatter([t["max_us"] for t in ticks], y, color="k", marker="x", s=20, label="worst")
    for k, t in enumerate(ticks):
        ax.text(t["max_us"] * 1.15, k, f"{t['median_us']:.1f} us", va="center", fontsize=7)
    ax.set_yticks(y, [t["name"] for t in ticks], fontsize=7)
    ax.set_xscale("log")
    config = stack.get("config", {})
    ax.set_xlabel(f"whole stack tick [us]: {config.get('robot', '?')}, "
                  f"{config.get('path', '?')}, interleaved on the same states")  # fmt: skip
    ax.legend(fontsize=7, loc="center right")
    ax.invert_yaxis()


def _plot_closed_loop(ax, loop: dict) -> None:
    """The 000 polishing loop's real-time factors per plant engine and tick, and bare physics."""
    bars = [
        ("python engine, Python tick", loop.get("realtime_factor")),
        ("c engine, Python tick", loop.get("realtime_factor_c")),
        ("c engine, compiled tick", loop.get("realtime_factor_compiled_c")),
        ("bare physics, the same ticks", loop.get("physics_only_factor")),
        ("bare physics, final state at rest", loop.get("physics_only_factor_final_state")),
    ]
    bars = [(k, v) for k, v in bars if v is not None]
    y = list(range(len(bars)))
    colors = ["C0", "C0", "C0", "C2", "C7"][: len(bars)]
    ax.barh(y, [v for _, v in bars], color=colors)
    for k, (_, v) in enumerate(bars):
        ax.text(v, k, f" {v:.1f}x", va="center", fontsize=7)
    ax.set_yticks(y, [k for k, _ in bars], fontsize=7)
    ax.set_xlabel("000 polishing closed loop [x real time]")
    ax.invert_yaxis()
