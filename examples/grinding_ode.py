"""001 on its own dynamic model (eq. 14, ``sim.grinding_model``): the readings side by side.

Runs the force law of 001 (eq. 18, 22-24, ``stc.papers.p001_belt_grinding.law``) for 11 identical
passes (iteration 0 and 10 iterations) on the fast ODE plant, for the plane and the curved
workpiece, with learning and without (the non-iterative baseline), for the config's reading and for
each alternative reading of the paper (docs/reproduction_001.md). The law, the gains, the path and
the curved profile come from the same config file as the MuJoCo run, so the two plants see the same
controller. Writes ``results.json`` (per variant and workpiece: the per-pass figures and the
reductions), prints the table, and draws the pass figures of the config's reading
(``sim.plots.p001_belt_grinding``) under ``<out>/<workpiece>/``.

Usage::

    python examples/grinding_ode.py --out out/001_ode
    python examples/grinding_ode.py --variants paper,absolute --passes 3 --grind-s 2.0 --quiet
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # stc, when run from anywhere

from sim.grinding_model import (  # noqa: E402
    GrindingModelParams,
    GrindingODE,
    PassGeometry,
    simulate_passes,
)
from stc.atomic import write_json_atomic  # noqa: E402
from stc.config import build_dataclass, load_config  # noqa: E402
from stc.papers.p001_belt_grinding.controller import BeltGrindingParams  # noqa: E402
from stc.papers.p001_belt_grinding.law import SlidingModeILC  # noqa: E402
from stc.papers.p001_belt_grinding.pass_metrics import PAPER_REDUCTIONS_PCT, summarize  # noqa: E402

CONFIG = Path(__file__).resolve().parent / "configs" / "grinding_belt.toml"
#: name -> changes to [controller.law]; "paper" is the config's own reading
VARIANTS = {
    "paper": {},
    "absolute": {"offset": "absolute"},
    "updated": {"learned_term": "updated"},
    "per_second": {"derivative_unit_s": 1.0},
    "per_second_1ms": {"derivative_unit_s": 1.0, "offset": "absolute", "output_period_s": 1e-3},
    "filter_2hz": {"filter_hz": 2.0},
    "filter_10hz": {"filter_hz": 10.0},
    "raw_50hz": {"filter_hz": 50.0},
}
WORKPIECES = ("plane", "curved")


def setup(config: Path, overrides=()) -> tuple[BeltGrindingParams, dict]:
    """The controller's parameters and the scene table of ``config``."""
    cfg = load_config(config, overrides)
    return build_dataclass(BeltGrindingParams, cfg.controller, "controller"), cfg.scene


def run_case(params, scene: dict, workpiece: str, law_changes: dict, learning: bool, args):
    """One variant on one workpiece: ``(summary, stats, traces)``."""
    gains = params.plane if workpiece == "plane" else params.curved
    law = dataclasses.replace(params.law, **law_changes, learning=learning)
    path = params.path
    duration = args.grind_s if args.grind_s else path.grind_s
    Ts = 1e-3  # 001 section 5.1, as the MuJoCo run
    profile = scene.get("profile") if workpiece == "curved" else None
    if workpiece == "curved" and profile is None:
        raise SystemExit("the curved workpiece needs [scene] profile in the config")
    geometry = PassGeometry(
        feed_speed=path.feed_speed,
        s_start=-path.pass_from_m,
        profile=tuple(tuple(p) for p in profile) if profile else None,
    )
    model = GrindingModelParams(noise_std=float(scene.get("sensor_noise_std", 0.1)))
    ilc = SlidingModeILC(gains, law, Ts, int(round(duration / Ts)) + 1)
    stats, traces = simulate_passes(
        ilc,
        GrindingODE(model, Ts),
        geometry,
        path.planned_depth_m,
        duration,
        args.passes,
        params.steady_after_s,
        keep=range(args.passes),
    )
    summary = summarize(stats)
    summary["offset_saturated"] = ilc.saturated
    return summary, stats, traces


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=CONFIG)
    ap.add_argument("--set", action="append", default=[], help="override a config key=value")
    ap.add_argument("--out", type=Path, default=Path("out/001_ode"))
    ap.add_argument("--variants", default="all", help=f"comma list of {list(VARIANTS)}")
    ap.add_argument("--workpieces", default="plane,curved")
    ap.add_argument("--passes", type=int, default=11)
    ap.add_argument("--grind-s", type=float, default=0.0, help="shorter passes (tests)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    names = list(VARIANTS) if args.variants == "all" else args.variants.split(",")
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        ap.error(f"unknown variants {unknown}; valid: {list(VARIANTS)}")
    params, scene = setup(args.config, args.set)
    args.out.mkdir(parents=True, exist_ok=True)
    results: dict = {"config": str(args.config), "passes": args.passes, "cases": {}}
    started = time.perf_counter()
    for wp in args.workpieces.split(","):
        for name in names:
            for learning in (True, False):
                summary, _, traces = run_case(params, scene, wp, VARIANTS[name], learning, args)
                key = f"{wp}/{name}/{'learning' if learning else 'baseline'}"
                results["cases"][key] = summary
                if not args.quiet:
                    m = summary["mean_abs_error_N"]
                    print(
                        f"{key:34s} mean {m[0]:7.3f} -> {m[-1]:7.3f} N  reductions "
                        f"{summary['reduction_mean_pct']:6.1f} {summary['reduction_std_pct']:6.1f}"
                        f" {summary['reduction_var_pct']:6.1f} %  p2p "
                        f"{summary['p2p_steady_N_first']:6.2f} -> "
                        f"{summary['p2p_steady_N_last']:6.2f} N  sat {summary['offset_saturated']}"
                    )
                if name == "paper" and learning and not args.no_plots:
                    from sim.plots.p001_belt_grinding import plot_passes

                    table = {
                        "mean": summary["mean_abs_error_N"],
                        "std": summary["std_abs_error_N"],
                        "var": summary["var_abs_error_N2"],
                        "p2p": summary["p2p_steady_N"],
                    }
                    for d in traces.values():
                        d["sigma"] = d.pop("sigma_hat")
                    plot_passes(
                        args.out / wp, traces, table, params.law.f_xd, f"001 ODE plant, {wp}"
                    )
        results["paper_reductions_pct"] = PAPER_REDUCTIONS_PCT
    results["wall_s"] = time.perf_counter() - started
    write_json_atomic(args.out / "results.json", results)
    if not args.quiet:
        print(f"wrote {args.out / 'results.json'} ({results['wall_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
