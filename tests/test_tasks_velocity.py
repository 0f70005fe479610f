"""stc.tasks in velocity form (the unknown ``qd``, 003 eq. (5)): FrameTask's kinematic rows
(003 eq. (18)), the constraint rows ``phi <= 0`` on ``qd`` (003 eq. (17), (25)) and their
activation, Stack's one-form rule and driven joints, and a velocity stack solved by pinv and by
the cascade. The rows against finite differences are in tests/test_tasks.py."""

from __future__ import annotations

import numpy as np
import pytest

from stc.errors import InputTypeError, InputValueError, ShapeError
from stc.hierarchy import Task
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.tasks import (
    FrameTask,
    JointLimitTask,
    JointSpeedLimitTask,
    PlaneTask,
    PostureTask,
    Stack,
)
from stc.tasks.geometry import PC_GRAD, pc_sigma
from stc.tasks.velocity import velocity_constraint_task


@pytest.fixture(scope="module")
def panda():
    return get_robot("panda")


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    return robot.random_configuration(rng, margin=0.1), rng.uniform(-0.8, 0.8, robot.n)


def test_frame_velocity_rows_are_the_kinematic_controller(panda):
    """003 eq. (18): ``J qd = v_ref + K_p e``; the solution moves the point at that velocity."""
    q, qd = _state(panda, 1)
    T = panda.frame_pose(q, "tool").copy()
    T[:3, 3] += [0.01, -0.02, 0.005]
    v_ref = np.array([0.1, 0.0, -0.2, 0.0, 0.0, 0.0])
    task = FrameTask("tool", kp=20.0, mask="position", form="velocity", name="track")
    task.set_target(T, velocity=v_ref)
    t = task.compute(panda, Measurement(0.0, q, qd))
    e = T[:3, 3] - panda.position(q)
    np.testing.assert_array_equal(t.b, v_ref[:3] + 20.0 * e)  # the same operations, bitwise
    np.testing.assert_array_equal(t.A, panda.frame_jacobian(q, "tool")[:3])
    assert t.switching is None and task.drift(panda, Measurement(0.0, q, qd)) is None
    x = np.linalg.lstsq(t.A, t.b, rcond=None)[0]
    h = 1e-7  # the point's velocity under x is the commanded one
    v = (panda.position(q + h * x) - panda.position(q - h * x)) / (2 * h)
    np.testing.assert_allclose(v, v_ref[:3] + 20.0 * e, atol=1e-7)
    # local rows: the world equations rotated, the same solution set
    local = FrameTask("tool", 20.0, reference="local", form="velocity", target=T)
    world = FrameTask("tool", 20.0, form="velocity", target=T)
    tl, tw = (
        local.compute(panda, Measurement(0.0, q, qd)),
        world.compute(panda, Measurement(0.0, q, qd)),
    )
    xw = np.linalg.lstsq(tw.A, tw.b, rcond=None)[0]
    np.testing.assert_allclose(tl.A @ xw, tl.b, atol=1e-10)
    assert "form='velocity'" in repr(task)


def test_set_target_position_moves_the_point_and_keeps_the_rest(panda):
    q, qd = _state(panda, 4)
    m = Measurement(0.0, q, qd)
    T = panda.frame_pose(q, "tool").copy()
    task = FrameTask("tool", kp=5.0, form="velocity")
    task.set_target(T, velocity=[0.0, 0.0, 0.0, 0.1, 0.2, 0.3])
    v = np.array([0.1, -0.2, 0.3])
    task.set_target_position(T[:3, 3] + 0.01, velocity=v)
    ref = FrameTask("tool", kp=5.0, form="velocity")
    T2 = T.copy()
    T2[:3, 3] += 0.01
    ref.set_target(T2, velocity=[*v, 0.1, 0.2, 0.3])
    t, tr = task.compute(panda, m), ref.compute(panda, m)
    np.testing.assert_array_equal(t.b, tr.b)  # the same target, orientation and twist
    v[0] = 9.0  # the task keeps its own copy
    assert task.v_ref[0] == 0.1
    fresh = FrameTask("tool", kp=5.0, mask="position", form="velocity")
    fresh.set_target_position([0.3, 0.0, 0.5])  # no target yet: identity orientation, at rest
    np.testing.assert_array_equal(fresh.target[:3, :3], np.eye(3))
    assert not fresh.v_ref.any()
    with pytest.raises(ShapeError):
        fresh.set_target_position([0.3, 0.0])


def test_frame_task_form_and_gains_are_checked(panda):
    with pytest.raises(InputValueError, match="form"):
        FrameTask("tool", 1.0, 1.0, form="position")
    with pytest.raises(InputValueError, match="kd: unused in velocity form"):
        FrameTask("tool", 1.0, 1.0, form="velocity")
    with pytest.raises(InputValueError, match="kd: required in acceleration form"):
        FrameTask("tool", 1.0)
    assert FrameTask("tool", 1.0, form="velocity").order == 1
    assert FrameTask("tool", 1.0, 1.0).order == 2


def test_joint_limit_velocity_rows_switch_on_when_the_motion_breaks_the_limit(panda):
    task = JointLimitTask(margin=0.1, K=0.5, form="velocity")
    q, qd = panda.q_home.copy(), np.zeros(7)
    q[3] = panda.upper[3] - 0.15  # outside the margin: sigma_u = -0.05
    t = task.compute(panda, Measurement(0.0, q, qd))
    assert t.m == 14 and not t.switching.any()
    assert t.A[3, 3] == 0.5 and t.b[3] == pytest.approx(0.05)  # K qd_3 <= -sigma_u
    qd[3] = 0.2  # towards the limit: phi_u = -0.05 + 0.5 * 0.2 > 0
    t = task.compute(panda, Measurement(0.0, q, qd))
    assert np.flatnonzero(t.switching).tolist() == [3]
    x = np.zeros(7)
    x[3] = t.b[3] / t.A[3, 3]  # the active row held as an equality: phi(x) = 0
    assert task.sigma(panda, Measurement(0.0, q, x))[3] + 0.5 * x[3] == pytest.approx(0, abs=1e-15)
    always = JointLimitTask(margin=0.1, K=0.5, form="velocity", activation="always")
    assert always.compute(panda, Measurement(0.0, panda.q_home, np.zeros(7))).switching.all()
    with pytest.raises(InputValueError, match="gain"):
        JointLimitTask(0.1, gain=2.0, form="velocity")
    with pytest.raises(InputValueError, match="gain: required"):
        JointLimitTask(0.1)
    with pytest.raises(InputValueError, match="activation"):
        JointLimitTask(0.1, 2.0, activation="always")  # acceleration rows switch on phi > 0
    with pytest.raises(InputValueError, match="activation"):
        JointLimitTask(0.1, K=0.5, form="velocity", activation="sometimes")


def test_joint_speed_limit_velocity_rows_are_both_sides_of_the_limit(panda):
    task = JointSpeedLimitTask(scale=0.5, form="velocity")
    qd = np.zeros(7)
    qd[2] = -0.6 * panda.velocity[2]  # too fast, negative: the lower side -qd_2 <= lim
    t = task.compute(panda, Measurement(0.0, panda.q_home, qd))
    assert t.m == 14 and np.flatnonzero(t.switching).tolist() == [7 + 2]
    assert t.A[9, 2] == -1.0 and t.b[9] == 0.5 * panda.velocity[2]
    x = np.linalg.lstsq(t.A * t.switching[:, None], t.b * t.switching, rcond=None)[0]
    assert x[2] == pytest.approx(-0.5 * panda.velocity[2])  # held at the limit
    with pytest.raises(InputValueError, match="gain"):
        JointSpeedLimitTask(3.0, form="velocity")


def test_a_constraint_without_a_limit_is_a_zero_row_that_stays_off():
    A = np.array([[1.0, 2.0], [3.0, 4.0]])
    sigma, phi = np.array([-np.inf, 0.1]), np.array([-np.inf, 0.3])
    for activation in ("violated", "always"):
        t = velocity_constraint_task(A, sigma, phi, activation, "c")
        assert t.switching.tolist() == [0.0, 1.0]
        assert t.A[0].tolist() == [0.0, 0.0] and t.b.tolist() == [0.0, -0.1]


def test_plane_velocity_rows_are_003s_canvas(panda):
    """003 eq. (17), (32)-(35): ``K grad^T J qd <= -sigma``; b bitwise ``-pc_sigma``."""
    q, qd = _state(panda, 2)
    task = PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, K=0.03, form="velocity", activation="always")
    t = task.compute(panda, Measurement(0.0, q, qd))
    np.testing.assert_array_equal(t.b, -pc_sigma(panda.position(q), 0.1, -0.3, 0.6, 0.1))
    np.testing.assert_allclose(t.A, 0.03 * (PC_GRAD @ panda.frame_jacobian(q, "tool")[:3]))
    assert t.switching.all()
    with pytest.raises(InputValueError, match="u_plus"):
        PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, K=0.03, u_plus=0.2, form="velocity")


def test_stack_holds_one_form_and_names_the_tasks(panda):
    jl = JointLimitTask(0.1, K=0.5, form="velocity")
    with pytest.raises(
        InputValueError, match=r"velocity: \['joint_limits'\].*acceleration: \['posture'\]"
    ):
        Stack([[jl], [PostureTask(1.0, 1.0)]])
    s = Stack([[jl], [FrameTask("tool", 1.0, form="velocity", target=np.eye(4))]])
    assert s.form == "velocity" and "form='velocity'" in repr(s)
    assert Stack([[PostureTask(1.0, 1.0)]]).form == "acceleration"


def test_stack_driven_joints_keep_their_columns(panda):
    q, qd = _state(panda, 3)
    m = Measurement(0.0, q, qd)
    frame = FrameTask("tool", 2.0, form="velocity", target=panda.frame_pose(q, "tool"))
    full = Stack([[frame]]).hierarchy(panda, m).levels[0].tasks[0]
    for joints in (range(5), [0, 2, 3, 6]):
        h = Stack([[frame]], joints=joints).hierarchy(panda, m)
        t = h.levels[0].tasks[0]
        assert h.n == len(joints)
        np.testing.assert_array_equal(t.A, full.A[:, list(joints)])
        np.testing.assert_array_equal(t.b, full.b)
    with pytest.raises(InputValueError, match="increasing"):
        Stack([[frame]], joints=[2, 1])
    with pytest.raises(InputTypeError, match="joint indices"):
        Stack([[frame]], joints=["a"])
    with pytest.raises(InputValueError, match="joint 9"):
        Stack([[frame]], joints=[0, 9]).hierarchy(panda, m)


class _DrivenRows(PostureTask):
    """A task written over the driven joints already: one column each."""

    form = "velocity"

    def compute(self, robot, m):
        return Task(np.ones((1, 3)), np.zeros(1), self.name)


def test_stack_takes_rows_over_the_driven_joints_as_they_are(panda):
    m = Measurement(0.0, panda.q_home, np.zeros(7))
    task = _DrivenRows(1.0, 1.0, name="driven")
    h = Stack([[task]], joints=[1, 2, 4]).hierarchy(panda, m)
    assert h.n == 3 and h.levels[0].tasks[0].A.shape == (1, 3)
    with pytest.raises(InputValueError, match="3 columns; expected the robot's 7 joints or the 4"):
        Stack([[task]], joints=range(4)).hierarchy(panda, m)


def _cascades():
    from solvers import available_backends

    return available_backends()


@pytest.mark.parametrize("backend", _cascades())
def test_velocity_stack_pinv_and_cascade_agree(panda, backend):
    """A frame tracked at velocity level under an active joint-limit row: one answer."""
    from solvers import make_resolver

    target = panda.frame_pose(panda.q_home, "tool").copy()
    target[:3, 3] += [0.05, -0.03, 0.02]
    stack = Stack(
        [
            [JointLimitTask(margin=0.3, K=0.5, form="velocity")],
            [FrameTask("tool", kp=10.0, mask="position", form="velocity", target=target)],
        ]
    )
    q = panda.q_home.copy()
    q[3] = panda.upper[3] - 0.25  # joint 4 inside its margin: phi_u > 0 at rest
    h = stack.hierarchy(panda, Measurement(0.0, q, np.zeros(7)))
    assert h.levels[0].active_switching_rows().tolist() == [3]
    ref = make_resolver("pinv").solve(h).raise_for_status()
    sol = make_resolver("cascade", backend=backend).solve(h).raise_for_status()
    assert abs(0.5 * ref.x[3] - h.levels[0].tasks[0].b[3]) < 1e-12  # phi = 0 on the command
    assert np.abs(sol.x - ref.x).max() <= 1e-9, (backend, np.abs(sol.x - ref.x).max())
