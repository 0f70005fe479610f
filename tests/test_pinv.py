"""The recursive pseudoinverse (000 eq. (6)-(7)) against an independent lexicographic solve."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers import make_resolver
from solvers.draws import PROFILES, draw_hierarchy
from solvers.pinv import PinvResolver
from stc.errors import ConfigError
from stc.hierarchy import Hierarchy, Level, Status, Task


def lexicographic_reference(h: Hierarchy) -> np.ndarray:
    """Exact prioritized least squares by explicit null-space bases (scipy), no truncation."""
    x, Z = np.zeros(h.n), np.eye(h.n)
    for lv in h.levels:
        A, b = lv.stacked()
        if Z.shape[1] == 0:
            break
        M = A @ Z
        floor = 1e-9 * max(np.linalg.norm(A), 1e-300)
        U, s, Vt = np.linalg.svd(M, full_matrices=True)
        r = int(np.sum(s > floor))
        z = Vt[:r].T @ ((U[:, :r].T @ (b - A @ x)) / s[:r])
        x = x + Z @ z
        Z = Z @ Vt[r:].T
    return x


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(PROFILES[:4]))
def test_exact_pinv_equals_lexicographic_least_squares(seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    x = PinvResolver(rtol=0.0).solve(h).x
    ref = lexicographic_reference(h)
    assert np.linalg.norm(x - ref) <= 1e-9 * max(1.0, np.linalg.norm(ref))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(PROFILES[:4]))
def test_adding_a_lower_level_never_changes_higher_residuals(seed, profile):
    # Exact only without truncation: a direction dropped by the rtol rule stays in the null-space
    # projector of 000 eq. (7), so a lower level may move along it (by design of the paper's
    # scheme; see docs/formulations.md). rtol = 0 keeps every direction above the noise floor;
    # the near-singular profile is left out because without truncation its levels keep singular
    # values down to 1e-6 and answers of |x| ~ 1e5, where rounding alone moves residuals by 1e-4.
    rng = np.random.default_rng(seed)
    h = draw_hierarchy(rng, profile)
    extra = Level([Task(rng.standard_normal((5, h.n)), rng.standard_normal(5), "extra")])
    r = PinvResolver(rtol=0.0)
    sol = r.solve(h)
    longer = r.solve(Hierarchy([*h.levels, extra]))
    # rounding scales with the size of the answer (a badly conditioned extra level takes a long
    # step in the remaining free space)
    atol = 1e-10 * max(1.0, float(np.linalg.norm(sol.x)), float(np.linalg.norm(longer.x)))
    np.testing.assert_allclose(longer.level_residuals[:-1], sol.level_residuals, atol=atol)


def test_truncation_drops_small_singular_values_as_000_section_7():
    # one level, singular values 1 and 1e-3: with rtol 1e-2 the second direction is dropped
    A = np.diag([1.0, 1e-3])
    h = Hierarchy([Level([Task(A, [1.0, 1.0])])])
    sol = PinvResolver(rtol=1e-2).solve(h)
    np.testing.assert_allclose(sol.x, [1.0, 0.0])
    assert sol.level_ranks == (1,)
    np.testing.assert_allclose(PinvResolver(rtol=1e-4).solve(h).x, [1.0, 1e3])


def test_damping_acts_on_the_step_not_the_projector():
    # level 1 fixes x0; a damped solve must still leave level 2 unable to move x0
    h = Hierarchy([Level([Task([[1.0, 0.0]], [1.0])]), Level([Task([[1.0, 1.0]], [5.0])])])
    x = PinvResolver(damping=0.1).solve(h).x
    lam = 0.1
    assert x[0] == pytest.approx(1.0 / (1.0 + lam**2))  # damped step of level 1
    assert x[1] == pytest.approx((5.0 - x[0]) / (1.0 + lam**2))  # level 2 moves x1 only


def test_zero_level_and_overconstrained_levels():
    n = 4
    h = Hierarchy(
        [
            Level([Task(np.eye(n), np.arange(n, dtype=float))]),
            Level([Task(np.zeros((2, n)), [1.0, 1.0])]),
            Level([Task(np.ones((1, n)), [100.0])]),
        ]
    )
    sol = make_resolver("pinv").solve(h)
    np.testing.assert_allclose(sol.x, np.arange(n))
    assert sol.level_ranks == (4, 0, 0)


def test_bad_options_are_config_errors():
    with pytest.raises(ConfigError, match="resolver.rtol"):
        PinvResolver(rtol=-1)
    with pytest.raises(ConfigError, match="resolver.damping"):
        PinvResolver(damping=float("nan"))
    with pytest.raises(ConfigError, match="resolver.backend"):
        make_resolver("pinv", backend="daqp")


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), profile=st.sampled_from(PROFILES))
def test_compiled_jacobi_kernel_equals_the_lapack_reference(seed, profile):
    h = draw_hierarchy(np.random.default_rng(seed), profile)
    fast = PinvResolver(kernel="jacobi").solve(h)
    ref = PinvResolver(kernel="lapack").solve(h)
    assert fast.found and fast.level_ranks == ref.level_ranks
    scale = max(1.0, float(np.linalg.norm(ref.x)))
    assert np.linalg.norm(fast.x - ref.x) <= 1e-10 * scale
    np.testing.assert_allclose(fast.level_residuals, ref.level_residuals, atol=1e-10 * scale)


@pytest.mark.parametrize("kernel", PinvResolver.KERNELS)
def test_damped_kernels_agree(kernel):
    h = Hierarchy([Level([Task([[1.0, 0.0]], [1.0])]), Level([Task([[1.0, 1.0]], [5.0])])])
    x = PinvResolver(damping=0.1, kernel=kernel).solve(h).x
    assert x[0] == pytest.approx(1.0 / 1.01)


def test_levels_below_a_full_rank_stack_get_rank_zero_and_reuse_buffers():
    """No free space left: the kernel skips the level (rank 0), as the LAPACK path decides."""
    rng = np.random.default_rng(7)
    r, ref = PinvResolver(), PinvResolver(kernel="lapack")
    for _ in range(3):  # the same shapes: the resolver's buffers are reused between solves
        A1, A2 = rng.standard_normal((4, 6)), rng.standard_normal((3, 6))
        h = Hierarchy(
            [
                Level([Task(A1, rng.standard_normal(4))]),
                Level([Task(A2, rng.standard_normal(3))]),
                Level([Task(np.eye(6), rng.standard_normal(6))]),
            ]
        )
        sol, want = r.solve(h), ref.solve(h)
        assert sol.level_ranks == want.level_ranks == (4, 2, 0)
        np.testing.assert_allclose(sol.x, want.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(sol.level_residuals, want.level_residuals, atol=1e-12)
        assert sol.x is not r.solve(h).x  # each Solution owns its x


@pytest.mark.parametrize("kernel", PinvResolver.KERNELS)
def test_an_overflowing_answer_is_a_failure_not_a_number(kernel):
    """x = b / s with s = 1e-150 and b = 1e300 is Inf: reported as FAILED with a NaN x."""
    h = Hierarchy([Level([Task(np.array([[1e-150, 0.0]]), np.array([1e300]))])])
    with np.errstate(over="ignore", invalid="ignore"):
        sol = PinvResolver(kernel=kernel).solve(h)
    assert sol.status is Status.FAILED and np.isnan(sol.x).all()
    assert "not finite" in sol.message and sol.failed_level == 0


def test_a_level_with_one_free_direction_left_equals_the_svd_path():
    """7 DOF, 3 + 3 rows above: the last level sees one free direction (N = z z^T), taken
    without an SVD; ranks and answer as LAPACK's, damped or not, kept or dropped."""
    rng = np.random.default_rng(11)
    for damping in (0.0, 0.1):
        fast, ref = PinvResolver(damping=damping), PinvResolver(damping=damping, kernel="lapack")
        for k in range(20):
            A3 = rng.standard_normal((7, 7)) if k % 5 else np.zeros((7, 7))  # zero: rank 0
            h = Hierarchy(
                [
                    Level([Task(rng.standard_normal((3, 7)), rng.standard_normal(3))]),
                    Level([Task(rng.standard_normal((3, 7)), rng.standard_normal(3))]),
                    Level([Task(A3, rng.standard_normal(7))]),
                ]
            )
            sol, want = fast.solve(h), ref.solve(h)
            assert sol.level_ranks == want.level_ranks == (3, 3, 1 if k % 5 else 0)
            np.testing.assert_allclose(sol.x, want.x, rtol=0, atol=1e-12)


def test_the_per_level_path_and_the_stacked_path_agree():
    """Levels handed over as they are (C arrays) or stacked (a read-only, an F-ordered or a
    switching task sends the hierarchy down the stacked path): the same answer bit for bit."""
    rng = np.random.default_rng(3)
    A1, A2, b1, b2 = rng.standard_normal((3, 7)), rng.standard_normal((6, 7)), *rng.random((2, 3))
    b2 = rng.standard_normal(6)
    ro = A2.copy()
    ro.flags.writeable = False
    r = PinvResolver()
    base = r.solve(Hierarchy([Level([Task(A1, b1)]), Level([Task(A2, b2)])]))
    for A2_variant in (ro, np.asfortranarray(A2)):
        other = r.solve(Hierarchy([Level([Task(A1, b1)]), Level([Task(A2_variant, b2)])]))
        np.testing.assert_array_equal(other.x, base.x)
        assert other.level_ranks == base.level_ranks
    switching = r.solve(
        Hierarchy([Level([Task(A1, b1, switching=[1.0, 1.0, 1.0])]), Level([Task(A2, b2)])])
    )
    np.testing.assert_array_equal(switching.x, base.x)
