"""Inequality rows ``A x <= b`` at any level: hand-made hierarchies with known answers, solved by
the pinv's active-set loop and by the cascade (native level QPs, then the loop on its own
equality QPs), in both forms; typed errors; what the capabilities say."""

import numpy as np
import pytest

from solvers.cascade import CascadeResolver
from solvers.pinv import PinvResolver
from solvers.qp import available
from solvers.registry import capabilities, cascade_resolver, compiled_cascades
from stc.errors import InputTypeError, InputValueError, NonFiniteError, ShapeError
from stc.hierarchy import Hierarchy, Level, Status, Task

CASCADES = [b for b in ("daqp", "proxsuite", "quadprog", "osqp") if b in available()]
RESOLVERS = [("pinv", None)] + [(b, f) for b in CASCADES for f in ("reduced", "frozen")]


def resolver(backend, form):
    return PinvResolver() if backend == "pinv" else cascade_resolver(backend, form=form)


def eq(rows, rhs, name="eq"):
    return Task(np.atleast_2d(np.asarray(rows, float)), np.asarray(rhs, float), name)


def ineq(rows, rhs, name="ineq"):
    return Task(
        np.atleast_2d(np.asarray(rows, float)), np.asarray(rhs, float), name, inequality=True
    )


def solve(h, backend, form):
    sol = resolver(backend, form).solve(h)
    assert sol.status is Status.SOLVED, sol.message
    return sol


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_box_bound_on_a_minimum_norm_problem(backend, form):
    # x0 + x1 = 2 at minimum norm is (1, 1, 0); the bound x0 <= 0.5 beside it, at the same level
    h = Hierarchy([Level([eq([1, 1, 0], [2]), Task.bounds(np.eye(3), upper=[0.5, 9, 9])])])
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [0.5, 1.5, 0.0], atol=1e-10)
    assert sol.level_residuals[0] <= 1e-10


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_box_on_every_variable_under_an_unreachable_target(backend, form):
    # level 1 holds |x_i| <= 0.8; level 2 asks for sum x = 3, reachable only to 2.4
    h = Hierarchy([Level([Task.bounds(np.eye(3), -0.8, 0.8)]), Level([eq([1, 1, 1], [3])])])
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [0.8, 0.8, 0.8], atol=1e-10)
    np.testing.assert_allclose(sol.level_residuals, [0.0, 0.6], atol=1e-10)


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_level_1_inequality_that_binds_and_one_that_does_not(backend, form):
    # level 1: x0 >= 1 (binds: level 2 wants x0 = 0), x1 <= 5 (does not: level 2 wants 2)
    h = Hierarchy(
        [Level([ineq([[-1, 0, 0], [0, 1, 0]], [-1, 5])]), Level([eq(np.eye(3), [0, 2, 0])])]
    )
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [1.0, 2.0, 0.0], atol=1e-10)
    np.testing.assert_allclose(sol.level_residuals, [0.0, 1.0], atol=1e-10)
    np.testing.assert_array_equal(sol.extras["inequality_active"][0], [0])  # x0 >= 1 only


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_conflicting_inequality_at_level_2_yields_to_level_1(backend, form):
    # level 1: x0 = 1; level 2: x0 <= 0 (conflicts: its slack is 1) and x1 <= -1 (met, at
    # minimum norm on its bound); level 3 would pull x0 to 5 and x2 to 1
    h = Hierarchy(
        [
            Level([eq([1, 0, 0], [1])]),
            Level([ineq([[1, 0, 0], [0, 1, 0]], [0, -1])]),
            Level([eq([[1, 0, 0], [0, 0, 1]], [5, 1])]),
        ]
    )
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [1.0, -1.0, 1.0], atol=1e-10)
    np.testing.assert_allclose(sol.level_residuals, [0.0, 1.0, 4.0], atol=1e-10)


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_duplicate_and_scaled_copies_of_a_row(backend, form):
    # x0 <= -1 three times (once doubled), and x0 + x1 <= 0 which the answer meets with room
    rows = [[1, 0], [1, 0], [2, 0], [1, 1]]
    h = Hierarchy([Level([ineq(rows, [-1, -1, -2, 0])]), Level([eq([0, 1], [0.5])])])
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [-1.0, 0.5], atol=1e-10)


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_a_row_that_lies_in_the_rows_above(backend, form):
    # level 2's x0 + x1 <= 1 is a combination of level 1's equality rows (x0 = 1, x1 = 1): it
    # cannot be met and cannot move, its slack is 1 (the noise floor drops it, as a linked row)
    h = Hierarchy(
        [
            Level([eq([[1, 0, 0], [0, 1, 0]], [1, 1])]),
            Level([ineq([1, 1, 0], [1])]),
            Level([eq([0, 0, 1], [2])]),
        ]
    )
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [1.0, 1.0, 2.0], atol=1e-10)
    np.testing.assert_allclose(sol.level_residuals, [0.0, 1.0, 0.0], atol=1e-10)


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_an_infeasible_set_at_one_level_is_resolved_by_its_slack(backend, form):
    # level 1: x0 >= 1 and x0 <= -1 cannot both hold: least squares of the slacks, x0 = 0 with
    # w = (1, 1); both rows stay as they ended for level 2, which cannot move x0 to 5
    h = Hierarchy(
        [
            Level([ineq([[-1, 0], [1, 0]], [-1, -1])]),
            Level([eq([[1, 0], [0, 1]], [5, 3])]),
        ]
    )
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [0.0, 3.0], atol=1e-10)
    np.testing.assert_allclose(sol.level_residuals, [np.sqrt(2.0), 5.0], atol=1e-10)


@pytest.mark.parametrize("backend,form", RESOLVERS)
def test_inequality_rows_beside_switching_rows(backend, form):
    # an inactive switching row is a zero row; the active one holds x1 = 1; x0 <= -1 binds
    sw = Task(np.eye(2), np.array([7.0, 1.0]), "switch", switching=np.array([0.0, 1.0]))
    h = Hierarchy([Level([sw, ineq([1, 0], [-1])]), Level([eq(np.eye(2), [0, 0])])])
    sol = solve(h, backend, form)
    np.testing.assert_allclose(sol.x, [-1.0, 1.0], atol=1e-10)
    np.testing.assert_array_equal(sol.active_rows[0], [1])


def test_truncation_acts_on_the_equality_rows_as_without_inequality_rows():
    # level 1's equality rows have singular values 1 and 1e-3 (< rtol = 1e-2): the weak
    # direction is dropped, as without inequality rows, and left to level 2, where an
    # inequality row on it binds; pinv and every cascade give the same answer, which is the
    # exact answer of the rows the rank decision keeps
    A = np.array([[1.0, 0.0, 0.0], [0.0, 1e-3, 0.0]])
    level1 = Level([Task(A, np.array([1.0, 1e-3]), "weak")])
    level2 = Level([ineq([0, 1, 1], [-0.5]), eq([0, 1, 0], [0.2])])
    h = Hierarchy([level1, level2])
    ref = PinvResolver(rtol=1e-2).solve(h)
    assert ref.found
    kept = Hierarchy([Level([eq([1, 0, 0], [1.0])]), level2])
    np.testing.assert_allclose(ref.x, PinvResolver(rtol=0.0).solve(kept).x, atol=1e-12)
    assert np.linalg.norm(ref.x - PinvResolver(rtol=0.0).solve(h).x) > 0.1  # truncation acted
    for b in CASCADES:
        for form in ("reduced", "frozen"):
            sol = cascade_resolver(b, rtol=1e-2, form=form).solve(h)
            assert sol.found, sol.message
            assert np.linalg.norm(sol.x - ref.x) <= 1e-9


def test_the_iteration_bound_is_a_status_never_an_answer():
    # a box on 6 variables under a target outside it: the loop needs one step per bound
    h = Hierarchy(
        [Level([Task.bounds(np.eye(6), -0.1, 0.1)]), Level([eq(np.eye(6), np.arange(1.0, 7.0))])]
    )
    assert PinvResolver().solve(h).found
    sol = PinvResolver(max_iter=2).solve(h)
    assert sol.status is Status.MAX_ITER and not sol.found
    assert np.isnan(sol.x).all() and "max_iter" in sol.message
    with pytest.raises(Exception, match="max_iter"):
        sol.raise_for_status()


def test_capabilities_say_who_solves_inequality_rows():
    assert capabilities("pinv").inequality_rows
    assert PinvResolver().capabilities.inequality_rows
    for b in CASCADES:
        assert capabilities(b).inequality_rows
        assert cascade_resolver(b).capabilities.inequality_rows
        assert not CascadeResolver(b, qp_native=True).capabilities.inequality_rows
    for c in compiled_cascades():
        assert not capabilities(c).inequality_rows


def _box_hierarchy():
    return Hierarchy(
        [Level([Task.bounds(np.eye(2), -1, 1, "box")]), Level([eq(np.eye(2), [2, 0])])]
    )


def test_resolvers_without_the_capability_refuse_by_a_typed_error():
    h = _box_hierarchy()
    for c in compiled_cascades():
        with pytest.raises(InputValueError, match="inequality rows"):
            cascade_resolver(c).solve(h)
    if CASCADES:
        with pytest.raises(InputValueError, match="QP-native"):
            CascadeResolver(CASCADES[0], qp_native=True).solve(h)
    with pytest.raises(InputValueError, match="damping"):
        PinvResolver(damping=0.1).solve(h)


def test_the_equality_view_of_a_hierarchy_with_inequality_rows_is_refused():
    h = _box_hierarchy()
    for view in (h.stacked, h.levels[0].stacked, h.levels[0].split, h.levels[0].tasks[0].effective):
        with pytest.raises(InputValueError, match="inequality rows"):
            view()
    G, g = h.levels[0].inequality_rows()
    np.testing.assert_array_equal(G, np.vstack([np.eye(2), -np.eye(2)]))
    np.testing.assert_array_equal(g, [1, 1, 1, 1])
    assert h.levels[0].equality_rows()[0].shape == (0, 2)
    assert h.has_inequalities and not h.levels[1].has_inequalities
    np.testing.assert_allclose(h.residuals(np.array([3.0, 0.0])), [2.0, 1.0])


def test_bad_inequality_input_is_a_typed_error_naming_the_task():
    with pytest.raises(InputValueError, match="'lim'.*switching"):
        Task(np.eye(2), np.ones(2), "lim", switching=np.ones(2), inequality=True)
    with pytest.raises(InputTypeError, match="'lim'.inequality"):
        Task(np.eye(2), np.ones(2), "lim", inequality="yes")
    with pytest.raises(InputValueError, match="'box' row 1: lower bound 2.0 > upper bound 1.0"):
        Task.bounds(np.eye(2), [0, 2], [1, 1], "box")
    with pytest.raises(InputValueError, match="lower or an upper"):
        Task.bounds(np.eye(2), name="box")
    with pytest.raises(InputValueError, match=r"'box'.upper\[0\].*nan"):
        Task.bounds(np.eye(2), upper=[np.nan, 1], name="box")
    with pytest.raises(InputValueError, match="every bound is infinite"):
        Task.bounds(np.eye(2), -np.inf, np.inf, "box")
    with pytest.raises(ShapeError):
        Task.bounds(np.eye(2), upper=[1, 2, 3], name="box")


def test_two_sided_bounds_keep_only_the_finite_sides():
    t = Task.bounds(np.eye(3), lower=[-1, -np.inf, 0], upper=[1, 2, np.inf], name="box")
    assert t.inequality and t.kind == "inequality" and "inequality" in repr(t)
    np.testing.assert_array_equal(t.A, [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, 0, -1]])
    np.testing.assert_array_equal(t.b, [1, 2, 1, 0])


@pytest.mark.parametrize("backend", ["pinv", *CASCADES[:1]])
def test_an_inequality_row_changed_after_construction_is_named(backend):
    # a NaN bound compares false: unchecked, the row would pass for one that is met
    h = _box_hierarchy()
    h.levels[0].tasks[0].b[1] = np.nan
    with pytest.raises(NonFiniteError, match=r"'box'.b.*\(1,\)"):
        resolver(backend, "reduced").solve(h)


def test_the_qpbench_recording_keeps_inequality_rows(tmp_path):
    # the layout names each task's kind: replayed, an inequality row comes back as one (not as
    # an equality), next to switching and equality rows, and solves to the recorded x
    from stc.app.qpbench.record import load, save

    sw = Task(np.array([[1.0, 1.0]]), np.array([0.5]), "sw", switching=[1.0])
    h = Hierarchy([Level([Task.bounds(np.eye(2), -1, 1, "box"), sw]), _box_hierarchy().levels[1]])
    sol = PinvResolver().solve(h)
    path = save(tmp_path / "r.hierarchies.npz", [(h, sol)], {})
    (back,), x, _, _ = load(path)
    assert [t.kind for lv in back.levels for t in lv.tasks] == [
        "inequality",
        "switching",
        "equality",
    ]
    np.testing.assert_array_equal(back.levels[0].tasks[0].A, h.levels[0].tasks[0].A)
    np.testing.assert_allclose(PinvResolver().solve(back).x, x[0], atol=1e-12)


def test_a_row_dropped_that_blocks_at_once_is_kept():
    # 003's discrete rows (spray run with the joint speed rows, solves 3278, 3283, 7784 and 7803
    # of 24000): a joint speed bound and a canvas plane met together at level 1, under a
    # tracking level met exactly and an RR level 1.7e-6 from met; the loop dropped the speed
    # row, which blocked the next step at a step of 7e-17, and circled. Kept, the loop ends
    # where the cascades end.
    from pathlib import Path

    from solvers.draws import relative_disagreement
    from solvers.registry import cascade_resolver
    from stc.app.qpbench.record import load

    hs, _, _, _ = load(Path(__file__).parent / "data" / "spray_discrete_degenerate.hierarchies.npz")
    for h in hs:
        sol = PinvResolver().solve(h)
        assert sol.found, sol.message
        for backend in ("daqp", "quadprog"):
            ref = cascade_resolver(backend).solve(h)
            assert ref.found, ref.message
            assert relative_disagreement(sol.x, ref.x) <= 1e-12
