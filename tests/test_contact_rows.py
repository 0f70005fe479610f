"""stc.codegen.contact_rows: the compiled rows of ApproachTask, BoundaryTask, PlaneTask and
AdmittanceTask against their Python rows (1e-9 relative, activations exactly), what each keeps
for a log (phi, the ConstraintRow, sigma, the admittance's twist) equal to the Python task's, on
the Panda (placements) and the Sawyer (DH); the discrete switching refused."""

from __future__ import annotations

import numpy as np
import pytest

from stc.codegen.stack_tick import RTOL, CompiledStack, rows_disagreement
from stc.errors import NotCompilable
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.rotations import rpy_to_matrix
from stc.tasks import AdmittanceTask, ApproachTask, BoundaryTask, PlaneTask, PostureTask, Stack
from stc.tasks.geometry import PC_GRAD


@pytest.fixture(scope="module", params=["panda", "sawyer"])
def robot(request):
    return get_robot(request.param)


def _measurements(robot, count, seed=0):
    """States, wrenches and the scene's readings (distance, normal, workpiece pose) at random,
    the tool inside and outside the superellipse and the approach margin, so that rows switch."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        q = robot.random_configuration(rng, margin=0.2)
        p = robot.frame_pose(q, "tool")[:3, 3]
        n = rng.normal(size=3)
        quat = rng.normal(size=4)
        origin = p + rng.uniform(-0.15, 0.15, 3)  # the workpiece near the tool
        extras = {"d_true": np.array([rng.uniform(0.0, 0.05)]), "n_true": n / np.linalg.norm(n),
                  "panel_pose": np.concatenate([origin, quat / np.linalg.norm(quat)])}  # fmt: skip
        out.append(Measurement(0.02 * k, q, rng.uniform(-1.5, 1.5, robot.n),
                               wrench=rng.uniform(-20.0, 20.0, 6), extras=extras))  # fmt: skip
    return out


def _acceleration_stack():
    fixed = {"R_w": rpy_to_matrix([0.1, -0.2, 0.3]), "o_w": [0.4, 0.0, 0.5]}
    return Stack(
        [
            [ApproachTask(0.02, 0.5, 3.0, jacobian="analytic"),
             BoundaryTask([0.0, 0.0, 0.0], [0.1, 0.12, 0.08], 4.0, 0.3, 2.0)],
            [BoundaryTask([0.01, 0.0, 0.0], [0.3, 0.3, 0.3], 2.5, 0.2, 1.0, name="fixed", **fixed),
             PlaneTask(PC_GRAD, [0.0, 0.3, 0.5, -0.2], K=0.1, u_plus=1.5, name="planes")],
            [AdmittanceTask([2.0, 2.0, 2.0, 0.1, 0.1, 0.1], 40.0, 0.5, name="manual")],
            [AdmittanceTask(1.5, [30, 30, 30, 2, 2, 2], drift="exact", name="exact")],
            [PostureTask(1.0, 2.0)],
        ]
    )  # fmt: skip


def _velocity_stack():
    return Stack(
        [
            [PlaneTask(PC_GRAD, [0.0, 0.3, 0.5, -0.2], K=0.1, form="velocity", name="violated")],
            [PlaneTask([[1.0, 0.0, 0.0]], [0.6], K=0.05, form="velocity", activation="always",
                       name="always")],
        ]
    )  # fmt: skip


@pytest.mark.parametrize("make", [_acceleration_stack, _velocity_stack])
def test_compiled_rows_equal_the_python_rows(robot, make, tmp_path):
    stack, twin = make(), make()
    cs = CompiledStack(stack, robot, check_every=10**6, cache_dir=tmp_path)
    switched = set()
    for m in _measurements(robot, 24):
        h = cs.compiled_rows(m)
        assert h is not None
        ref = twin.hierarchy(robot, m)
        assert rows_disagreement(h, ref) <= RTOL
        for lv in h.levels:
            switched |= {t.name for t in lv.tasks if t.switching is not None and t.switching.any()}
        for a, b in zip(stack.tasks, twin.tasks, strict=True):
            if hasattr(b, "phi"):
                np.testing.assert_allclose(a.phi, b.phi, rtol=1e-10, atol=1e-12)
            if isinstance(b, (ApproachTask, BoundaryTask)):
                for key in ("value", "rate", "Lg_phi"):
                    np.testing.assert_allclose(getattr(a.row, key), getattr(b.row, key),
                                               rtol=1e-10, atol=1e-12)  # fmt: skip
            if isinstance(b, PlaneTask):
                np.testing.assert_allclose(a.sigma, b.sigma, rtol=1e-12, atol=1e-12)
    names = {t.name for t in stack.tasks if isinstance(t, (ApproachTask, BoundaryTask, PlaneTask))}
    assert switched == names  # every switching task's rows were on at some state


def test_the_admittance_twist_is_stored_when_the_compiled_rows_answer(robot, tmp_path):
    stack, twin = _acceleration_stack(), _acceleration_stack()
    cs = CompiledStack(stack, robot, check_every=10**6, cache_dir=tmp_path)
    for m in _measurements(robot, 4, seed=1):
        h = cs.hierarchy(robot, m)  # the first tick certified, the others compiled
        assert rows_disagreement(h, twin.hierarchy(robot, m)) <= RTOL
        assert cs.last_compiled and cs.failures == 0
        for name in ("manual", "exact"):
            a, b = stack[name], twin[name]
            np.testing.assert_allclose(a.v, b.v, rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(a.s, b.s, rtol=1e-10, atol=1e-12)
    assert cs.checks == 1


@pytest.mark.parametrize(
    "make",
    [
        lambda: ApproachTask(0.02, 0.5, 3.0, switching="discrete", Ts=0.01),
        lambda: BoundaryTask([0, 0, 0], [0.1, 0.1, 0.1], 4.0, 0.3, 2.0, switching="discrete",
                             Ts=0.01),
        lambda: PlaneTask(PC_GRAD, [0.0, 0.3, 0.5, -0.2], K=0.1, u_plus=1.0,
                          switching="discrete", Ts=0.01),
    ],
)  # fmt: skip
def test_discrete_switching_is_refused(make, tmp_path):
    with pytest.raises(NotCompilable, match="switching"):
        CompiledStack(Stack([[make()], [PostureTask(1.0, 2.0)]]), get_robot("panda"),
                      cache_dir=tmp_path)  # fmt: skip


def test_planes_changed_in_number_after_the_build_are_a_typed_error(tmp_path):
    """The graph has a row per plane: other planes of the same number are read at once (they
    are parameters); another number is a ShapeError naming the task, not a broadcast error."""
    from stc.errors import ShapeError

    robot = get_robot("panda")
    planes = PlaneTask(PC_GRAD, [0.0, 0.3, 0.5, -0.2], K=0.1, u_plus=1.5, name="planes")
    twin = PlaneTask(PC_GRAD, [0.0, 0.3, 0.5, -0.2], K=0.1, u_plus=1.5, name="planes")
    cs = CompiledStack(Stack([[planes], [PostureTask(1.0, 2.0)]]), robot, cache_dir=tmp_path)
    ref_stack = Stack([[twin], [PostureTask(1.0, 2.0)]])
    m = _measurements(robot, 1)[0]
    for t in (planes, twin):
        t.normals, t.offsets = -PC_GRAD, np.array([0.1, 0.2, 0.3, 0.4])
    assert rows_disagreement(cs.compiled_rows(m), ref_stack.hierarchy(robot, m)) <= RTOL
    planes.normals, planes.offsets = PC_GRAD[:3], np.zeros(3)
    with pytest.raises(ShapeError, match="'planes'"):
        cs.compiled_rows(m)
