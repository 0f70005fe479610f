"""The benchmark issue's targets, judged on one ``bench.json`` (ratios of the same run).

Each target names the figures it is computed from; a figure the run did not measure (a peer not
installed, the compiled tick without a compiler) makes the target ``"not measured"``, never met.
"""

from __future__ import annotations

import math

#: the paper ticks judged beside 000's (stc.app.bench.ticks.PAPER_CONFIGS)
OTHERS = ("001", "002", "003")
#: the stack bench's compiled tick as the stack controller runs it (pinv, rows from one C call)
COMPILED_STACK = "stc compiled tick pinv"


def _case(data: dict, name: str, resolver: str, n: int | None = None, levels: int | None = None):
    for c in data["cases"]:
        if c["name"] == name and c["resolver"] == resolver:
            if (n is None or c["n"] == n) and (levels is None or c["levels"] == levels):
                return c
    return None


def _peer(data: dict, name: str):
    return next((p for p in data["peers"] if p["name"] == name), None)


def _get(entry, key: str = "median_us") -> float:
    return float(entry[key]) if entry is not None and key in entry else math.nan


def _ratio(num: float, den: float) -> float:
    return num / den if den > 0 else math.nan


def _whole_tick(data: dict, name: str):
    """One whole tick of the stack bench (``data["stack"]["ticks"]``) by name, or None."""
    return next((t for t in data.get("stack", {}).get("ticks", []) if t["name"] == name), None)


def _pink_over(data: dict, stc_tick: str) -> float:
    """``pink tick / <stc_tick>`` of the medians, in the stack bench's own run."""
    ratios = data.get("stack", {}).get("tick_ratios", {}).get("pink tick", {})
    return float(ratios[stc_tick]["median"]) if stc_tick in ratios else math.nan


def _compiled_paper_ticks(data: dict) -> list[dict]:
    """The paper ticks run with the controller's compiled stack rows (``tick_cases``)."""
    return [c for c in data["cases"] if c["name"].startswith("tick_") and
            c.get("rows") == "compiled"]  # fmt: skip


def evaluate(data: dict) -> list[dict]:
    """``[{"target", "measured", "limit", "kind", "met", "from"}]`` for one bench run."""
    pinv = _get(_case(data, "solve_000", "pinv:jacobi"))
    cascade_case = _case(data, "solve_000", "cascade:daqp")
    cascade = _get(cascade_case)
    agreement = _get(cascade_case, "max_rel_vs_pinv")
    compiled_case = _case(data, "solve_000", "cascade:daqp-c")  # the whole cascade compiled
    cascade_c, agreement_c = _get(compiled_case), _get(compiled_case, "max_rel_vs_pinv")
    pink = _get(_peer(data, "pink.solve_ik"))
    tick = _case(data, "tick_000", "pinv")
    compiled = _get(_case(data, "tick_000", "compiled:c"))
    loop = data.get("closed_loop", {})
    stack_tick = _whole_tick(data, COMPILED_STACK)
    med, p99 = _get(stack_tick), _get(stack_tick, "p99_us")
    unchecked = _whole_tick(data, COMPILED_STACK + " unchecked")
    med_u, p99_u = _get(unchecked), _get(unchecked, "p99_us")
    rows = [
        ("pinv 000 solve median [us]", pinv, 8.0, "<=", "solve_000 pinv:jacobi"),
        ("pink.solve_ik / pinv", pink / pinv, 10.0, ">=", "pink.solve_ik, pinv:jacobi"),
        ("cascade:daqp 000 solve median [us]", cascade, 20.0, "<=", "solve_000 cascade:daqp"),
        ("cascade:daqp max rel. disagreement with pinv", agreement, 1e-8, "<=",
         "solve_000 cascade:daqp max_rel_vs_pinv"),
        ("pink.solve_ik / cascade:daqp", pink / cascade, 4.0, ">=",
         "pink.solve_ik, cascade:daqp"),
        ("cascade:daqp-c 000 solve median [us]", cascade_c, 20.0, "<=",
         "solve_000 cascade:daqp-c"),
        ("cascade:daqp-c max rel. disagreement with pinv", agreement_c, 1e-8, "<=",
         "solve_000 cascade:daqp-c max_rel_vs_pinv"),
        ("pink.solve_ik / cascade:daqp-c", pink / cascade_c, 4.0, ">=",
         "pink.solve_ik, cascade:daqp-c"),
        ("000 tick / its solve (pinv, closed loop)", _get(tick, "tick_over_solve"), 2.0, "<=",
         "tick_000 pinv: median tick / median solve of the same ticks"),
        *[(f"{p} tick / its solve (pinv, closed loop)",
           _get(_case(data, f"tick_{p}", "pinv"), "tick_over_solve"), 2.0, "<=",
           f"tick_{p} pinv: median tick / median solve of the same ticks") for p in OTHERS],
        *[(f"{c['name'][5:]} tick / its solve (pinv, compiled rows, closed loop)",
           _get(c, "tick_over_solve"), 2.0, "<=",
           f"{c['name']} pinv compiled: median tick / median solve (rows and solve fused) of "
           "the same ticks") for c in _compiled_paper_ticks(data)],
        ("003 tick median (pinv, closed loop) [us]", _get(_case(data, "tick_003", "pinv")), 100.0,
         "<=", "tick_003 pinv median_us"),
        ("compiled 000 tick, C side [us]", compiled, 3.0, "<=", "tick_000 compiled:c"),
        ("closed loop 000, Python tick, python engine [x real time]",
         loop.get("realtime_factor", math.nan), 50.0, ">=", "closed_loop realtime_factor"),
        ("closed loop 000, Python tick, c engine [x real time]",
         loop.get("realtime_factor_c", math.nan), 50.0, ">=", "closed_loop realtime_factor_c"),
        ("closed loop 000, compiled tick / bare physics",
         _ratio(loop.get("realtime_factor_compiled_c", math.nan),
                loop.get("physics_only_factor", math.nan)), 0.8, ">=",
         "closed_loop realtime_factor_compiled_c / physics_only_factor (c engine, the bare "
         "substeps of the run's own ticks, replayed: sim.plant_engine.PhysicsReplay)"),
        ("pink tick / stc compiled stack tick (pinv)", _pink_over(data, COMPILED_STACK), 10.0,
         ">=", f"stack tick_ratios pink tick / {COMPILED_STACK} (medians, interleaved)"),
        ("pink tick / stc stack tick (pinv, Python rows)", _pink_over(data, "stc tick pinv"),
         10.0, ">=", "stack tick_ratios pink tick / stc tick pinv (medians, interleaved)"),
        ("stc compiled stack tick p99 / median", _ratio(p99, med), 3.0, "<=",
         f"stack ticks {COMPILED_STACK} p99_us / median_us (certificate ticks included)"),
        ("stc compiled stack tick, unchecked, p99 / median", _ratio(p99_u, med_u), 3.0, "<=",
         f"stack ticks {COMPILED_STACK} unchecked p99_us / median_us (the hot path alone)"),
        ("pinv n=60, 10 levels [us]", _get(_case(data, "scaling", "pinv", 60, 10)), 1000.0, "<=",
         "scaling pinv n=60 levels=10"),
        ("cascade:daqp n=60, 10 levels [us]",
         _get(_case(data, "scaling", "cascade:daqp", 60, 10)), 2000.0, "<=",
         "scaling cascade:daqp n=60 levels=10"),
    ]  # fmt: skip
    out = []
    for target, measured, limit, kind, source in rows:
        met: bool | str
        if not math.isfinite(measured):
            met = "not measured"
        else:
            met = measured <= limit if kind == "<=" else measured >= limit
        out.append({"target": target, "measured": measured, "limit": limit, "kind": kind,
                    "met": met, "from": source})  # fmt: skip
    return out


def table(targets: list[dict]) -> str:
    """The targets as a text table (printed by `stc bench`)."""
    w = max([48] + [len(t["target"]) for t in targets])
    lines = [f"{'target':{w}s} {'measured':>11s} {'limit':>10s}  met"]
    for t in targets:
        met = t["met"] if isinstance(t["met"], str) else ("yes" if t["met"] else "no")
        lines.append(
            f"{t['target']:{w}s} {t['measured']:11.4g} {t['kind']:>2s}{t['limit']:8.3g}  {met}"
        )
    return "\n".join(lines)
