"""Every available QP backend against the reference problems of ``qp_problems``.

Real solvers only. Each backend must reach its declared accuracy on every feasible problem (the
answer compared with the exact one, the residuals with ``base.check``), solve a second instance
of the same shape through the state it returned (its update/warm-start path), refuse the
infeasible problem, and never raise.
"""

from __future__ import annotations

import numpy as np
import pytest
from qp_problems import FEASIBLE, infeasible, reference_problems

from solvers.qp import EXPERIMENTAL, available, backend_names, make_backend, missing
from solvers.qp.base import QPProblem, QPStatus, check
from solvers.qp.warm import WarmStarted
from stc.errors import SolverNotFound

NAMES = available(experimental=True)  # the reference QPs hold for experimental ones too
# |x - x*| may exceed the residual by the conditioning of the KKT system; the reference problems
# are built with condition number 10, so a factor of 100 is ample.
X_FACTOR = 100.0


def _assert_matches(backend, ref, result) -> None:
    ok, why, acc = check(ref.problem, result, backend.accuracy)
    assert result.status == "solved", f"{ref.name}: {result.status} ({result.raw_status})"
    assert ok, f"{ref.name}: {why}"
    err = float(np.max(np.abs(result.x - ref.x)))
    assert err <= X_FACTOR * backend.accuracy, f"{ref.name}: |x - x*| = {err:.2e}"
    if result.z is not None and ref.problem.G.shape[0]:
        assert np.all(result.z >= -backend.accuracy), f"{ref.name}: negative z {result.z.min()}"


def test_some_backend_is_available():
    assert NAMES, f"no QP backend available; missing: {missing()}"


@pytest.mark.parametrize("name", NAMES)
def test_backend_declares_tight_settings(name):
    backend = make_backend(name)
    assert backend.name == name
    assert isinstance(backend.tolerances, dict)
    # certified backends promise 1e-9; an experimental one may declare a looser figure
    assert 0.0 < backend.accuracy <= (1e-9 if name not in EXPERIMENTAL else 1e-8)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kind", list(FEASIBLE))
def test_solves_reference_problem_and_its_update(name, kind):
    backend = make_backend(name)
    first = FEASIBLE[kind](0)
    result, state = backend.solve(first.problem)
    _assert_matches(backend, first, result)
    # Same shape, new data: goes through the stored solver's update path.
    second = FEASIBLE[kind](1)
    assert second.problem.shape_key == first.problem.shape_key
    result, state = backend.solve(second.problem, state)
    _assert_matches(backend, second, result)
    # And back again, from the warm start left by the second problem.
    result, _ = backend.solve(first.problem, state)
    _assert_matches(backend, first, result)


@pytest.mark.parametrize("name", NAMES)
def test_state_survives_a_change_of_shape(name):
    backend = make_backend(name)
    state = None
    for ref in reference_problems(2):
        if ref.feasible:
            result, state = backend.solve(ref.problem, state)
            _assert_matches(backend, ref, result)


@pytest.mark.parametrize("name", NAMES)
def test_reports_infeasible(name):
    backend = make_backend(name)
    state = None
    for seed in (0, 1):
        ref = infeasible(seed)
        result, state = backend.solve(ref.problem, state)
        ok, _, _ = check(ref.problem, result, backend.accuracy)
        assert result.status != "solved", result.raw_status
        assert not ok
        assert result.raw_status


@pytest.mark.parametrize("name", NAMES)
def test_bad_data_is_reported_not_raised(name):
    backend = make_backend(name)
    n = 3
    nan_problem = QPProblem(
        P=np.eye(n),
        q=np.array([np.nan, 0.0, 0.0]),
        A=np.ones((1, n)),
        b=np.ones(1),
        G=np.zeros((0, n)),
        h=np.zeros(0),
    )
    result, _ = backend.solve(nan_problem)
    assert not check(nan_problem, result, backend.accuracy)[0]


@pytest.mark.parametrize("name", NAMES)
def test_status_is_a_qpstatus(name):
    """Every backend reports a QPStatus member (not a bare string), answered or not."""
    backend = make_backend(name)
    state = None
    for ref in [FEASIBLE["pd_eq_ineq"](0), infeasible(0)]:
        result, state = backend.solve(ref.problem, state)
        assert type(result.status) is QPStatus, (ref.name, result.status)
    assert result.status != QPStatus.SOLVED  # the infeasible one


#: the backends that keep a solver object per shape (solvers.qp.warm)
WARM = [n for n in ("osqp", "piqp", "proxsuite") if n in NAMES]


@pytest.mark.parametrize("name", WARM)
def test_warm_backends_share_the_warm_state_skeleton(name):
    backend = make_backend(name)
    assert isinstance(backend, WarmStarted)
    first, second = FEASIBLE["pd_eq_ineq"](0), FEASIBLE["pd_eq_ineq"](1)
    _, state = backend.solve(first.problem)
    result, again = backend.solve(second.problem, state)
    assert again[1] is state[1]  # same shape: the kept object, updated and warm-started
    _assert_matches(backend, second, result)


@pytest.mark.skipif("proxsuite" not in NAMES, reason="proxsuite not installed")
def test_a_failed_warm_start_is_followed_by_a_cold_one():
    """A warm update the solver refuses (proxsuite raises: ``g`` of the wrong length, same shape
    key) is ``failed`` and drops the state: the next call builds a new object, cold, and solves."""
    backend = make_backend("proxsuite")
    first, second = FEASIBLE["pd_eq_ineq"](0), FEASIBLE["pd_eq_ineq"](1)
    _, state = backend.solve(first.problem)
    p = second.problem
    broken = QPProblem(p.P, p.q[:-1], p.A, p.b, p.G, p.h)
    assert broken.shape_key == p.shape_key  # the warm path is taken
    result, dropped = backend.solve(broken, state)
    assert result.status is QPStatus.FAILED and result.x is None and dropped is None
    result, fresh = backend.solve(p, dropped)
    assert fresh[1] is not state[1]  # a new solver object: the cold start
    _assert_matches(backend, second, result)


def test_unknown_backend_names_the_available_ones():
    with pytest.raises(SolverNotFound) as info:
        make_backend("nope")
    message = str(info.value)
    assert "nope" in message
    for name in NAMES:
        assert name in message


def test_missing_and_available_partition_the_known_names():
    assert set(NAMES) | set(missing()) == set(backend_names())
    assert not set(NAMES) & set(missing())
    for pip_name in missing().values():
        assert pip_name
