"""The cascade equals pinv on every available backend, over every draw profile (property tests)."""

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solvers import available_backends, make_resolver
from solvers.cascade import CascadeResolver
from solvers.draws import PROFILES, draw_hierarchy, relative_disagreement
from solvers.pinv import PinvResolver
from stc.errors import ConfigError, SolverNotFound
from stc.hierarchy import Hierarchy, Level, Status, Task

BACKENDS = available_backends()
FAST = [b for b in BACKENDS if not b.startswith("qpsolvers:")]  # the generic path is slower


def test_at_least_six_backends_are_available():
    assert len(BACKENDS) >= 6, BACKENDS


@pytest.mark.parametrize("backend", BACKENDS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(PROFILES))
def test_cascade_equals_pinv(backend, seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    ref = PinvResolver().solve(h)
    cascade = CascadeResolver(backend)
    sol = cascade.solve(h)
    assert sol.found, sol.message
    assert sol.level_ranks == ref.level_ranks  # the same rank decisions
    assert relative_disagreement(sol.x, ref.x) <= max(1e-9, cascade.accuracy)


@pytest.mark.parametrize("backend", FAST)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(PROFILES))
def test_frozen_form_equals_reduced_form(backend, seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    frozen = CascadeResolver(backend, form="frozen").solve(h)
    ref = PinvResolver().solve(h)
    assert frozen.found, frozen.message
    assert relative_disagreement(frozen.x, ref.x) <= 1e-8


@pytest.mark.parametrize("backend", FAST + ["pinv"])
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_inactive_switching_rows_change_nothing(backend, seed):
    rng = np.random.default_rng(seed)
    h = draw_hierarchy(rng, "full_rank")
    # insert a switching task that is off, with wild rows, at a random level
    k = int(rng.integers(0, len(h)))
    off = Task(1e3 * rng.standard_normal((3, h.n)), rng.standard_normal(3), "off", [0, 0, 0])
    levels = list(h.levels)
    levels[k] = Level([*levels[k].tasks, off])
    r = make_resolver("pinv") if backend == "pinv" else make_resolver("cascade", backend=backend)
    a, b = r.solve(h), r.solve(Hierarchy(levels))
    assert a.found and b.found
    assert relative_disagreement(b.x, a.x) <= 1e-9


def test_active_switching_row_is_an_equality_and_qp_native_an_inequality():
    # x in R^2; level 1: switching row x0 <= -1 (active); level 2: track x = (1, 1)
    sw = Task([[1.0, 0.0]], [-1.0], "phi", switching=[1])
    track = Task(np.eye(2), [1.0, 1.0], "track")
    h = Hierarchy([Level([sw]), Level([track])])
    np.testing.assert_allclose(make_resolver("pinv").solve(h).x, [-1.0, 1.0], atol=1e-12)
    native = make_resolver("cascade", backend="daqp", qp_native=True).solve(h)
    assert native.found
    np.testing.assert_allclose(native.x, [-1.0, 1.0], atol=1e-6)  # bound active: same here
    # with the target inside the constraint the inequality is slack: native tracks freely
    h2 = Hierarchy([Level([sw]), Level([Task(np.eye(2), [-3.0, 1.0], "track")])])
    np.testing.assert_allclose(make_resolver("pinv").solve(h2).x, [-1.0, 1.0], atol=1e-12)
    native2 = make_resolver("cascade", backend="daqp", qp_native=True).solve(h2)
    np.testing.assert_allclose(native2.x, [-3.0, 1.0], atol=1e-6)


@pytest.mark.parametrize("backend", FAST)
def test_infeasible_native_level_is_reported_never_zero(backend):
    # x0 <= -1 and -x0 <= -1 (x0 >= 1) at once: infeasible at level 1
    sw = Task([[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0], "phi", switching=[1, 1])
    h = Hierarchy([Level([sw]), Level([Task(np.eye(2), [1.0, 1.0])])])
    sol = make_resolver("cascade", backend=backend, qp_native=True).solve(h)
    assert not sol.found
    assert sol.status in (Status.INFEASIBLE, Status.FAILED, Status.INACCURATE)
    assert sol.failed_level == 0
    assert np.all(np.isnan(sol.x))  # never a silent zero command
    assert backend in sol.message


def test_lower_level_failure_keeps_the_higher_levels():
    # level 2 infeasible in the QP-native variant; level 1 answer must be kept, status degraded
    track = Task([[1.0, 0.0]], [2.0], "track")
    sw = Task([[0.0, 1.0], [0.0, -1.0]], [-1.0, -1.0], "phi", switching=[1, 1])
    h = Hierarchy([Level([track]), Level([sw])])
    sol = make_resolver("cascade", backend="quadprog", qp_native=True).solve(h)
    assert sol.status is Status.DEGRADED and sol.failed_level == 1
    np.testing.assert_allclose(sol.x, [2.0, 0.0], atol=1e-9)


def test_unknown_backend_lists_the_available_ones():
    with pytest.raises(SolverNotFound, match="daqp"):
        make_resolver("cascade", backend="gurobi-ultra")
    with pytest.raises(SolverNotFound, match="pinv"):
        make_resolver("lsqr")
    with pytest.raises(ConfigError, match="resolver.backend"):
        make_resolver("cascade")
    with pytest.raises(ConfigError, match="resolver.form"):
        make_resolver("cascade", backend="daqp", form="stacked")


# --- the compiled reduced form: solvers.cascade_projector, cascade_kernel, qp.kkt -------------


def _draws(count: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    for k in range(count):
        yield draw_hierarchy(rng, PROFILES[k % len(PROFILES)])


def test_rank_decisions_equal_truncated_svd_and_pinv_on_the_draws():
    fast, lapack, jacobi = CascadeResolver("daqp"), PinvResolver(kernel="lapack"), PinvResolver()
    for h in _draws(150):
        ranks = fast.solve(h).level_ranks
        assert ranks == lapack.solve(h).level_ranks  # truncated_svd of A_i N_{i-1}
        assert ranks == jacobi.solve(h).level_ranks


def test_level_kernel_is_the_truncated_svd_of_the_projected_rows():
    from solvers.cascade_kernel import step
    from solvers.cascade_projector import _Buffers
    from solvers.pinv_kernel import unit_scale
    from stc.rank import NOISE_FLOOR, truncated_svd

    rtol = 1e-2
    for h in _draws(60, seed=11):
        levels = [lv.stacked() for lv in h.levels]
        buf = _Buffers(h.n, tuple(A.shape[0] for A, _ in levels))
        N, lo, free = np.eye(h.n), 0, h.n
        for i, (A, b) in enumerate(levels):
            if free == 0:  # skipped by the resolver: rank 0 (below the noise floor)
                assert truncated_svd(A @ N, rtol, np.linalg.norm(A)).rank == 0
                continue
            r, converged, alpha, *_ = step(
                A, b, lo, free == h.n, buf.x, buf.x_new, buf.mats, buf.R, buf.vecs, buf.C[i],
                buf.d[i], buf.A, buf.b, rtol, NOISE_FLOOR, buf.P, buf.q, *buf.no_answer,
            )  # fmt: skip
            free -= r
            assert converged
            svd = truncated_svd(A @ N, rtol, np.linalg.norm(A))
            assert r == svd.rank
            if r:  # the QP the backend sees is of order 1: rows and right-hand side
                assert 0.5 <= np.linalg.norm(buf.C[i][:r], axis=1).max() < 1.0
                assert 0.5 <= np.abs(buf.d[i][:r]).max() < 1.0 or not buf.d[i][:r].any()
            # undo the equilibration (powers of two: exact) to compare with the SVD
            row = unit_scale(svd.s[0]) if r else 1.0
            C, d = buf.C[i][:r] / row, buf.d[i][:r] * alpha / row
            scale = max(1.0, float(svd.s[0])) if r else 1.0
            s = np.sort(np.linalg.norm(C, axis=1))[::-1]
            np.testing.assert_allclose(s, svd.s, rtol=1e-10, atol=1e-12 * scale)
            # the rows span the kept directions with their weights: C^T C = V_r S^2 V_r^T
            np.testing.assert_allclose(
                C.T @ C, (svd.Vt.T * svd.s**2) @ svd.Vt, atol=1e-10 * scale**2
            )
            if r:  # x stays 0 here: the minimum-norm C dx = d is the pinv step from 0
                dx = C.T @ np.linalg.solve(C @ C.T, d)
                np.testing.assert_allclose(
                    dx, svd.Vt.T @ ((svd.U.T @ b) / svd.s), atol=1e-9 * max(1, np.abs(dx).max())
                )
            N = N - (N @ svd.Vt.T) @ svd.Vt  # 000 eq. (7)
            np.testing.assert_allclose(buf.mats[0, : h.n], N, atol=1e-10)
            lo += A.shape[0]


def test_levels_below_an_exhausted_free_space_are_skipped_with_rank_zero():
    rng = np.random.default_rng(3)
    n = 7
    for sizes in ((7, 3, 7), (3, 4, 5, 2), (2, 5, 1)):
        h = Hierarchy(
            [Level([Task(rng.standard_normal((m, n)), rng.standard_normal(m))]) for m in sizes]
        )
        sol = CascadeResolver("daqp").solve(h)
        ref = PinvResolver(kernel="lapack").solve(h)
        assert sol.found and sol.level_ranks == ref.level_ranks
        assert sum(sol.level_ranks) == n and sol.level_ranks[-1] == 0
        np.testing.assert_allclose(sol.level_residuals, h.residuals(sol.x), rtol=1e-12, atol=1e-13)
        assert relative_disagreement(sol.x, ref.x) <= 1e-12


@pytest.mark.parametrize("backend", FAST)
def test_one_resolver_over_changing_hierarchies_keeps_agreeing(backend):
    # the per-shape buffers, the cached QPs and the backends' update paths, tick after tick
    cascade, pinv = CascadeResolver(backend), PinvResolver()
    solutions = []
    for h in [*_draws(20, seed=5), *_draws(10, seed=5)]:  # new shapes, then the same again
        sol, ref = cascade.solve(h), pinv.solve(h)
        assert sol.found, sol.message
        assert relative_disagreement(sol.x, ref.x) <= 1e-9
        solutions.append((sol, sol.x.copy(), sol.level_residuals.copy()))
    for sol, x, res in solutions:  # no answer shares memory with the buffers
        np.testing.assert_array_equal(sol.x, x)
        np.testing.assert_array_equal(sol.level_residuals, res)


def test_compiled_kkt_accuracy_equals_the_numpy_metric():
    from solvers.qp.base import QPProblem, QPResult, _accuracy_numpy
    from solvers.qp.kkt import equality_accuracy

    rng = np.random.default_rng(0)
    poisons = [None, "x_nan", "x_inf", "y_nan", "y_inf", "b_nan", "A_inf", "q_nan"]
    for k in range(400):
        n, m = int(rng.integers(1, 9)), int(rng.integers(0, 6))
        B = rng.standard_normal((n, n))
        P = B @ B.T + np.eye(n) if k % 2 else np.eye(n)
        q = rng.standard_normal(n) * (k % 3 > 0)
        A, b = rng.standard_normal((m, n)) * 10.0 ** rng.integers(-3, 4), rng.standard_normal(m)
        x, y = rng.standard_normal(n), (rng.standard_normal(m) if k % 5 else None)
        poison = poisons[k % len(poisons)]
        target = {"x": x, "y": y, "b": b, "A": A, "q": q}.get(
            poison.split("_")[0] if poison else ""
        )
        if target is not None and target.size:
            target.flat[int(rng.integers(target.size))] = np.nan if "nan" in poison else np.inf
        p = QPProblem(P, q, A, b, np.zeros((0, n)), np.zeros(0))
        fast = equality_accuracy(p, x, y)
        with np.errstate(invalid="ignore"):
            slow = _accuracy_numpy(p, x, QPResult(x, "solved", y=y))
        assert fast is not None
        assert fast[0] == bool(np.all(np.isfinite(x)))
        for got, want in ((fast[1], slow.eq), (fast[2], slow.dual)):
            if want is None or np.isnan(want):
                assert got is None if want is None else np.isnan(got)
            else:
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-300)
    # outside its reach it declines, and the numpy path measures
    p = QPProblem(np.eye(2), np.zeros(2), np.ones((1, 2)), np.ones(1), np.ones((1, 2)), np.ones(1))
    assert equality_accuracy(p, np.zeros(2), np.zeros(1)) is None  # inequalities
    p = QPProblem(np.eye(2, dtype=int), np.zeros(2), np.ones((1, 2)), np.ones(1),
                  np.zeros((0, 2)), np.zeros(0))  # fmt: skip
    assert equality_accuracy(p, np.zeros(2), np.zeros(1)) is None  # integer data
    p = QPProblem(
        np.eye(2), np.zeros(2), np.ones((1, 2)), np.ones(1), np.zeros((0, 2)), np.zeros(0)
    )
    assert equality_accuracy(p, np.zeros(2), np.zeros(3)) is None  # y of the wrong length


class _Corrupting:
    """Fault injection: a real backend whose answer on one call (counted from ``reset``) is
    corrupted in one way; everything else passes through."""

    def __init__(self, name: str, call: int, how: str):
        from solvers.qp import make_backend

        self.inner = make_backend(name)
        self.name, self.tolerances, self.accuracy = name, self.inner.tolerances, self.inner.accuracy
        self.call, self.how, self.count = call, how, 0

    def reset(self):
        self.count = 0

    def solve(self, problem, state=None):
        from solvers.qp.base import QPResult

        result, state = self.inner.solve(problem, state)
        self.count += 1
        if self.count - 1 != self.call:
            return result, state
        x, y = result.x.copy(), None if result.y is None else result.y.copy()
        how = self.how
        if how == "none":
            return QPResult(None, "failed", "injected: no answer"), state
        if how == "nan":
            x[0] = np.nan
        elif how == "shape":
            x = np.append(x, 0.0)
        elif how == "primal":
            x = x + 1e-3 * problem.A[0]  # along a constraint row: breaks A x = b
        elif how == "dual" and y is not None:
            y = y + 1e-3
        elif how == "no_y":
            y = None
        elif how == "list":
            x = list(x)
        status = "infeasible" if how == "infeasible" else result.status
        return QPResult(x, status, f"injected {how}", y, result.z, result.iterations), state


@pytest.mark.parametrize("backend", ["daqp", "quadprog", "proxsuite"])
@pytest.mark.parametrize(
    "how", ["none", "nan", "shape", "primal", "dual", "no_y", "list", "infeasible"]
)
def test_a_corrupted_answer_fails_the_same_way_on_both_paths(backend, how):
    h = Hierarchy(
        [
            Level([Task(np.random.default_rng(1).standard_normal((3, 7)), np.ones(3))]),
            Level([Task(np.random.default_rng(2).standard_normal((3, 7)), np.ones(3))]),
            Level([Task(np.eye(7), np.arange(7.0))]),
        ]
    )
    for call in (0, 1, 2):  # level 0 (nothing kept), a middle level, the last level
        fast, general = CascadeResolver(backend), CascadeResolver(backend)
        fast.backend = _Corrupting(backend, call, how)
        general.backend = _Corrupting(backend, call, how)
        a, b = fast.solve(h), general._solve_general(h)
        assert (a.status, a.failed_level, a.level_ranks) == (b.status, b.failed_level,
                                                             b.level_ranks)  # fmt: skip
        # same reason; its figures may differ (the general path's QP is in k <= n coordinates)
        assert re.sub(r"\d[\d.e+-]*", "#", a.message) == re.sub(r"\d[\d.e+-]*", "#", b.message)
        np.testing.assert_allclose(a.x, b.x, atol=1e-9, equal_nan=True)
        if how in ("no_y", "list"):  # still a valid answer: solved, no dual check without y
            assert a.found
        else:
            assert a.failed_level == call and not a.found


@pytest.mark.parametrize("name", BACKENDS)
def test_backends_take_read_only_data_and_its_updates(name):
    # the cascade sends its constant P = I, q = 0 (and empty G, h) read-only, the same objects
    # every tick, with new rows each time: each answer must still be the exact one
    from solvers.qp import make_backend
    from solvers.qp.base import QPProblem, check

    def ro(a):
        a = np.array(a, dtype=float)
        a.flags.writeable = False
        return a

    backend, rng, n = make_backend(name), np.random.default_rng(4), 6
    P, q, G, h = ro(np.eye(n)), ro(np.zeros(n)), ro(np.zeros((0, n))), ro(np.zeros(0))
    state = None
    for _ in range(3):
        A, b = rng.standard_normal((3, n)), rng.standard_normal(3)
        problem = QPProblem(P, q, A, b, G, h)
        result, state = backend.solve(problem, state)
        assert check(problem, result, backend.accuracy)[0], result.raw_status
        np.testing.assert_allclose(result.x, A.T @ np.linalg.solve(A @ A.T, b), atol=1e-7)


def test_a_changed_dependency_recompiles_a_tracked_kernel(tmp_path):
    # numba's cache misses changes in functions imported from other files (numba docs); the
    # cascade kernel calls pinv's Jacobi and the KKT metric, so it is tracked (numba_deps)
    import os
    import subprocess
    import sys

    (tmp_path / "dep_mod.py").write_text("from numba import njit\n\n@njit(cache=True)\ndef f():\n"
                                         "    return 1\n")  # fmt: skip
    (tmp_path / "main_mod.py").write_text(
        "import dep_mod\nfrom numba import njit\nfrom dep_mod import f\n"
        "from solvers.numba_deps import track\n\n"
        "@njit(cache=True)\ndef g():\n    return f()\n\ntrack((g,), dep_mod)\nprint(g())\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.getcwd()])}

    def run() -> str:
        out = subprocess.run([sys.executable, "-c", "import main_mod"], env=env, cwd=tmp_path,
                             capture_output=True, text=True, check=True)  # fmt: skip
        return out.stdout.strip()

    assert run() == "1"
    assert run() == "1"  # from the cache
    (tmp_path / "dep_mod.py").write_text("from numba import njit\n\n@njit(cache=True)\ndef f():\n"
                                         "    return 2\n")  # fmt: skip
    assert run() == "2"
