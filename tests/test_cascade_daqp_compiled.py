"""The daqp C binding (solvers.qp.daqp_capi) and the compiled cascade on it."""

import importlib.metadata
import re

import numpy as np
import pytest

from solvers import cascade_daqp_compiled as compiled
from solvers.cascade import CascadeResolver
from solvers.cascade_daqp_compiled import CompiledDaqpCascade
from solvers.draws import PROFILES, draw_hierarchy, relative_disagreement
from solvers.pinv import PinvResolver
from solvers.qp import daqp_capi, make_backend
from solvers.qp.base import QPResult
from stc.app.bench.cases import sawyer_hierarchies
from stc.errors import ConfigError, SolverNotFound
from stc.hierarchy import Hierarchy, Level, Status, Task

# --- the binding ----------------------------------------------------------------------------


def test_the_binding_passed_its_load_time_self_check():
    assert daqp_capi.AVAILABLE, daqp_capi.REASON
    assert daqp_capi._self_check() == ""  # and passes it again
    assert daqp_capi.ADDRESS


def test_the_binding_refuses_another_daqp_version(monkeypatch):
    monkeypatch.setattr(importlib.metadata, "version", lambda name: "0.10.1")
    assert "0.10.1" in daqp_capi._self_check()


def test_the_binding_refuses_a_settings_layout_that_disagrees_with_daqp(monkeypatch):
    wrong = dict(daqp_capi._DEFAULTS_F64)
    wrong[10], wrong[15] = wrong[15], "pivot_tol"  # a field at the wrong offset
    monkeypatch.setattr(daqp_capi, "_DEFAULTS_F64", wrong)
    assert "DAQPSettings" in daqp_capi._self_check()


def test_an_unusable_binding_makes_the_resolver_unavailable(monkeypatch):
    monkeypatch.setattr(daqp_capi, "AVAILABLE", False)
    monkeypatch.setattr(daqp_capi, "REASON", "layout unknown")
    with pytest.raises(SolverNotFound, match="layout unknown"):
        CompiledDaqpCascade()


def test_the_binding_equals_daqp_solve_on_random_equality_qps():
    import daqp

    rng = np.random.default_rng(3)
    settings = daqp_capi.settings_buffer(primal_tol=1e-10, dual_tol=1e-12, zero_tol=1e-14,
                                         iter_limit=10_000, eps_prox=0.0)  # fmt: skip
    for _ in range(50):
        n = int(rng.integers(2, 30))
        m = int(rng.integers(1, n + 1))
        A, b = rng.standard_normal((m, n)), rng.standard_normal(m)
        sense = np.full(m, daqp_capi.EQUALITY, np.intc)
        x, lam, flag, _ = daqp_capi.quadprog(np.eye(n), np.zeros(n), A, b, b, sense, settings)
        ref, _, ref_flag, info = daqp.solve(np.eye(n), np.zeros(n), A, b, b.copy(), sense.copy(),
                                            primal_tol=1e-10, dual_tol=1e-12, zero_tol=1e-14,
                                            iter_limit=10_000, eps_prox=0.0)  # fmt: skip
        assert flag == ref_flag
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(lam, info["lam"], rtol=0, atol=1e-12)


# --- the compiled cascade -------------------------------------------------------------------


def _draws(count: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    for k in range(count):
        yield draw_hierarchy(rng, PROFILES[k % len(PROFILES)])


def _assert_equal_to_pinv_and_projector(hierarchies):
    fast, projector, pinv = CompiledDaqpCascade(), CascadeResolver("daqp"), PinvResolver()
    for h in hierarchies:
        a, b, ref = fast.solve(h), projector.solve(h), pinv.solve(h)
        assert a.found and b.found, (a.message, b.message)
        assert a.level_ranks == ref.level_ranks == b.level_ranks
        assert relative_disagreement(a.x, ref.x) <= 1e-9
        assert relative_disagreement(a.x, b.x) <= 1e-9
        np.testing.assert_allclose(a.level_residuals, h.residuals(a.x), rtol=1e-9, atol=1e-12)
        assert a.extras["accuracy"] <= fast.accuracy and a.extras["backend"] == "daqp"


def test_equals_pinv_and_the_projector_cascade_on_the_draws():
    _assert_equal_to_pinv_and_projector(_draws(200))


def test_equals_pinv_and_the_projector_cascade_on_the_000_shaped_problem():
    _assert_equal_to_pinv_and_projector(sawyer_hierarchies(100))


def test_inactive_switching_rows_change_nothing():
    rng = np.random.default_rng(5)
    r = CompiledDaqpCascade()
    for h in _draws(20, seed=9):
        k = int(rng.integers(0, len(h)))
        off = Task(1e3 * rng.standard_normal((3, h.n)), rng.standard_normal(3), "off", [0, 0, 0])
        levels = list(h.levels)
        levels[k] = Level([*levels[k].tasks, off])
        a, b = r.solve(h), r.solve(Hierarchy(levels))
        assert a.found and b.found
        assert relative_disagreement(b.x, a.x) <= 1e-9


def test_only_the_reduced_equality_cascade_is_compiled():
    with pytest.raises(ConfigError, match="resolver.form"):
        CompiledDaqpCascade(form="frozen")
    with pytest.raises(ConfigError, match="resolver.form"):
        CompiledDaqpCascade(qp_native=True)
    with pytest.raises(ConfigError, match="resolver.rtol"):
        CompiledDaqpCascade(rtol=1.5)


def test_a_too_small_iteration_limit_fails_as_the_projector_cascade_does():
    h = sawyer_hierarchies(1)[0]
    a = CompiledDaqpCascade(iter_limit=1).solve(h)
    general = CascadeResolver("daqp")
    general.backend.tolerances["iter_limit"] = 1
    b = general.solve(h)
    assert (a.status, a.failed_level, a.level_ranks) == (b.status, b.failed_level, b.level_ranks)
    assert a.status is Status.INACCURATE and np.all(np.isnan(a.x))


class _Corrupting:
    """daqp whose answer on call ``call`` is corrupted as the compiled fault hook corrupts it."""

    def __init__(self, call: int, how: str):
        self.inner = make_backend("daqp")
        self.name, self.tolerances, self.accuracy = "daqp", self.inner.tolerances, 1e-9
        self.call, self.how, self.count = call, how, 0

    def solve(self, problem, state=None):
        result, state = self.inner.solve(problem, state)
        self.count += 1
        if self.count - 1 != self.call:
            return result, state
        x, y = result.x.copy(), result.y.copy()
        if self.how == "nan":
            x[0] = np.nan
        elif self.how == "primal":
            x = x + 1e-3 * problem.A[0]
        elif self.how == "dual":
            y = y + 1e-3
        else:  # daqp's own infeasibility flag: no answer
            return QPResult(None, "infeasible", "-1: infeasible"), state
        return QPResult(x, result.status, result.raw_status, y, result.z, result.iterations), state


_FAULTS = {"nan": compiled.FAULT_NAN, "primal": compiled.FAULT_PRIMAL,
           "dual": compiled.FAULT_DUAL, "infeasible": compiled.FAULT_INFEASIBLE}  # fmt: skip


def _normalised(message: str) -> str:
    return re.sub(r"\d[\d.e+-]*", "#", message.replace("cascade:daqp-c", "cascade:daqp"))


@pytest.mark.parametrize("how", list(_FAULTS))
def test_a_failed_level_gives_the_status_of_the_projector_cascade(how):
    h = Hierarchy(
        [
            Level([Task(np.random.default_rng(1).standard_normal((3, 7)), np.ones(3))]),
            Level([Task(np.random.default_rng(2).standard_normal((3, 7)), np.ones(3))]),
            Level([Task(np.eye(7), np.arange(7.0))]),
        ]
    )
    for level in (0, 1, 2):  # every level has rank > 0: call k is level k
        fast, reference = CompiledDaqpCascade(), CascadeResolver("daqp")
        fast._inject(level, _FAULTS[how])
        reference.backend = _Corrupting(level, how)
        a, b = fast.solve(h), reference.solve(h)
        assert (a.status, a.failed_level, a.level_ranks) == (b.status, b.failed_level,
                                                             b.level_ranks)  # fmt: skip
        assert _normalised(a.message) == _normalised(b.message)
        np.testing.assert_allclose(a.x, b.x, atol=1e-9, equal_nan=True)
        expected = {"infeasible": Status.INFEASIBLE}.get(how, Status.INACCURATE)
        assert a.status is (expected if level == 0 else Status.DEGRADED)
        fast._inject()
        assert fast.solve(h).found  # the hook is off again: the same buffers solve


def test_one_resolver_over_changing_shapes_keeps_agreeing():
    fast, pinv = CompiledDaqpCascade(), PinvResolver()
    for h in [*_draws(12, seed=5), *_draws(12, seed=5)]:  # more shapes than kept, then again
        a, ref = fast.solve(h), pinv.solve(h)
        assert a.found and a.level_ranks == ref.level_ranks
        assert relative_disagreement(a.x, ref.x) <= 1e-9


def test_selected_by_name_like_a_backend_and_checked_by_equiv():
    """`backend = "daqp-c"` in a config; `stc equiv` and `[compare] replay = ["all"]` include it
    (reduced form only)."""
    from solvers import make_resolver
    from solvers.equivalence import run_equivalence
    from solvers.registry import compiled_cascades
    from stc.errors import ConfigError

    assert "daqp-c" in compiled_cascades()
    r = make_resolver("cascade", backend="daqp-c", rtol=1e-2)
    assert r.name == "cascade:daqp-c"
    with pytest.raises(ConfigError):
        make_resolver("cascade", backend="daqp-c", form="frozen")
    res = run_equivalence(draws=12, seed=1, backends=["daqp", "daqp-c"])
    assert set(res) == {"cascade:daqp", "cascade:daqp:frozen", "cascade:daqp-c"}
    assert res["cascade:daqp-c"]["failures"] == 0 and res["cascade:daqp-c"]["max_rel"] <= 1e-9
