"""`stc bench`: solver latency, control-tick cost, scaling and peers, all in one run.

Every figure of one ``bench.json`` is measured in the same process, so ratios between them are
what to quote (the machines are shared and noisy). Each case: a warm-up, then ``repeats`` runs of
``calls`` timed calls (perf_counter_ns); the median and p99 over all calls, and the spread of the
per-repeat medians (max - min over the median).
"""

from __future__ import annotations

import importlib.metadata as md
import os
import platform
import time
from collections.abc import Callable

import numpy as np

from solvers import available_backends
from stc.hierarchy import Hierarchy, Level, Task
from stc.robots import get_robot

QUICK_BACKENDS = ("daqp", "daqp-c", "quadprog", "proxsuite", "osqp")
PACKAGES = (
    "numpy", "scipy", "numba", "mujoco", "pin", "casadi", "daqp", "osqp", "proxsuite",
    "quadprog", "piqp", "qpsolvers", "clarabel", "pin-pink", "mink",
)  # fmt: skip


def timed(fn: Callable[[int], object], count: int, repeats: int, warmup: int) -> dict:
    """Time ``fn(i)`` for ``i`` in ``range(count)``, ``repeats`` times, after ``warmup`` calls."""
    for i in range(warmup):
        fn(i % count)
    runs = []
    for _ in range(repeats):
        run = np.empty(count)
        for i in range(count):
            t0 = time.perf_counter_ns()
            fn(i)
            run[i] = time.perf_counter_ns() - t0
        runs.append(run)
    return summarize(runs)


def timed_interleaved(
    fns: dict[str, Callable[[int], object]], count: int, repeats: int, warmup: int, block: int = 100
) -> dict[str, dict]:
    """:func:`timed` for several callables whose ratios are the figures: within each repeat,
    blocks of ``block`` calls of every callable take turns (the order rotated per block), so
    that a noisy period of the shared machine falls on all of them instead of on one."""
    names = list(fns)
    for name in names:
        for i in range(warmup):
            fns[name](i % count)
    runs: dict[str, list[np.ndarray]] = {name: [] for name in names}
    turn = 0
    for _ in range(repeats):
        run = {name: np.empty(count) for name in names}
        for lo in range(0, count, block):
            turn += 1
            for name in names[turn % len(names) :] + names[: turn % len(names)]:
                fn, out = fns[name], run[name]
                for i in range(lo, min(lo + block, count)):
                    t0 = time.perf_counter_ns()
                    fn(i)
                    out[i] = time.perf_counter_ns() - t0
        for name in names:
            runs[name].append(run[name])
    return {name: summarize(runs[name]) for name in names}


def summarize(runs: list[np.ndarray]) -> dict:
    """Median, p99 (us) over all calls, spread and best of the per-repeat medians (ns in)."""
    allv = np.concatenate(runs) / 1e3
    med = float(np.median(allv))
    medians = [float(np.median(r)) / 1e3 for r in runs]
    return {
        "median_us": med,
        "p99_us": float(np.percentile(allv, 99)),
        "spread": float((max(medians) - min(medians)) / med) if med > 0 else 0.0,
        # the quietest repeat's median: what the code costs when the shared machine lets it
        "best_repeat_us": float(min(medians)),
        "max_us": float(np.max(allv)),  # the worst call
    }


def sawyer_hierarchies(count: int, seed: int = 0) -> list[Hierarchy]:
    """000-shaped: 3 force rows (Kc H Jn), 6 tracking rows (J), 7 posture rows."""
    robot = get_robot("sawyer", tool_length=0.032)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        q = robot.q_home + rng.normal(0, 0.2, robot.n)
        A1 = -0.15 * robot.jacobian(q, "tool")[[2, 3, 4]]
        b1 = -np.array([0.0084, 0.84, 0.84]) * np.sign(rng.normal(size=3))
        levels = [
            Level([Task(A1, b1, "force")]),
            Level([Task(robot.analytic_jacobian(q), rng.normal(0, 0.5, 6), "tracking")]),
            Level([Task(np.eye(robot.n), rng.normal(0, 0.5, robot.n), "posture")]),
        ]
        out.append(Hierarchy(levels))
    return out


def scaled_hierarchies(n: int, levels: int, count: int, seed: int = 0) -> list[Hierarchy]:
    """Random full-rank levels: ``n`` variables, ``levels`` levels of ``ceil(n / levels)`` rows."""
    rng = np.random.default_rng(seed + 1000 * n + levels)
    m = -(-n // levels)
    return [
        Hierarchy(
            [
                Level([Task(rng.standard_normal((m, n)), rng.standard_normal(m), f"l{k}")])
                for k in range(levels)
            ]
        )
        for _ in range(count)
    ]


def resolver_specs(quick: bool) -> list[tuple[str, str | None, dict]]:
    from solvers.registry import compiled_cascades

    backends = available_backends() + compiled_cascades()
    chosen = [b for b in backends if b in QUICK_BACKENDS] if quick else backends
    specs = [("pinv", None, {"kernel": "jacobi"}), ("pinv", None, {"kernel": "lapack"})]
    return specs + [("cascade", b, {}) for b in chosen]


def label(method: str, backend: str | None, opts: dict) -> str:
    if method == "pinv":
        return f"pinv:{opts.get('kernel', 'jacobi')}"
    return f"cascade:{backend}"


def machine() -> dict:
    """Where and with what the figures were measured."""
    versions: dict[str, str | None] = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = None
    blas = None
    try:
        cfg = np.show_config(mode="dicts")
        blas = cfg["Build Dependencies"]["blas"]["name"]
    except Exception:  # numpy's config layout is not a stable API
        blas = "unknown"
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "blas": blas,
        "versions": versions,
    }
