"""`stc bench --quick`: the documented bench.json schema (no timing asserts: shared machines)."""

import json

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
    assert len(data["targets"]) == 12
    tick = next(c for c in data["cases"] if c["name"] == "tick_000" and c["resolver"] == "pinv")
    assert tick["tick_over_solve"] > 1.0  # the tick contains its solve
    solve = [c for c in data["cases"] if c["name"] == "solve_000"]
    assert all(c["max_rel_vs_pinv"] <= 1e-8 for c in solve)  # every backend agrees with pinv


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
