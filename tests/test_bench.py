"""`stc bench --quick`: the documented bench.json schema (no timing asserts: shared machines)."""

import json
import math
import os
import shutil

from stc.app.cli import main


def test_quick_bench_writes_the_schema(tmp_path):
    assert main(["bench", "--quick", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "bench.json").read_text())
    assert {"cases", "peers", "machine", "scaling_exponent", "closed_loop"} <= set(data)
    keys = {"name", "resolver", "backend", "n", "levels", "median_us", "p99_us"}
    assert data["cases"] and all(keys <= set(c) for c in data["cases"])
    names = {c["name"] for c in data["cases"]}
    assert {"solve_000", "tick_000", "scaling"} <= names
    assert {(c["n"], c["levels"]) for c in data["cases"] if c["name"] == "scaling"} >= {
        (60, 10),
        (7, 3),
    }
    assert all(c["median_us"] > 0 for c in data["cases"])
    assert data["machine"]["versions"]["numpy"]
    assert (tmp_path / "bench.png").stat().st_size > 0
    # 23, and one per paper whose controller compiles its stack's rows (all four)
    compiled_ticks = [c for c in data["cases"] if c.get("rows") == "compiled"]
    assert len(data["targets"]) == 23 + len(compiled_ticks)
    # the figures the targets read, measured by the quick run too: every target judged
    unmeasured = {t["target"] for t in data["targets"] if not isinstance(t["met"], bool)}
    compiler = shutil.which(os.environ.get("CC", "cc").split()[0])
    if "pink.solve_ik" in {p["name"] for p in data["peers"]} and compiler:
        assert not unmeasured  # with pink and a C compiler (CI, here), every target is judged
    tick = next(c for c in data["cases"] if c["name"] == "tick_000" and c["resolver"] == "pinv")
    assert tick["tick_over_solve"] > 1.0  # the tick contains its solve
    solve = [c for c in data["cases"] if c["name"] == "solve_000"]
    assert all(c["max_rel_vs_pinv"] <= 1e-8 for c in solve)  # every backend agrees with pinv
    loop = data["closed_loop"]
    keys = ["realtime_factor", "realtime_factor_c", "physics_only_factor"]
    keys += ["realtime_factor_compiled_c"] if compiler else []
    assert all(math.isfinite(loop[k]) and loop[k] > 0 for k in keys), loop
    pinv_ticks = {c["name"]: c for c in data["cases"] if c["resolver"] == "pinv"}
    for paper in ("000", "001", "002", "003"):
        c = pinv_ticks[f"tick_{paper}"]
        assert math.isfinite(c["tick_over_solve"]) and c["median_us"] > 0, paper
    if compiler:
        names = [c["name"] for c in compiled_ticks]
        assert names == ["tick_000", "tick_001", "tick_002", "tick_003"]
        for c in compiled_ticks:
            assert c["resolver"] == "pinv compiled" and 0 < c["median_us"] < math.inf
    stack = data["stack"]
    if "not_measured" in stack:  # no C compiler for the compiled rows: said, not timed
        assert not compiler
        return
    assert stack["config"]["levels"] == 2 and stack["config"]["recorded_ticks"] == 100
    assert stack["compiled_rows"]["failures"] == 0
    whole = {t["name"]: t for t in stack["ticks"]}
    for name in ("stc tick pinv", "stc compiled tick pinv", "stc compiled tick pinv unchecked"):
        assert whole[name]["p99_us"] >= whole[name]["median_us"] > 0, name
    if "pink tick" in whole:
        ratios = stack["tick_ratios"]["pink tick"]
        assert {"stc tick pinv", "stc compiled tick pinv"} <= set(ratios)


def test_targets_are_judged_from_the_figures_and_missing_ones_are_not_met():
    from stc.app.bench.targets import evaluate, table

    def case(name, resolver, median, n=7, levels=3, **extra):
        return {"name": name, "resolver": resolver, "n": n, "levels": levels,
                "median_us": median, **extra}  # fmt: skip

    data = {
        "cases": [
            case("solve_000", "pinv:jacobi", 5.0),
            case("solve_000", "cascade:daqp", 30.0, max_rel_vs_pinv=1e-12),
            case("tick_000", "pinv", 12.0, tick_over_solve=2.4),
            case("scaling", "pinv", 900.0, n=60, levels=10),
        ],
        "peers": [{"name": "pink.solve_ik", "median_us": 100.0}],
    }
    got = {t["target"]: t["met"] for t in evaluate(data)}
    assert got["pinv 000 solve median [us]"] is True
    assert got["pink.solve_ik / pinv"] is True  # 20x
    assert got["cascade:daqp 000 solve median [us]"] is False
    assert got["pink.solve_ik / cascade:daqp"] is False  # 3.3x < 4x
    assert got["000 tick / its solve (pinv, closed loop)"] is False
    assert got["compiled 000 tick, C side [us]"] == "not measured"
    assert got["cascade:daqp n=60, 10 levels [us]"] == "not measured"
    assert "not measured" in table(evaluate(data))


def test_tick_stats_drop_the_warmup_and_relate_tick_to_solve():
    from stc.app.bench.ticks import tick_stats

    step_ns = [10**6] * 5 + [20_000] * 100  # a slow warm-up, then 20 us ticks
    stats = tick_stats(step_ns, [5.0] * 105, repeats=4, warmup=5)
    assert stats["median_us"] == 20.0 and stats["ticks"] == 100
    assert stats["tick_over_solve"] == 4.0 and stats["spread"] == 0.0


def test_the_issue_targets_on_loop_ticks_and_stack_are_judged_or_not_measured():
    from stc.app.bench.targets import evaluate

    def tick(paper, median, ratio):
        return {"name": f"tick_{paper}", "resolver": "pinv", "n": 7, "levels": 3,
                "median_us": median, "tick_over_solve": ratio}  # fmt: skip

    def whole(name, median, p99):
        return {"name": name, "median_us": median, "p99_us": p99}

    compiled_001 = {**tick("001", 20.0, 1.8), "resolver": "pinv compiled", "rows": "compiled"}
    data = {
        "cases": [tick("000", 20.0, 1.5), tick("001", 30.0, 2.5), tick("003", 90.0, 1.9),
                  compiled_001],
        "peers": [],
        "closed_loop": {"realtime_factor": 12.0, "realtime_factor_c": 60.0,
                        "realtime_factor_compiled_c": 70.0, "physics_only_factor": 80.0},
        "stack": {
            "ticks": [whole("stc tick pinv", 100.0, 200.0),
                      whole("stc compiled tick pinv", 10.0, 40.0),
                      whole("stc compiled tick pinv unchecked", 10.0, 20.0),
                      whole("pink tick", 150.0, 300.0)],
            "tick_ratios": {"pink tick": {"stc tick pinv": {"median": 1.5},
                                          "stc compiled tick pinv": {"median": 15.0}}},
        },
    }  # fmt: skip
    got = {t["target"]: t for t in evaluate(data)}
    met = {k: t["met"] for k, t in got.items()}
    assert met["000 tick / its solve (pinv, closed loop)"] is True
    assert met["001 tick / its solve (pinv, closed loop)"] is False  # 2.5 > 2
    assert met["001 tick / its solve (pinv, compiled rows, closed loop)"] is True  # 1.8 <= 2
    assert not any("000 tick / its solve (pinv, compiled" in k for k in met)  # not run: no row
    assert met["002 tick / its solve (pinv, closed loop)"] == "not measured"
    assert met["003 tick / its solve (pinv, closed loop)"] is True
    assert met["003 tick median (pinv, closed loop) [us]"] is True  # 90 <= 100
    assert met["closed loop 000, Python tick, python engine [x real time]"] is False  # 12 < 50
    assert met["closed loop 000, Python tick, c engine [x real time]"] is True  # 60 >= 50
    compiled = got["closed loop 000, compiled tick / bare physics"]
    assert compiled["measured"] == 70.0 / 80.0 and compiled["met"] is True  # 0.875 >= 0.8
    assert met["pink tick / stc compiled stack tick (pinv)"] is True  # 15x
    assert met["pink tick / stc stack tick (pinv, Python rows)"] is False  # 1.5x
    assert met["stc compiled stack tick p99 / median"] is False  # 4x
    assert met["stc compiled stack tick, unchecked, p99 / median"] is True  # 2x
    # the compiled-tick loop not measured (no C compiler), no stack bench: not measured
    del data["closed_loop"]["realtime_factor_compiled_c"]
    del data["stack"]
    met = {t["target"]: t["met"] for t in evaluate(data)}
    assert met["closed loop 000, compiled tick / bare physics"] == "not measured"
    for key in ("pink tick / stc compiled stack tick (pinv)",
                "stc compiled stack tick p99 / median"):  # fmt: skip
        assert met[key] == "not measured"
    assert met["closed loop 000, Python tick, c engine [x real time]"] is True
