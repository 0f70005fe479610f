"""The ``stc`` command: ``stc backends | equiv | run | bench | design | sweep | export | report |
render``.

This is the application entry point, the one module of ``stc`` that wires in ``solvers`` (and,
later, ``sim``); it imports them lazily so that ``stc --help`` stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from stc.app.outdir import locked, out_dir
from stc.atomic import write_json_atomic
from stc.errors import ConfigError, Interrupted, StcError


def _out(path: str):
    """``--out`` checked (writable, room, not empty) and locked for the whole command."""
    return locked(out_dir(path))


def cmd_backends(args) -> int:
    from solvers import qp

    data: dict[str, Any] = {"available": qp.available(), "missing": qp.missing()}
    here = set(qp.available(experimental=True))
    data["experimental"] = {k: v for k, v in qp.EXPERIMENTAL.items() if k in here}
    for name in data["available"]:
        print(f"  {name}")
    from solvers.registry import compiled_cascades

    data["compiled_cascades"] = compiled_cascades()
    for name in data["compiled_cascades"]:
        print(f"  {name:24s} compiled cascade (reduced form only; backend = {name!r})")
    for name, why in data["experimental"].items():
        print(f"  {name:24s} experimental, not certified: {why}")
    for name, extra in data["missing"].items():
        print(f"  {name:24s} missing (pip install {extra})")
    with _out(args.out) as out:
        write_json_atomic(out / "backends.json", data)
    return 0


def cmd_equiv(args) -> int:
    from stc.config import load_config

    cfg = load_config(args.config, args.set)
    with _out(args.out) as out:
        return _equiv(args, cfg, out)


def _equiv(args, cfg, out: Path) -> int:
    from solvers.equivalence import format_table, passes, run_equivalence
    from stc.app.progress import Progress

    # the command line's values pass the config's own checks (draws >= 1, seed >= 0, tolerance
    # finite in [0, 1]: a check with no draw or an infinite tolerance cannot fail)
    given = {"draws": args.draws, "seed": args.seed, "tolerance": args.tolerance}
    equiv = dataclasses.replace(cfg.equiv, **{k: v for k, v in given.items() if v is not None})
    equiv.validate()
    draws, seed, tol = equiv.draws, equiv.seed, equiv.tolerance
    forms = ("reduced", "frozen") if args.form == "both" else (args.form,)
    if args.closed_loop or cfg.stack:
        return _equiv_closed_loop(args, cfg, out, forms, tol)
    with Progress("equiv") as bar:
        results = run_equivalence(
            draws=draws,
            seed=seed,
            rtol=cfg.resolver.rtol,
            backends=args.backend or None,
            forms=forms,
            progress=bar,
            profile=args.profile,
        )
    print(format_table(results, tol))
    ok = all(passes(e, tol) for e in results.values())
    data = {
        "tolerance": tol,
        "seed": seed,
        "rtol": cfg.resolver.rtol,
        "profile": args.profile,
        "backends": results,
    }
    write_json_atomic(out / "equiv.json", data)
    verdict = "all agree" if ok else "DISAGREEMENT"
    checked = sum("skipped" not in e for e in results.values())
    print(f"{checked} resolvers, profile {args.profile}, tolerance {tol:.0e}: {verdict}")
    return 0 if ok else 1


def _equiv_closed_loop(args, cfg, out: Path, forms, tol: float) -> int:
    """The config's closed loop once, every tick replayed through every backend."""
    from solvers.equivalence import format_table, passes
    from stc.app.equiv_loop import closed_loop_equivalence
    from stc.app.progress import Progress

    with Progress("closed loop") as bar, Progress("replay") as replays:
        results, run = closed_loop_equivalence(
            cfg, args.backend or None, forms, progress=bar, replay_progress=replays
        )
    print(format_table(results, tol))
    ok = all(passes(e, tol) for e in results.values())
    data = {"tolerance": tol, "rtol": cfg.resolver.rtol, "closed_loop": run, "backends": results}
    write_json_atomic(out / "equiv.json", data)
    verdict = "all agree" if ok else "DISAGREEMENT"
    print(
        f"{len(results)} resolvers on {run['ticks']} ticks of {run['scenario']}/"
        f"{run['controller']} (reference {run['reference']}), tolerance {tol:.0e}: {verdict}"
    )
    return 0 if ok else 1


def cmd_run(args) -> int:
    from stc.app.experiment import metrics_table, run_experiment
    from stc.app.progress import Progress
    from stc.config import load_config

    cfg = load_config(args.config, args.set)
    bars: list[Progress] = []

    def bar(label: str) -> Progress:
        bars.append(Progress(label))
        return bars[-1]

    with _out(args.out) as out:
        try:
            metrics = run_experiment(cfg, out, progress_factory=bar, force=args.force)
        finally:
            for b in bars:  # a run that aborts stops its bar here
                b.close()
    labels = [cfg.resolver.label, *cfg.compare.closed_loop]
    print(metrics_table(metrics, labels))
    print(f"wrote {out / 'metrics.json'}, logs, plots and manifest.json")
    print(f"one page of it all: stc report {out}  (a video: stc render {out})")
    if metrics.get("aborted"):
        print(f"run aborted: {metrics['aborted']}", file=sys.stderr)
        return 1
    return 0


def cmd_bench(args) -> int:
    from stc.app.bench.run import run_bench

    if args.config is not None:
        return _bench_config(args)
    with _out(args.out) as out:
        data = run_bench(out, quick=args.quick)
    nan = float("nan")
    head = f"{'case':10s} {'resolver':28s} {'n':>3s} {'lv':>3s} {'median_us':>10s} {'p99_us':>9s}"
    print(head + f" {'best_rep':>9s}")  # best_rep: the quietest repeat's median
    for c in data["cases"]:
        print(
            f"{c['name']:10s} {c['resolver']:28s} {c['n']:3d} {c['levels']:3d} "
            f"{c['median_us']:10.1f} {c['p99_us']:9.1f} {c.get('best_repeat_us', nan):9.1f}"
        )
    for p in data["peers"]:
        print(
            f"{'peer':10s} {p['name']:36s} {p['median_us']:10.1f} {p['p99_us']:9.1f} "
            f"{p.get('best_repeat_us', nan):9.1f}"
        )
    from stc.app.bench.targets import table

    print(table(data["targets"]))
    print(f"wrote {out / 'bench.json'} and {out / data['plot']} in {data['wall_s']:.0f} s")
    return 0


def _bench_config(args) -> int:
    """`stc bench --config CFG`: that config's stack, solve and tick, and the peers."""
    from stc.app.bench.stack import run_stack_bench
    from stc.config import load_config

    cfg = load_config(args.config, args.set)
    with _out(args.out) as out:
        data = run_stack_bench(cfg, out, quick=args.quick)
    nan = float("nan")
    print(f"{'case':12s} {'resolver':36s} {'median_us':>10s} {'p99_us':>9s} {'best_rep':>9s}")
    for c in data["cases"] + data["peers"]:
        name = c["name"] if c in data["cases"] else "peer"
        print(
            f"{name:12s} {c.get('resolver', c['name']):36s} {c['median_us']:10.1f} "
            f"{c['p99_us']:9.1f} {c.get('best_repeat_us', nan):9.1f}"
        )
    if data["peers_skipped"]:
        print(f"peers not timed: {data['peers_skipped']}")
    print(f"wrote {out / 'bench.json'} in {data['wall_s']:.0f} s")
    return 0


def cmd_design(args) -> int:
    from stc.design import check_000, check_002, design_000

    d = design_000(args.Ts, args.filter_hz, args.robot_hz)
    print(f"# 000 section 6.2 from Ts = {args.Ts:g} s: f_SM = {d.bandwidths['f_SM']:.4g} Hz")
    for w in d.warnings:
        print(f"# WARNING: {w}")
    print(d.toml())
    paper = {"Kc": [0.15] * 3, "K_Tp": 3.0, "K_Tv": 5.0, "K3p": 1.0, "K3v": 3.0}
    notes = check_000(paper, 0.02)
    print(
        "# 000's own values (Ts = 0.02): "
        + ("; ".join(notes) if notes else "within 25 % of the rules")
    )
    d2 = check_002(args.Ts, 2.5, 1.6, 1.5, 1.8, 10.0, 70.0, 2.0, 4.2)
    print(
        f"# 002 section 4.2 at Ts = {args.Ts:g} s (its section 5.2 values): f_SMC = "
        f"{d2.bandwidths['f_SMC']:.4g} Hz"
    )
    for k, v in d2.bandwidths.items():
        if k != "f_SMC":
            print(f"#   {k:18s} {v:7.3g} rad/s")
    for w in d2.warnings:
        print(f"# WARNING: {w}")
    if args.out is not None:
        with _out(args.out) as out:
            write_json_atomic(
                out / "design.json",
                {
                    "000": {"values": d.values, "bandwidths": d.bandwidths, "warnings": d.warnings},
                    "000_paper_check": notes,
                    "002": {"bandwidths": d2.bandwidths, "warnings": d2.warnings},
                },
            )
    return 0


def cmd_sweep(args) -> int:
    from stc.app.sweep import run_sweep

    with _out(args.out) as out:
        s = run_sweep(
            Path(args.sweep), out, scheduler=args.scheduler, workers=args.workers, force=args.force
        )
    print(
        f"{s['points']} points: {s['executed']} run now, {s['reused']} reused, "
        f"{s['failed']} failed; wrote {out / s['table']} and {len(s['plots'])} plots"
    )
    for f in s["failures"]:
        print(f"stc: point {f['id']} {f['params']}: {f['status']}: {f['error']}", file=sys.stderr)
    if s["failed"] and not args.allow_partial:  # a partial sweep is not a result by default
        print(
            f"stc: error: {s['failed']} of {s['points']} points failed (see {out / s['table']}); "
            "--allow-partial accepts a partial sweep",
            file=sys.stderr,
        )
        return 1
    return 0


def cmd_export(args) -> int:
    from stc.app.export import check, default_out, export_run

    _, formats = check(args.run_dir, args.format)  # typed errors before --out is made
    tables = [f for f in formats if f != "qpbenchmark"]
    with _out(args.out or str(default_out(args.run_dir))) as out:
        written = export_run(args.run_dir, out, tables) if tables else []
        for path in written:
            print(f"wrote {path}")
        if "qpbenchmark" in formats:
            _export_qpbenchmark(args, out / "qpbenchmark")
    return 0


def _export_qpbenchmark(args, out: Path) -> None:
    """The run's level QPs, as the cascade poses them, as a qpbenchmark test set in ``out``."""
    from stc.app.progress import Progress
    from stc.app.qpbench import export_qpbenchmark

    with Progress("qpbenchmark") as bar:
        s = export_qpbenchmark(
            Path(args.run_dir),
            out,
            backend=args.backend,
            form=args.form,
            qp_native=True if args.native else None,
            every=args.every,
            module=args.module,
            progress=bar,
        )
    print(
        f"{s['qps_posed']} QPs over {s['ticks_posed']} of {s['ticks']} ticks, "
        f"{s['problems']} distinct ({s['duplicates']} duplicates); "
        f"per level {s['problems_per_level']}"
    )
    print(f"wrote {out / 'problems'}, {out / s['module']}; run: python {out / s['module']} run")


def cmd_report(args) -> int:
    from stc.app.report import write_report

    run_dir = Path(args.run_dir)
    if not (run_dir / "manifest.json").is_file():
        raise ConfigError("RUN_DIR", f"{args.run_dir!r} is not a `stc run` folder (no manifest)")
    tol = args.tolerance
    if tol is not None and not (math.isfinite(tol) and 0 <= tol <= 1):
        raise ConfigError("--tolerance", f"must be a finite number in [0, 1], got {tol!r}")
    if args.out is None:  # into the run folder: not while a command writes it
        with locked(run_dir):
            path = write_report(run_dir, None, tol)
    else:
        path = write_report(run_dir, Path(args.out), tol)
    print(f"wrote {path}")
    return 0


def cmd_render(args) -> int:
    from stc.app.progress import Progress
    from stc.app.render import render_run

    run_dir = Path(args.run_dir)
    if not (run_dir / "manifest.json").is_file():
        raise ConfigError("RUN_DIR", f"{args.run_dir!r} is not a `stc run` folder (no manifest)")
    out = None if args.out is None else Path(args.out)
    options = dict(label=args.label, fps=args.fps, width=args.width, height=args.height)
    into_folder = contextlib.nullcontext() if out is not None else locked(run_dir)
    with Progress("render") as progress, into_folder:
        r = render_run(run_dir, out=out, camera=args.camera, progress=progress, **options)
    print(f"wrote {r['path']}: {r['frames']} frames, {r['seconds']:.2f} s at {r['fps']:g} fps")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from stc import __version__

    p = argparse.ArgumentParser(prog="stc", description="sliding-mode task control")
    p.add_argument("--version", action="version", version=f"stc {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    b = sub.add_parser("backends", help="list the QP backends available on this machine")
    b.add_argument("--out", default="out", help="folder for backends.json")
    b.set_defaults(func=cmd_backends)

    e = sub.add_parser("equiv", help="cross-validate every cascade backend against pinv")
    e.add_argument("--draws", type=int, default=None, help="random hierarchies (default 200)")
    e.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    e.add_argument("--tolerance", type=float, default=None, help="max relative disagreement")
    e.add_argument("--backend", action="append", help="only this backend (repeatable)")
    e.add_argument(
        "--form", choices=("reduced", "frozen", "both"), default="reduced", help="cascade form"
    )
    e.add_argument(
        "--profile",
        choices=("default", "scaled", "inequality"),
        default="default",
        help="the draws: default (five kinds of trouble), scaled (the same, each level x 10^k, "
        "k in [-12, 12]), inequality (inequality rows at several levels, rank-deficient and "
        "linked levels, duplicate rows, boxes)",
    )
    e.add_argument(
        "--config",
        default=None,
        help="a TOML config ([resolver] rtol, [equiv]); a config with a [stack] (or any, with "
        "--closed-loop) is run once in closed loop and its ticks are the draws",
    )
    e.add_argument(
        "--closed-loop",
        action="store_true",
        help="replay every tick of the config's closed loop instead of random draws",
    )
    e.add_argument("--set", action="append", default=[], help="override a config key=value")
    e.add_argument("--out", default="out", help="folder for equiv.json")
    e.set_defaults(func=cmd_equiv)

    r = sub.add_parser("run", help="run a MuJoCo scenario in closed loop (both formulations)")
    r.add_argument("config", help="a TOML config, e.g. examples/configs/polishing_sawyer.toml")
    r.add_argument("--set", action="append", default=[], help="override a config key=value")
    r.add_argument("--out", default="out", help="folder for metrics.json, logs and plots")
    r.add_argument("--force", action="store_true", help="rerun everything, reuse nothing")
    r.set_defaults(func=cmd_run)

    bn = sub.add_parser("bench", help="solver latency, control ticks, scaling and peers")
    bn.add_argument("--quick", action="store_true", help="fewer backends and calls (~5 s)")
    bn.add_argument("--out", default="out", help="folder for bench.json and bench.png")
    bn.add_argument(
        "--config",
        default=None,
        help="time this config's stack (solve and tick per resolver, pink and mink where they "
        "can pose it) instead of the built-in cases",
    )
    bn.add_argument("--set", action="append", default=[], help="override a config key=value")
    bn.set_defaults(func=cmd_bench)

    d = sub.add_parser("design", help="gains from 000 section 6 / 002 section 4.2 guidelines")
    d.add_argument("--Ts", type=float, required=True, help="control period, s")
    d.add_argument("--filter-hz", type=float, default=73.0, help="sensor filter bandwidth")
    d.add_argument("--robot-hz", type=float, default=30.0, help="robot controller bandwidth")
    d.add_argument("--out", default=None, help="also write design.json here")
    d.set_defaults(func=cmd_design)

    sw = sub.add_parser("sweep", help="closed-loop runs over a grid or random design, on Dask")
    sw.add_argument("sweep", help="a sweep file, e.g. examples/sweeps/asg_000.toml")
    sw.add_argument(
        "--scheduler", default=None, help="a Dask scheduler address (default: a LocalCluster)"
    )
    sw.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    sw.add_argument("--out", default="out", help="folder for points/, sweep.csv and plots")
    sw.add_argument("--force", action="store_true", help="rerun every point, reuse nothing")
    sw.add_argument(
        "--allow-partial", action="store_true", help="exit 0 even if some points failed"
    )
    sw.set_defaults(func=cmd_sweep)

    ex = sub.add_parser("export", help="a run folder's logs as Parquet, CSV or MCAP (Foxglove)")
    ex.add_argument("run_dir", help="a run folder of 'stc run' (its *.runlog.jsonl)")
    ex.add_argument(
        "--format", action="append", required=True, help="parquet, csv, mcap, qpbenchmark (repeat)"
    )
    ex.add_argument("--out", default=None, help="folder for the files (default RUN_DIR/export)")
    q = ex.add_argument_group("qpbenchmark", "the run's level QPs as a qpbenchmark test set")
    q.add_argument("--backend", default=None, help="backend answering the cascade (daqp)")
    q.add_argument("--form", choices=("reduced", "frozen"), default=None, help="cascade form")
    q.add_argument("--native", action="store_true", help="the QP-native variant's QPs")
    q.add_argument("--every", type=int, default=1, help="only every k-th tick's QPs (1)")
    q.add_argument("--module", default=None, help="test-set module name (stc_<scenario>)")
    ex.set_defaults(func=cmd_export)

    rp = sub.add_parser("report", help="one self-contained HTML page of a `stc run` folder")
    rp.add_argument("run_dir", help="a folder written by `stc run --out`")
    rp.add_argument("--out", default=None, help="the HTML file (default RUN_DIR/report.html)")
    rp.add_argument(
        "--tolerance", type=float, default=None, help="replay pass mark (default equiv.tolerance)"
    )
    rp.set_defaults(func=cmd_report)

    rn = sub.add_parser("render", help="an MP4 of a `stc run` from its tick log (offscreen GL)")
    rn.add_argument("run_dir", help="a folder written by `stc run --out`")
    rn.add_argument("--label", default=None, help="which run, e.g. cascade:daqp (default: main)")
    rn.add_argument("--fps", type=float, default=30.0, help="frames per second of the video")
    rn.add_argument("--width", type=int, default=640, help="pixels (even)")
    rn.add_argument("--height", type=int, default=480, help="pixels (even)")
    rn.add_argument("--camera", default=None, help="a camera of the model (default: a free view)")
    rn.add_argument("--out", default=None, help="the MP4 file (default RUN_DIR/<label>.mp4)")
    rn.set_defaults(func=cmd_render)
    return p


#: signals that stop a command like Ctrl-C does: files closed, manifest written, exit non-zero
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


def _raise_interrupted(signum, frame) -> None:
    for sig in STOP_SIGNALS:  # a second signal must not cut the cleanup (SIGKILL still works)
        signal.signal(sig, signal.SIG_IGN)
    raise Interrupted(signal.Signals(signum).name, signum)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        handlers = {sig: signal.signal(sig, _raise_interrupted) for sig in STOP_SIGNALS}
    try:
        return args.func(args)
    except Interrupted as exc:
        print(f"stc: {exc}", file=sys.stderr)
        return 128 + exc.signum  # the shell's convention for a command ended by a signal
    except KeyboardInterrupt:
        print("stc: interrupted by SIGINT", file=sys.stderr)
        return 128 + signal.SIGINT
    except StcError as exc:
        print(f"stc: error: {exc}", file=sys.stderr)
        return 2
    finally:
        for sig, old in handlers.items():
            signal.signal(sig, old)


if __name__ == "__main__":
    sys.exit(main())
