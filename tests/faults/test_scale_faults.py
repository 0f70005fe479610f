"""Faults 43-46: levels of very different magnitude, and equivalence checks that cannot fail.

The lexicographic answer does not depend on a level's scale (rows and right-hand side
multiplied by one factor); a resolver must give the unscaled answer at any scale, or report a
failure -- never a wrong ``x`` marked solved (issue: "Wrong x with status solved when a level is
small": at 1e-10 five backends said solved with x 51-86 % off, at 1e154 every resolver said
solved with x = 0).
"""

import numpy as np
import pytest

from solvers import available_backends, make_resolver
from solvers.draws import PROFILES, draw_hierarchy, scale_levels
from solvers.registry import cascade_resolver, compiled_cascades
from stc.app.cli import main
from stc.hierarchy import Hierarchy, Level, Task

SCALES = (1e-300, 1e-154, 1e-16, 1e-12, 1e-10, 1e-8, 1e-6, 1e6, 1e12, 1e78, 1.3e154, 1e300)
RESOLVERS = ["pinv", "pinv:lapack", *available_backends(), *compiled_cascades()]


def _resolver(name: str, **options):
    if name == "pinv":
        return make_resolver("pinv")
    if name == "pinv:lapack":
        return make_resolver("pinv", kernel="lapack")
    return cascade_resolver(name, **options)


def _two_levels(s1: float = 1.0, s2: float = 1.0) -> Hierarchy:
    """The issue's problem: A1 3x7 random, then I_7; level 1 scaled by s1, level 2 by s2."""
    rng = np.random.default_rng(0)
    A1, b1, b2 = rng.standard_normal((3, 7)), rng.standard_normal(3), rng.standard_normal(7)
    return Hierarchy(
        [Level([Task(A1 * s1, b1 * s1, "l1")]), Level([Task(np.eye(7) * s2, b2 * s2, "l2")])]
    )


@pytest.mark.parametrize("name", RESOLVERS)
def test_43_a_scaled_level_gives_the_unscaled_answer_or_a_failure_never_a_wrong_one(name):
    ref = make_resolver("pinv", kernel="lapack").solve(_two_levels()).x
    wrong = []
    for form in ("reduced", "frozen") if name in available_backends() else ("reduced",):
        for level in (0, 1):
            for s in SCALES:
                r = _resolver(name, form=form) if name in available_backends() else _resolver(name)
                sol = r.solve(_two_levels(*((s, 1.0) if level == 0 else (1.0, s))))
                err = np.linalg.norm(sol.x - ref) / np.linalg.norm(ref) if sol.found else 0.0
                if err > 1e-9:
                    wrong.append(f"{form} level {level + 1} x {s:g}: solved, x {err:.1e} off")
    assert not wrong, wrong


def test_43_pinv_takes_lapacks_ranks_at_the_ends_of_the_float_range():
    for s in (1e-300, 1e-154, 1e78, 1.3e154, 1e300):
        h = _two_levels(s, 1.0)
        compiled, lapack = make_resolver("pinv").solve(h), make_resolver("pinv", kernel="lapack")
        assert compiled.level_ranks == lapack.solve(h).level_ranks == (3, 4), s
        assert np.all(np.isfinite(compiled.level_residuals))
        assert compiled.level_residuals[0] < 1e-12 * s  # level 1 met, relative to its scale


def test_43_pinv_is_bitwise_scale_equivariant_by_powers_of_two():
    # inside the safe range nothing is rescaled and a power of two changes no digit; outside it
    # the level is brought back by a power of two: either way the same bits come out
    rng = np.random.default_rng(5)
    for k in range(10):
        h = draw_hierarchy(rng, PROFILES[k % len(PROFILES)])
        for kernel in ("jacobi", "lapack"):
            base = make_resolver("pinv", kernel=kernel).solve(h)
            for e in (-600, -40, 40, 600):
                c = 2.0**e
                scaled = Hierarchy(
                    [Level([Task(t.A * c, t.b * c, switching=t.switching) for t in lv.tasks])
                     for lv in h.levels]
                )  # fmt: skip
                sol = make_resolver("pinv", kernel=kernel).solve(scaled)
                assert sol.level_ranks == base.level_ranks
                np.testing.assert_array_equal(sol.x, base.x)
                # residuals under 1e-150 are summed rescaled (their squares would underflow)
                np.testing.assert_allclose(
                    sol.level_residuals, base.level_residuals * c, rtol=1e-14
                )


def test_43_the_qp_native_variant_does_not_depend_on_the_scale_of_its_levels():
    rng = np.random.default_rng(7)
    sw = Task(rng.standard_normal((3, 7)), -np.abs(rng.standard_normal(3)), "phi", [1, 1, 0])
    track = Task(rng.standard_normal((3, 7)), rng.standard_normal(3), "track")

    def h(c1, c2):
        tasks = [Task(sw.A * c1, sw.b * c1, "phi", sw.switching), Task(track.A, track.b)]
        levels = [Level([tasks[0]]), Level([tasks[1]]), Level([Task(np.eye(7) * c2, np.zeros(7))])]
        return Hierarchy(levels)

    for backend in ("daqp", "proxsuite", "quadprog", "piqp"):
        ref = make_resolver("cascade", backend=backend, qp_native=True).solve(h(1.0, 1.0))
        assert ref.found, ref.message
        for c1, c2 in ((1e-8, 1.0), (1e6, 1e-6), (1.0, 1e-10), (1e10, 1e10)):
            sol = make_resolver("cascade", backend=backend, qp_native=True).solve(h(c1, c2))
            if sol.found:
                assert np.linalg.norm(sol.x - ref.x) <= 1e-8 * np.linalg.norm(ref.x), (c1, c2)


def test_44_the_scaled_profile_spans_decades_and_keeps_the_answer():
    rng = np.random.default_rng(2)
    h = draw_hierarchy(rng, "full_rank")
    s = scale_levels(np.random.default_rng(3), h)
    norms = [np.linalg.norm(lv.stacked()[0]) / np.linalg.norm(lu.stacked()[0])
             for lv, lu in zip(s.levels, h.levels, strict=True)]  # fmt: skip
    assert max(norms) / min(norms) >= 1e3  # levels scaled by factors of their own
    exact = make_resolver("pinv", kernel="lapack")
    np.testing.assert_allclose(exact.solve(s).x, exact.solve(h).x, rtol=1e-9, atol=1e-12)


def test_44_stc_equiv_profile_scaled_passes_and_says_which_profile(tmp_path, capsys):
    import json

    code = main(["equiv", "--profile", "scaled", "--draws", "10", "--backend", "daqp",
                 "--backend", "osqp", "--out", str(tmp_path)])  # fmt: skip
    assert code == 0, capsys.readouterr().out
    data = json.loads((tmp_path / "equiv.json").read_text())
    assert data["profile"] == "scaled"
    assert set(data["backends"]) == {"cascade:daqp", "cascade:osqp"}
    for entry in data["backends"].values():
        assert entry["failures"] == 0 and entry["max_rel"] <= 1e-9
        assert entry["worst_profile"].startswith("scaled:") or entry["max_rel"] == 0.0


@pytest.mark.parametrize(
    "argv, names",
    [
        (["--backend", "daqp-c", "--form", "frozen"], "equiv.backend"),  # nothing to check
        (["--tolerance", "inf"], "equiv.tolerance"),
        (["--tolerance", "nan"], "equiv.tolerance"),
        (["--tolerance=-1e-9"], "equiv.tolerance"),
        (["--draws", "0"], "equiv.draws"),
        (["--seed", "-1"], "equiv.seed"),
    ],
)
def test_45_an_equivalence_check_that_cannot_fail_is_an_error(tmp_path, capsys, argv, names):
    if "daqp-c" in argv and "daqp-c" not in compiled_cascades():
        pytest.skip("daqp-c cannot run here")
    # a later --draws wins over the first: the check is small unless the case is the draws
    code = main(["equiv", "--draws", "2", *argv, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and names in err, err
    assert not (tmp_path / "equiv.json").exists()


def test_46_residuals_are_finite_where_their_squares_would_overflow():
    for s in (1e-200, 1e200):
        h = _two_levels(s, s)
        x = np.ones(7)
        res = h.residuals(x)
        ref = _two_levels().residuals(x) * s
        np.testing.assert_allclose(res, ref, rtol=1e-12)
