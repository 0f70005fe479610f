"""`stc export --format qpbenchmark`: a real run's level QPs as qpsolvers problems, a test set."""

import json
import shutil

import numpy as np
import pytest

from solvers import make_resolver
from stc.app.cli import main
from stc.app.qpbench import export_qpbenchmark, record
from stc.errors import InputValueError

qpsolvers = pytest.importorskip("qpsolvers")
qpbenchmark = pytest.importorskip("qpbenchmark")
from qpbenchmark.benchmark import load_test_set  # noqa: E402

CONFIG = "examples/configs/polishing_sawyer.toml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A 0.3 s polishing run (000, 15 ticks), the main run alone."""
    out = tmp_path_factory.mktemp("run")
    argv = ["run", CONFIG, "--set", "scenario.duration_s=0.3", "--set", "compare.closed_loop=[]"]
    argv += ["--set", "compare.replay=[]", "--out", str(out)]
    assert main(argv) == 0
    return out


@pytest.fixture(scope="module")
def exported(run_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("qpbench")
    summary = export_qpbenchmark(run_dir, out)
    return out, summary


def test_the_run_saves_its_hierarchies_and_they_are_the_same_hierarchies(run_dir):
    metrics = json.loads((run_dir / "pinv.metrics.json").read_text())
    assert metrics["hierarchies"] == "pinv.hierarchies.npz"
    hs, x, found, meta = record.load(run_dir / "pinv.hierarchies.npz")
    assert len(hs) == 15 and meta["ticks"] == 15 and found.all()
    assert meta["resolver"] == "pinv" and meta["rtol"] == 0.01 and meta["Ts"] == 0.02
    assert [lv.m for lv in hs[0].levels] == [3, 6, 7] and hs[0].n == 7
    pinv = make_resolver("pinv", rtol=meta["rtol"])
    for h, x_run in zip(hs, x, strict=True):  # the run's own answers, to the last bit
        assert np.array_equal(pinv.solve(h).x, x_run)


def test_problems_load_with_qpsolvers_and_have_the_levels_shapes(run_dir, exported):
    out, summary = exported
    hs, _, _, meta = record.load(run_dir / "pinv.hierarchies.npz")
    pinv = make_resolver("pinv", rtol=meta["rtol"])
    index = json.loads((out / "index.json").read_text())
    names = sorted(p.stem for p in (out / "problems").glob("*.npz"))
    assert names == sorted(e["name"] for e in index["problems"])
    assert summary["problems"] + summary["duplicates"] == summary["qps_posed"] == 45
    assert summary["cascade"] == {"backend": "daqp", "rtol": 0.01, "form": "reduced",
                                  "qp_native": False}  # fmt: skip
    assert summary["max_disagreement_with_run"] < 1e-12
    for e in index["problems"]:
        p = qpsolvers.Problem.load(str(out / "problems" / f"{e['name']}.npz"))
        h = hs[e["tick"]]
        ranks = pinv.solve(h).level_ranks
        level = e["level"] - 1
        # the reduced form on the projector: min 1/2 |u|^2 s.t. C u = d, C the level's rank rows
        assert p.P.shape == (h.n, h.n) and np.array_equal(p.P, np.eye(h.n))
        assert p.A.shape == (ranks[level], h.n) and p.b.shape == (ranks[level],)
        assert ranks[level] <= h.levels[level].m
        assert p.G is None and p.h is None
        assert 0.5 <= np.abs(p.b).max() <= 2.0  # equilibrated to order 1


def test_the_test_set_loads_in_qpbenchmark_and_daqp_solves_it_to_its_tolerance(exported):
    out, summary = exported
    test_set = load_test_set(str(out / summary["module"]))
    assert type(test_set).__name__ == summary["test_set_class"] == "StcPolishing"
    assert not test_set.sparse_only and "daqp" in test_set.solvers
    problems = list(test_set)
    assert len(problems) == test_set.count_problems() == summary["problems"]
    tol = test_set.tolerances["mid_accuracy"]
    kwargs = test_set.solver_settings["mid_accuracy"]["daqp"]
    for problem in problems:
        solution = qpsolvers.solve_problem(problem, solver="daqp", **kwargs)
        assert solution.found, problem.name
        assert solution.primal_residual() <= tol.primal
        assert solution.dual_residual() <= tol.dual
        assert solution.duality_gap() <= tol.gap


def test_a_solution_of_each_problem_is_the_cascades_own_answer(exported):
    out, _ = exported
    answers = np.load(out / "answers.npz")
    index = json.loads((out / "index.json").read_text())["problems"]
    for e in index:
        p = qpsolvers.Problem.load(str(out / "problems" / f"{e['name']}.npz"))
        u = qpsolvers.solve_problem(p, solver="proxqp", eps_abs=1e-10, eps_rel=0.0).x
        assert np.abs(u - answers[e["name"]]).max() <= 1e-8, e["name"]


def test_qpbenchmark_runs_the_test_set(exported):
    out, summary = exported
    test_set = load_test_set(str(out / summary["module"]))
    results = qpbenchmark.Results(str(out / "results" / "check.csv"), test_set)
    qpbenchmark.run(test_set, results, only_solver="daqp", only_settings="high_accuracy")
    df = results.df
    assert len(df) == summary["problems"] and df["found"].all()


def test_identical_qps_are_written_once(run_dir, tmp_path):
    hs, _, _, meta = record.load(run_dir / "pinv.hierarchies.npz")
    sol = make_resolver("pinv", rtol=meta["rtol"]).solve(hs[3])
    src = tmp_path / "run"
    src.mkdir()
    shutil.copy(run_dir / "manifest.json", src)
    record.save(src / "pinv.hierarchies.npz", [(hs[3], sol)] * 3, meta)
    summary = export_qpbenchmark(src, tmp_path / "out")
    assert summary["qps_posed"] == 9 and summary["duplicates"] >= 2  # level 1 at least
    first = json.loads((tmp_path / "out" / "index.json").read_text())["problems"][0]
    assert first["name"] == "t00000_l1" and first["duplicates"] == ["t00001_l1", "t00002_l1"]


def test_a_stride_over_ticks(run_dir, tmp_path):
    summary = export_qpbenchmark(run_dir, tmp_path / "stride", every=5, module="stc_stride")
    assert summary["ticks_posed"] == 3 and summary["qps_posed"] == 9  # ticks 0, 5, 10
    assert (tmp_path / "stride" / "stc_stride.py").is_file()
    names = sorted(p.stem for p in (tmp_path / "stride" / "problems").glob("*.npz"))
    assert names[:3] == ["t00000_l1", "t00000_l2", "t00000_l3"] and names[-1] == "t00010_l3"


def test_the_native_variant_and_a_folder_without_a_recording(run_dir, tmp_path):
    summary = export_qpbenchmark(run_dir, tmp_path / "native", qp_native=True)
    assert summary["cascade"]["qp_native"] and summary["problems"] >= 15
    p = qpsolvers.Problem.load(str(next((tmp_path / "native" / "problems").glob("*.npz"))))
    assert p.A is None and not np.array_equal(p.P, np.eye(7))  # least squares, no equality
    with pytest.raises(InputValueError, match="hierarchies.npz"):
        export_qpbenchmark(tmp_path / "native", tmp_path / "again")


def test_stc_export_format_qpbenchmark_writes_the_test_set(run_dir, tmp_path, capsys):
    """The CLI route: `stc export RUN_DIR --format qpbenchmark` (beside the table formats)."""
    from stc.app.cli import main

    out = tmp_path / "exp"
    code = main(["export", str(run_dir), "--format", "qpbenchmark", "--format", "parquet",
                 "--every", "2", "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert list((out / "qpbenchmark" / "problems").glob("*.npz"))
    assert list((out / "qpbenchmark").glob("stc_*.py"))
    assert list(out.glob("*.parquet"))
