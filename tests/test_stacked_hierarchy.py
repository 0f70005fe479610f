"""The compiled stack's rows handed over as one matrix (stc.codegen.stacked_hierarchy): the
same rows and the same answers as the Task and Level objects of the same tick, bitwise."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import make_resolver
from stc.codegen.stack_tick import RTOL, CompiledStack, rows_disagreement
from stc.codegen.stacked_hierarchy import StackedHierarchy
from stc.errors import NonFiniteError
from stc.hierarchy import Hierarchy, Level, Task
from stc.hierarchy_check import verify
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.tasks import FrameTask, PostureTask, Stack


def _stack(robot):
    return Stack(
        [
            [FrameTask("tool", kp=10.0, kd=6.0, name="pose"),
             FrameTask("tool", kp=2.0, kd=1.0, mask="orientation", reference="local", name="ori")],
            [PostureTask(kp=1.0, kd=2.0)],
        ]
    )  # fmt: skip


def _ticks(robot, stack, count=12):
    rng = np.random.default_rng(3)
    for k in range(count):
        for t in stack.tasks:
            if isinstance(t, FrameTask):
                q = robot.random_configuration(rng, margin=0.3)
                t.set_target(robot.frame_pose(q, "tool"), rng.normal(size=6), rng.normal(size=6))
        q = robot.random_configuration(rng, margin=0.2)
        yield Measurement(0.02 * k, q, rng.uniform(-1.0, 1.0, robot.n))


def _plain(h: Hierarchy) -> Hierarchy:
    """The same rows as ordinary, checked objects (copies)."""
    copy = [[Task(t.A.copy(), t.b.copy(), t.name) for t in lv.tasks] for lv in h.levels]
    return Hierarchy([Level(tasks, lv.name) for tasks, lv in zip(copy, h.levels, strict=True)])


@pytest.fixture(scope="module")
def sawyer():
    return get_robot("sawyer")


def test_stacked_rows_are_the_python_rows_and_answer_bitwise_as_the_levels(sawyer, tmp_path):
    stack, twin = _stack(sawyer), _stack(sawyer)
    cs = CompiledStack(stack, sawyer, check_every=10**6, cache_dir=tmp_path)
    resolvers = {k: make_resolver(k, backend=b) for k, b in (("pinv", None), ("cascade", "daqp"))}
    resolvers["daqp-c"] = make_resolver("cascade", backend="daqp-c")
    for m, m_twin in zip(_ticks(sawyer, stack), _ticks(sawyer, twin), strict=True):
        h = cs.compiled_rows(m)
        assert isinstance(h, StackedHierarchy) and h.prestacked
        assert h._levels is None  # nothing built yet
        assert len(h) == 2 and h.n == sawyer.n
        A, b, offsets = h.stacked()
        assert A.shape == (cs.rows, sawyer.n) and offsets.tolist() == [0, 9, 9 + sawyer.n]
        plain = _plain(h)  # builds the levels from the buffer
        assert [lv.m for lv in h.levels] == [9, sawyer.n]
        assert rows_disagreement(h, twin.hierarchy(sawyer, m_twin)) <= RTOL
        verify(h)
        A_ref, b_ref, off_ref = plain.stacked()
        assert np.array_equal(A, A_ref) and np.array_equal(b, b_ref)
        assert np.array_equal(offsets, off_ref)
        for name, r in resolvers.items():
            fresh = cs.compiled_rows(m)  # a hierarchy whose levels were never built
            got, ref = r.solve(fresh), r.solve(plain)
            assert got.found and ref.found, name
            assert np.array_equal(got.x, ref.x), name
            assert np.array_equal(got.level_residuals, ref.level_residuals), name
            assert got.level_ranks == ref.level_ranks, name
            if name != "cascade":  # the compiled solvers read the buffer, never the levels
                assert fresh._levels is None, name


def test_fused_rows_and_pinv_answer_as_the_hierarchy_path(sawyer, tmp_path):
    stack, twin = _stack(sawyer), _stack(sawyer)
    fused = CompiledStack(stack, sawyer, check_every=5, cache_dir=tmp_path)
    plain = CompiledStack(twin, sawyer, check_every=5, cache_dir=tmp_path)
    for damping in (0.0, 0.05):
        r = make_resolver("pinv", damping=damping)
        for m, m_twin in zip(_ticks(sawyer, stack), _ticks(sawyer, twin), strict=True):
            got = fused.solve(r, sawyer, m)
            ref = r.solve(plain.hierarchy(sawyer, m_twin))
            assert got.found and ref.found
            np.testing.assert_array_equal(got.x, ref.x)  # the same recursion, bitwise
            np.testing.assert_allclose(got.level_residuals, ref.level_residuals, atol=1e-12)
            assert got.level_ranks == ref.level_ranks
            assert fused.last_compiled
    assert fused.checks == plain.checks == 5 and fused.failures == 0  # ticks 0, 5, .., 20
    # a resolver without solve_fused takes the hierarchy, with the same bookkeeping
    cascade = make_resolver("cascade", backend="daqp")
    m, m_twin = next(_ticks(sawyer, stack)), next(_ticks(sawyer, twin))  # the same targets
    got, ref = fused.solve(cascade, sawyer, m), cascade.solve(plain.hierarchy(sawyer, m_twin))
    np.testing.assert_array_equal(got.x, ref.x)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf - inf in a sum
def test_fused_tick_with_a_non_finite_row_is_refused_by_the_python_rows(sawyer, tmp_path):
    stack = _stack(sawyer)
    cs = CompiledStack(stack, sawyer, check_every=10**6, cache_dir=tmp_path)
    r = make_resolver("pinv")
    ticks = _ticks(sawyer, stack)
    cs.solve(r, sawyer, next(ticks))  # tick 0: certified
    m = next(ticks)
    posture = stack.tasks[-1]
    posture.kp = np.full(sawyer.n, np.inf)  # packed into the C inputs: its rows are not finite
    with pytest.raises(NonFiniteError, match="posture") as info:  # the Python rows refuse it
        cs.solve(r, sawyer, m)
    assert "non-finite" in str(info.value)
    assert not cs.last_compiled


def test_a_recording_resolver_keeps_the_rows_of_the_fused_ticks(sawyer, tmp_path):
    from solvers.replay import RecordingResolver, replay

    stack = _stack(sawyer)
    cs = CompiledStack(stack, sawyer, check_every=4, cache_dir=tmp_path)
    rec = RecordingResolver(make_resolver("pinv"))
    sols = [cs.solve(rec, sawyer, m) for m in _ticks(sawyer, stack)]
    assert len(rec.ticks) == len(sols) == 12
    assert sum(isinstance(h, StackedHierarchy) for h, _ in rec.ticks) == 12
    out = replay(rec.ticks, make_resolver("cascade", backend="daqp"))  # the levels, built late
    assert out["failures"] == 0 and out["max_rel"] < 1e-9
    assert not hasattr(RecordingResolver(make_resolver("cascade", backend="daqp")), "solve_fused")
