"""Wall time of `stc run` on the 40 s polishing run (000), and what it leaves in the run folder.

Run from the repository root on the code to time, put first on the path (the script's own
folder would otherwise shadow the checkout with whatever ``stc`` the venv has installed), e.g.
``PYTHONPATH=. python benchmarks/qpbenchmark/time_run.py --out /tmp/t --repeat 2``; alternate
with a checkout of the code before the change (``git archive``) so that both see the same load.
The comparisons are switched off (``[compare]`` empty): the main run alone, as ``stc run`` runs
and records it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import stc
from stc.app.cli import main

CONFIG = "examples/configs/polishing_sawyer.toml"


def one(out: Path, duration: float) -> dict:
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    rc = main(
        [
            "run",
            CONFIG,
            "--set",
            f"scenario.duration_s={duration}",
            "--set",
            "compare.closed_loop=[]",
            "--set",
            "compare.replay=[]",
            "--out",
            str(out),
        ]
    )
    wall = time.perf_counter() - t0
    manifest = json.loads((out / "manifest.json").read_text())
    files = {p.name: p.stat().st_size for p in sorted(out.iterdir()) if p.is_file()}
    return {"rc": rc, "wall_s": wall, "manifest_wall_s": manifest["wall_s"], "files": files}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="/tmp/stc_time_run")
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    print(f"stc from {Path(stc.__file__).parent}", flush=True)
    for i in range(args.repeat):
        r = one(Path(args.out), args.duration)
        h = {k: v for k, v in r["files"].items() if "hierarch" in k}
        print(
            f"run {i}: rc {r['rc']} wall {r['wall_s']:.1f} s "
            f"(manifest {r['manifest_wall_s']:.1f} s)"
            f" hierarchies file: {h or 'none'}",
            flush=True,
        )
