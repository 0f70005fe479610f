"""Random hierarchies with inequality rows at several levels: the pinv's active-set loop and the
cascade (daqp, and the other backends here) agree to 1e-9, and the answer is lexicographically
optimal (no level can be improved without a higher one getting worse)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.draws import (
    INEQUALITY_PROFILES,
    draw_hierarchy,
    relative_disagreement,
    scale_levels,
)
from solvers.equivalence import format_table, passes, run_equivalence
from solvers.lexicographic import compressed_levels
from solvers.pinv import PinvResolver
from solvers.qp import available
from solvers.registry import cascade_resolver, compiled_cascades
from stc.hierarchy import Hierarchy, Level, Status, Task

#: answered every draw of `stc equiv --profile inequality --draws 200`
OTHERS = [b for b in ("quadprog", "qpsolvers:clarabel") if b in available()]
#: refused 1-2 of those draws (a false infeasibility flag on an ill-conditioned equality QP of
#: the loop, docs/formulations.md): a refusal is allowed, a wrong answer is not
REFUSING = [b for b in ("osqp", "piqp", "proxsuite") if b in available()]
PINV = PinvResolver()
#: the one draw of seeds 0-599 in every inequality profile the pinv's loop has no answer for
#: (deficient_linked 489: it cycles on a row whose sign rounding decides, docs/formulations.md)
CYCLING_DRAW = (489, "inequality:deficient_linked")


def _pinv_reference(h):
    """The pinv's answer, or None where it reports that it has none: a refusal is allowed (a
    loop that cycles on rounding, module CYCLING_DRAW), an answer marked solved must be right."""
    ref = PINV.solve(h)
    if ref.found:
        return ref
    assert ref.status in (Status.FAILED, Status.MAX_ITER), ref.status
    assert np.isnan(ref.x).all() and "active set" in ref.message, ref.message
    return None


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(INEQUALITY_PROFILES))
def test_pinv_and_the_daqp_cascade_agree(seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    ref = _pinv_reference(h)
    if ref is None:
        return
    for form in ("reduced", "frozen"):
        sol = cascade_resolver("daqp", form=form).solve(h)
        assert sol.found, sol.message
        assert relative_disagreement(sol.x, ref.x) <= 1e-9


@pytest.mark.skipif(not OTHERS, reason="no second backend here")
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(INEQUALITY_PROFILES))
def test_pinv_and_other_cascades_agree(seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    ref = _pinv_reference(h)
    if ref is None:
        return
    for backend in OTHERS:
        sol = cascade_resolver(backend).solve(h)
        assert sol.found, f"{backend}: {sol.message}"
        assert relative_disagreement(sol.x, ref.x) <= 1e-9, backend


@pytest.mark.skipif(not REFUSING, reason="no such backend here")
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(INEQUALITY_PROFILES))
def test_a_backend_that_refuses_a_draw_never_answers_it_wrongly(seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    ref = _pinv_reference(h)
    if ref is None:
        return
    for backend in REFUSING:
        sol = cascade_resolver(backend).solve(h)
        if sol.found:
            assert relative_disagreement(sol.x, ref.x) <= 1e-9, backend
        else:
            assert np.isnan(sol.x).all() and sol.message, backend


def _level_objective(lv, x):
    return float(np.sum((lv.E @ x - lv.e) ** 2) + np.sum(np.maximum(lv.G @ x - lv.g, 0.0) ** 2))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(INEQUALITY_PROFILES[:3]))
def test_no_step_improves_a_level_without_worsening_one_above(seed, profile):
    # an independent check of lexicographic optimality: random small steps from the answer
    # never lower a level's objective while every level above stays as good
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    ref = _pinv_reference(h)
    x = ref.x if ref is not None else cascade_resolver("daqp").solve(h).x
    _assert_no_step_improves(h, x, seed)


def _assert_no_step_improves(h, x, seed):
    """Random small steps from ``x`` that keep every level above ``k`` as good never lower level
    ``k``'s objective by more than 1e-9 of it.

    "As good" is decided row by row, not by a tolerance on an upper level's objective: along an
    upper level's equality or violated row the level worsens at second order while level ``k``
    gains at first, and a tolerance on the objective (its rounding, relative to it) lets such
    a step pass (false alarms: seeds 1157 full_rank, 2006 deficient_linked, 22 deficient_linked,
    where a row met exactly was crossed by 4e-6 under a band of 1.9e-10). So the steps for
    level ``k`` lie in the null space of the equality and violated rows above, and a step that
    pushes any other row above further out than it is (a one-sided row met exactly, or one
    that becomes violated) is skipped."""
    assert np.isfinite(x).all()
    levels = compressed_levels(h, PINV.rtol)
    f = [_level_objective(lv, x) for lv in levels]
    rng = np.random.default_rng(seed ^ 0x5EED)
    kept = np.zeros((0, h.n))  # the equality and violated rows above level k
    one_sided = []  # the other inequality rows above: (G, g, how far out they are at x)
    for k, lv in enumerate(levels):
        if kept.shape[0]:
            _, sv, Vt = np.linalg.svd(kept)
            Z = Vt[int(np.count_nonzero(sv > 1e-12 * sv[0])) :].T
        else:
            Z = np.eye(h.n)
        for _ in range(200 // len(levels) + 1):
            if not Z.shape[1]:
                break
            y = x + 1e-3 * (Z @ rng.standard_normal(Z.shape[1])) * rng.random()
            if any(np.any(G @ y - g > out) for G, g, out in one_sided):
                continue  # a row above pushed out: that level got worse
            fk = _level_objective(lv, y)
            if fk < f[k] - 1e-9 * (1.0 + f[k]):
                raise AssertionError(f"level {k} improved from {f[k]} to {fk}")
        slack = lv.G @ x - lv.g
        violated = slack > 1e-10 * np.linalg.norm(lv.G, axis=1) * max(1.0, np.linalg.norm(x))
        kept = np.vstack([kept, lv.E, lv.G[violated]])
        one_sided.append((lv.G[~violated], lv.g[~violated], np.maximum(slack[~violated], 0.0)))


@pytest.mark.parametrize(
    "seed, profile",
    [
        (1157, "inequality:full_rank"),
        (2006, "inequality:deficient_linked"),
        (22, "inequality:deficient_linked"),
    ],
)
def test_lexicographic_check_on_a_draw_it_once_misjudged(seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    x = PINV.solve(h).x
    _assert_no_step_improves(h, x, seed)
    # and the check still catches a point that is not the answer (a step back improves a level)
    with pytest.raises(AssertionError, match="improved"):
        _assert_no_step_improves(h, x + 1e-2 * np.random.default_rng(1).standard_normal(h.n), 1)


def test_the_draw_the_pinv_cycles_on_is_refused_early_and_answered_by_the_cascades():
    h = draw_hierarchy(np.random.default_rng(CYCLING_DRAW[0]), CYCLING_DRAW[1])
    ref = PINV.solve(h)
    # refused, never marked solved: where rounding decides a nearly dependent row's sign, the
    # loop reaches a working set a second time (cycling, stopped at once) or ends at a vertex
    # whose kept row its own level wants released (an AMD EPYC host: a level-0 residual of
    # 1.2e-4 against the cascades' 1e-10, marked solved before the check); either way before
    # max_iter (690 iterations)
    assert ref.status is Status.FAILED and np.isnan(ref.x).all(), ref.level_residuals
    assert "cycling" in ref.message or "degenerate vertex" in ref.message, ref.message
    assert ref.extras["iterations"] < 200
    # the same hierarchy without the truncation: the loop answers it
    assert PinvResolver(rtol=0.0).solve(h).found
    # the cascades answer it and agree (the lexicographic check of the hypothesis test above)
    answers = [cascade_resolver(b).solve(h) for b in ("daqp", *OTHERS)]
    assert all(a.found for a in answers), [a.message for a in answers]
    for a in answers[1:]:
        assert relative_disagreement(a.x, answers[0].x) <= 1e-9
    _assert_no_step_improves(h, answers[0].x, CYCLING_DRAW[0])


def test_the_inequality_profile_of_stc_equiv():
    backends = ["daqp", *OTHERS[:1], *compiled_cascades()]
    results = run_equivalence(draws=8, seed=3, backends=backends, profile="inequality")
    table = format_table(results, 1e-9)
    for c in compiled_cascades():  # no inequality_rows: reported, not checked
        assert results[f"cascade:{c}"] == {"skipped": "capabilities: no inequality_rows"}
        assert "skipped" in table
    checked = {k: e for k, e in results.items() if "skipped" not in e}
    assert checked and all(passes(e, 1e-9) for e in checked.values()), table
    assert "pinv" not in results  # the reference solved every draw


def test_truncated_draws_agree_too():
    # the near_singular levels: the truncation acts on equality rows beside inequality rows
    rng = np.random.default_rng(11)
    truncated = 0
    for _ in range(12):
        h = draw_hierarchy(rng, "inequality:near_singular")
        ref = PINV.solve(h)
        exact = PinvResolver(rtol=0.0).solve(h)
        truncated += relative_disagreement(exact.x, ref.x) > 1e-6
        sol = cascade_resolver("daqp").solve(h)
        assert sol.found and relative_disagreement(sol.x, ref.x) <= 1e-9
    assert truncated >= 3


def test_an_equality_hierarchy_does_not_take_the_inequality_path():
    h = Hierarchy([Level([Task(np.eye(3), np.ones(3))])])
    assert not h.has_inequalities
    assert "inequality_active" not in PINV.solve(h).extras
    assert "inequality_active" not in cascade_resolver("daqp").solve(h).extras


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_level_scaled_by_its_own_factor_keeps_the_answer(seed):
    # each level times 10^k, k in [-6, 6]: the level's least squares (and its slacks) scale
    # together, so the lexicographic answer is the unscaled one, in both formulations
    rng = np.random.default_rng(seed)
    h = draw_hierarchy(rng, INEQUALITY_PROFILES[seed % 3])
    scaled = scale_levels(rng, h, decades=(-6, 6))
    ref = PINV.solve(h)
    assert ref.found
    for r in (PINV, cascade_resolver("daqp")):
        sol = r.solve(scaled)
        assert sol.found, sol.message
        assert relative_disagreement(sol.x, ref.x) <= 1e-9, r
