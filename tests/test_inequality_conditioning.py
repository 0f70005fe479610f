"""The equality QPs of the inequality rows' active-set loop are posed well conditioned.

At ``rtol = 0`` (the loop's polish, solvers/cascade_inequality.py) nothing bounds the condition
of a level's rows: nearly dependent working rows are inverted as they are. Scaled by one factor
per level, rows below 1e-4 of the largest fell under OSQP's, ProxQP's and PIQP's absolute
infeasibility tests, which called feasible QPs primal infeasible (draws 74 and 129 of
``stc equiv --profile inequality``, seed 0). Each row is now scaled by its own power of two
(``unit_rows``), and the frozen form poses a level's rows as the directions they fix in the free
space.
"""

import numpy as np
import pytest

from solvers.cascade_kernel import step, unit_rows
from solvers.cascade_projector import _Buffers
from solvers.draws import PROFILE_SETS, draw_hierarchy, relative_disagreement
from solvers.pinv import PinvResolver
from solvers.qp import available
from solvers.registry import cascade_resolver
from stc.hierarchy import Hierarchy, Level, Task
from stc.rank import NOISE_FLOOR, truncated_svd

#: the backends whose infeasibility tests refused those draws before
ADMM_IP = [b for b in ("osqp", "proxsuite", "piqp") if b in available()]


def _ill_conditioned_level(rng, m=6, n=9, smallest=1e-5):
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    s = np.geomspace(1.0, smallest, m)
    return (U * s) @ V[:, :m].T, rng.standard_normal(m)


def test_unit_rows_bring_each_row_to_unit_norm_and_keep_the_minimum_norm_step():
    rng = np.random.default_rng(4)
    A, b = _ill_conditioned_level(rng)
    buf = _Buffers(A.shape[1], (A.shape[0],))
    r, converged, alpha, *_ = step(
        A, b, 0, True, buf.x, buf.x_new, buf.mats, buf.R, buf.vecs, buf.C[0], buf.d[0],
        buf.A, buf.b, 0.0, NOISE_FLOOR, buf.P, buf.q, *buf.no_answer,
    )  # fmt: skip
    assert converged and r == A.shape[0]
    C0 = buf.C[0][:r].copy()
    assert np.linalg.cond(C0) > 1e4  # one factor for the level: the rows' ratios kept
    alpha = unit_rows(buf.C[0], buf.d[0], r, alpha)
    C, d = buf.C[0][:r], buf.d[0][:r]
    norms = np.linalg.norm(C, axis=1)
    assert np.all((0.5 <= norms) & (norms < 1.0))
    assert np.linalg.cond(C) < 2.0
    assert 0.5 <= np.abs(d).max() < 1.0
    # the same constraint: its minimum-norm point, lifted, is the pinv step from x = 0
    dx = alpha * np.linalg.lstsq(C, d, rcond=None)[0]
    svd = truncated_svd(A, 0.0, np.linalg.norm(A))
    ref = svd.Vt.T @ ((svd.U.T @ b) / svd.s)
    np.testing.assert_allclose(dx, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("form", ["reduced", "frozen"])
@pytest.mark.parametrize("backend", ADMM_IP)
def test_an_ill_conditioned_equality_level_at_rtol_0_is_answered(backend, form):
    # the polish's own resolver (unit_rows, rtol = 0) on a level of condition 1e5 under a level
    # above that shares its space (the frozen form stacks both)
    rng = np.random.default_rng(7)
    A, b = _ill_conditioned_level(rng)
    top = rng.standard_normal((2, A.shape[1]))
    h = Hierarchy([Level([Task(top, rng.standard_normal(2))]), Level([Task(A, b)])])
    ref = PinvResolver(rtol=0.0).solve(h)
    sol = cascade_resolver(backend, rtol=0.0, form=form, unit_rows=True).solve(h)
    assert sol.found, sol.message
    assert relative_disagreement(sol.x, ref.x) <= 1e-9


def _profile_draws(wanted):
    profiles, rng, out = PROFILE_SETS["inequality"], np.random.default_rng(0), {}
    for d in range(max(wanted) + 1):
        h = draw_hierarchy(rng, profiles[d % len(profiles)], 1e-2)
        if d in wanted:
            out[d] = h
    return out


@pytest.mark.parametrize("form", ["reduced", "frozen"])
@pytest.mark.parametrize("backend", ADMM_IP)
def test_the_draws_these_backends_refused_are_answered(backend, form):
    pinv = PinvResolver()
    for d, h in _profile_draws({74, 129}).items():
        ref = pinv.solve(h)
        sol = cascade_resolver(backend, form=form).solve(h)
        assert sol.found, f"draw {d}: {sol.message}"
        assert relative_disagreement(sol.x, ref.x) <= 1e-9, d
        # OSQP's dual-infeasibility test no longer refuses the native level QPs (the free
        # directions weighted 1e-6 are not a flat direction)
        assert "native_refused" not in sol.extras, sol.extras
