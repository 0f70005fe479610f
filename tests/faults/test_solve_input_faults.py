"""Fault 33: what a resolver is handed at solve time: not a Hierarchy, or a Task whose arrays
changed after it was built (stc/hierarchy_check.py). Never a raw traceback, never a wrong
answer marked solved: the typed error names the task, the field and the value."""

import numpy as np
import pytest

from solvers import make_resolver
from solvers.pinv import PinvResolver
from stc.errors import InputTypeError, NonFiniteError, ShapeError
from stc.hierarchy import Hierarchy, Level, Task

RESOLVERS = {
    "pinv-jacobi": lambda: PinvResolver(),
    "pinv-lapack": lambda: PinvResolver(kernel="lapack"),
    "cascade-reduced": lambda: make_resolver("cascade", backend="daqp"),
    "cascade-frozen": lambda: make_resolver("cascade", backend="daqp", form="frozen"),
    "daqp-c": lambda: make_resolver("cascade", backend="daqp-c"),
}


def _hierarchy():
    rng = np.random.default_rng(33)
    top = Task(rng.standard_normal((2, 4)), rng.standard_normal(2), "top")
    low = Task(rng.standard_normal((3, 4)), rng.standard_normal(3), "low")
    return Hierarchy([Level([top]), Level([low])]), top


def _nan_in_A(t):
    t.A[0, 1] = np.nan


def _inf_in_b(t):
    t.b[1] = np.inf


def _more_columns(t):
    t.A = np.ones((2, 5))


def _more_rows(t):
    t.A = np.ones((3, 4))


def _longer_b(t):
    t.b = np.ones(5)


def _a_list(t):
    t.A = t.A.tolist()


CHANGES = [
    (_nan_in_A, NonFiniteError, r"task 'top'\.A: non-finite value nan at index \(0, 1\)"),
    (_inf_in_b, NonFiniteError, r"task 'top'\.b: non-finite value inf at index \(1,\)"),
    (_more_columns, ShapeError, r"level 1 \('low'\): expected shape \(\*, 5\), got \(3, 4\)"),
    (_more_rows, ShapeError, r"task 'top'\.b: expected shape \(3\), got \(2,\)"),
    (_longer_b, ShapeError, r"task 'top'\.b: expected shape \(2\), got \(5,\)"),
    (_a_list, InputTypeError, r"task 'top'\.A: changed after the Task was built to a list"),
]


@pytest.mark.parametrize("name", RESOLVERS)
@pytest.mark.parametrize("change, error, needle", CHANGES, ids=[c[0].__name__ for c in CHANGES])
def test_33_task_changed_after_construction(name, change, error, needle):
    resolver = RESOLVERS[name]()
    h, top = _hierarchy()
    reference = resolver.solve(h)
    assert reference.found
    change(top)
    with pytest.raises(error, match=needle):
        resolver.solve(h)
    fresh, _ = _hierarchy()  # the resolver is not left broken (warm starts: last bits may move)
    np.testing.assert_allclose(resolver.solve(fresh).x, reference.x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", RESOLVERS)
@pytest.mark.parametrize("arg", [None, [], "hierarchy", 3.0])
def test_33_solve_of_a_non_hierarchy_is_a_type_error(name, arg):
    resolver = RESOLVERS[name]()
    with pytest.raises(
        InputTypeError, match=rf"solve: expected a Hierarchy, got {type(arg).__name__}"
    ):
        resolver.solve(arg)
    t = Task(np.eye(2), np.ones(2))
    with pytest.raises(InputTypeError, match="expected a Hierarchy, got Level"):
        resolver.solve(Level([t]))
