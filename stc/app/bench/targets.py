"""The benchmark issue's targets, judged on one ``bench.json`` (ratios of the same run).

Each target names the figures it is computed from; a figure the run did not measure (a peer not
installed, the compiled tick without a compiler) makes the target ``"not measured"``, never met.
"""

from __future__ import annotations

import math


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
        ("compiled 000 tick, C side [us]", compiled, 3.0, "<=", "tick_000 compiled:c"),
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
    lines = [f"{'target':48s} {'measured':>11s} {'limit':>10s}  met"]
    for t in targets:
        met = t["met"] if isinstance(t["met"], str) else ("yes" if t["met"] else "no")
        lines.append(
            f"{t['target']:48s} {t['measured']:11.4g} {t['kind']:>2s}{t['limit']:8.3g}  {met}"
        )
    return "\n".join(lines)
