"""The Panda presses 10 N on a compliant plate while tracing a circle, solved by pinv and cascade.

The stack is ``examples/configs/stack_panda.toml`` (ForceTask, FrameTask on a circle,
PostureTask); this script runs it in closed loop on the MuJoCo plant twice, once with the
recursive pseudoinverse and once with cascaded QPs, through the Python API that ``stc run``
uses, and prints each run's force and tracking figures and how far apart the two runs are::

    python examples/stack_press_circle.py --duration 15 --backend daqp
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # stc, solvers and sim, when run from anywhere

from sim.loop import run_loop  # noqa: E402
from sim.record import RunLog, read_log  # noqa: E402
from stc.app.build import build_closed_loop  # noqa: E402
from stc.config import load_config, resolver_from_spec  # noqa: E402

CONFIG = ROOT / "examples" / "configs" / "stack_panda.toml"


def run(cfg, spec: str, out: Path) -> tuple[dict, list[dict]]:
    """One closed loop with the resolver ``spec``; its metrics and tick records."""
    plant, controller, _, safety = build_closed_loop(cfg, resolver_from_spec(spec, 1e-2))
    path = out / f"{spec.replace(':', '_')}.runlog.jsonl"
    with RunLog(path, {"resolver": spec}) as log:
        run_loop(plant, controller, cfg.scenario.duration_s, log, safety=safety)
    records = read_log(path)[1]
    return controller.metrics(records), records


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=15.0, help="simulated s (default 15)")
    ap.add_argument("--backend", default="daqp", help="cascade QP backend (default daqp)")
    ap.add_argument("--out", default=None, help="folder for the tick logs (default: a temp one)")
    args = ap.parse_args(argv)
    cfg = load_config(CONFIG, [f"scenario.duration_s={args.duration}"])
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        out.mkdir(parents=True, exist_ok=True)
        results = {spec: run(cfg, spec, out) for spec in ("pinv", f"cascade:{args.backend}")}
    for spec, (m, _) in results.items():
        print(
            f"{spec:14s} force at the end {m['force_final_N']:7.2f} N (target "
            f"{m['force_target_N']:.0f}), rmse {m['force_rmse_N']:.2f} N, contact lost "
            f"{m['contact_lost_s']:.2f} s, tracking rmse {m['tracking_rmse_m'] * 1e3:.2f} mm"
        )
    (_, a), (_, b) = results.values()
    gap = max(float(np.abs(np.subtract(x["q"], y["q"])).max()) for x, y in zip(a, b, strict=True))
    print(f"largest joint difference between the two closed loops: {gap:.1e} rad")
    return {"metrics": {k: v[0] for k, v in results.items()}, "max_q_difference": gap}


if __name__ == "__main__":
    main()
