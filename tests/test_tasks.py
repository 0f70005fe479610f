"""stc.tasks: every task's rows against finite differences of its output on the Panda, errors,
switching activation, state (002's admittance among them), and the done-when of issue #16: a
stack built from stc.tasks alone solved by pinv and by the cascade on every backend, agreeing
to 1e-9."""

from __future__ import annotations

import numpy as np
import pytest

from stc.errors import InputTypeError, InputValueError, RobotModelError, ShapeError, StateError
from stc.gains import GainParams, SwitchingGain
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.tasks import (
    AdmittanceTask,
    ApproachTask,
    BoundaryTask,
    ForceTask,
    FrameTask,
    JointLimitTask,
    JointSpeedLimitTask,
    PlaneTask,
    PostureTask,
    Stack,
)
from stc.tasks.base import UNKNOWN_ORDER


@pytest.fixture(scope="module")
def panda():
    return get_robot("panda")


def _state(robot, seed=0):
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng, margin=0.1)
    qd = rng.uniform(-0.8, 0.8, robot.n)
    return q, qd


def _m(q, qd, **extras):
    extras = {"d_true": np.array([0.01]), "n_true": np.array([0.0, 0.6, -0.8])} | extras
    extras.setdefault("panel_pose", np.array([0.4, 0.1, 0.3, 0.9238795, 0.0, 0.3826834, 0.0]))
    return Measurement(0.0, q, qd, wrench=np.arange(6.0) - 2.0, extras=extras)


def _tasks(robot, q):
    target = robot.frame_pose(robot.q_home, "tool")
    pose = robot.pose(robot.q_home, "tool")
    gain = SwitchingGain(GainParams(law="m5", W=[0.01, 1.0, 1.0]), 0.002, rows=3)
    return [
        FrameTask("tool", kp=10.0, kd=6.0, target=target),
        FrameTask("tool", kp=4.0, kd=3.0, reference="local", target=target, name="tool_local"),
        FrameTask("panda_link5", 3.0, 2.0, mask="position", target=target, name="link5_pos"),
        FrameTask(
            "tool", 3.0, 2.0, mask=[0, 0, 1, 1, 1, 0], reference="local", name="zab", target=target
        ),  # fmt: skip
        PostureTask(kp=1.0, kd=2.0),
        JointLimitTask(margin=0.2, gain=2.0, K=0.4),
        JointSpeedLimitTask(gain=3.0, scale=0.1),
        ForceTask((2, 3, 4), [-15.0, 0.0, 0.0], gain, Kc=[0.15, 0.1, 0.1]),
        ApproachTask(eps_d=0.002, K_d1=2.5, u_plus=0.65),
        BoundaryTask([0.0, 0.0, 0.0], [0.2, 0.25, 0.35], 4.0, 1.6, 0.65),
        PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, K=0.5, u_plus=0.2),
        # the papers' readings (000, 002): rpy pose, analytic Jacobian, other drifts
        FrameTask("tool", 5.0, 3.0, orientation="rpy", target=pose, name="rpy"),
        FrameTask("tool", 5.0, 3.0, [0, 0, 0, 1, 1, 0], orientation="rpy", name="rp", target=pose),
        FrameTask("panda_link6", 5.0, 3.0, "position", orientation="rpy", name="l6", target=pose),
        FrameTask("tool", 5.0, 3.0, orientation="rpy", drift="backward", Ts=1e-6, name="rpy_bd"),
        FrameTask("tool", 5.0, 3.0, drift="backward", Ts=1e-6, name="log_bd", target=target),
        FrameTask("tool", 5.0, 3.0, orientation="rpy", drift="switching", u_plus=0.1, name="sw"),
        # 002's admittance (eq. (22)) and its exact reading (eq. (21))
        AdmittanceTask(M=[10.0, 10.0, 10.0, 1.0, 1.0, 2.0], C=70.0, u_plus=0.01),
        AdmittanceTask(M=4.0, C=[30.0] * 6, drift="exact", name="admittance_exact"),
        # discrete switching: the rows of phi one tick ahead (L_f phi in b, the drift)
        BoundaryTask([0.0] * 3, [0.2, 0.25, 0.35], 4.0, 1.6, 0.65, switching="discrete", Ts=0.01),
        PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, 0.5, 0.2, switching="discrete", Ts=0.01, name="pd"),
        JointLimitTask(0.2, 2.0, 0.4, switching="discrete", switching_margin=0.01, Ts=0.01),
        JointSpeedLimitTask(3.0, 0.1, switching="discrete", Ts=0.002),
    ]


def _velocity_tasks(robot):
    target = robot.frame_pose(robot.q_home, "tool")
    return [
        FrameTask("tool", kp=10.0, target=target, form="velocity"),
        FrameTask("tool", 4.0, reference="local", target=target, name="tl", form="velocity"),
        FrameTask(
            "panda_link5", 3.0, mask="position", target=target, name="l5", form="velocity"
        ),  # fmt: skip
        FrameTask(
            "tool",
            3.0,
            mask=[0, 0, 1, 1, 1, 0],
            reference="local",
            name="zab",
            target=target,
            form="velocity",
        ),  # fmt: skip
        JointLimitTask(margin=0.2, K=0.4, form="velocity"),
        JointLimitTask(margin=0.2, K=0.4, form="velocity", activation="always", name="jl_all"),
        PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, K=0.5, form="velocity"),
        PlaneTask(np.eye(3), [0.3, 0.0, 0.5], 0.2, form="velocity", activation="always"),
        JointSpeedLimitTask(scale=0.5, form="velocity"),
        # discrete switching: phi at the next sample, the command held over the tick
        JointLimitTask(margin=0.2, K=0.4, form="velocity", switching="discrete", Ts=0.005),
        PlaneTask.canvas(
            0.1, -0.3, 0.6, 0.1, K=0.5, form="velocity", switching="discrete", Ts=0.01
        ),
        JointSpeedLimitTask(scale=0.5, form="velocity", switching="discrete", Ts=0.005),
    ]


def check_rows_against_the_output(robot, task, m, h=1e-6, atol=1e-7):
    """mink's test_jacobians, for any task of either form: ``A`` is the derivative of the
    output in ``q`` when the output is ``y(q)`` (``order`` = the unknown's derivative: 2 for
    ``qdd``, 1 for ``qd``) and in ``qd`` when it is a constraint ``phi(q, qd)`` (one less:
    ``L_g phi`` in acceleration form, ``d phi / d qd`` in velocity form); the drift subtracted in
    ``b`` is ``d/dt (A) qd``, a finite difference along ``qd`` (acceleration form, order 2);
    velocity-form switching rows are ``phi`` itself: ``phi(q, qd) = A qd - b``."""
    q, qd = m.q, m.qd
    t = task.compute(robot, m)
    A = t.A
    in_q = task.order == UNKNOWN_ORDER[task.form]
    assert in_q or task.order == UNKNOWN_ORDER[task.form] - 1, repr(task)
    fd = np.empty_like(A)
    for j in range(robot.n):
        dq = np.zeros(robot.n)
        dq[j] = h
        if in_q:
            plus = task.output(robot, _m(q + dq, qd), at=q)
            minus = task.output(robot, _m(q - dq, qd), at=q)
        else:
            plus, minus = task.output(robot, _m(q, qd + dq)), task.output(robot, _m(q, qd - dq))
        fd[:, j] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(A, fd, atol=atol, err_msg=repr(task))
    mode = getattr(task, "drift_mode", "exact")
    if mode == "switching" and task.order == 2:  # no Jdot qd: b carries the switching term
        return t  # (test_tasks_frame.py)
    if mode == "backward":  # two ticks h apart: the backward difference of J, times qd
        task.reset()
        task.compute(robot, _m(q - h * qd, qd))
        task.compute(robot, m)
    drift = task.drift(robot, m)
    if task.order == 2:
        a_plus = task.compute(robot, _m(q + h * qd, qd)).A
        a_minus = task.compute(robot, _m(q - h * qd, qd)).A
        tol = 1e-5 if mode == "backward" else atol  # first order in h
        fd_drift = (a_plus - a_minus) / (2 * h) @ qd
        np.testing.assert_allclose(drift, fd_drift, atol=tol, rtol=tol / 10, err_msg=repr(task))
    else:
        # sliding-mode rows do not subtract L_f phi (000 eq. (11)), only 002 eq. (21) and the
        # discrete rows (phi one tick ahead) do; in velocity form J qd is dy/dt itself
        discrete = getattr(task, "switching", "paper") == "discrete" and task.form != "velocity"
        assert (drift is not None) == (task.name == "admittance_exact" or discrete)
        if drift is not None:  # d/dt y(q, qd) at qdd = 0: along q
            y_plus, y_minus = (
                task.output(robot, _m(q + h * qd, qd)),
                task.output(robot, _m(q - h * qd, qd)),
            )
            np.testing.assert_allclose(drift, (y_plus - y_minus) / (2 * h), atol=atol)
    if task.form == "velocity" and t.switching is not None:  # 003 eq. (17), (25): phi <= 0
        phi = task.output(robot, m)
        finite = np.isfinite(phi)
        np.testing.assert_allclose((A @ qd - t.b)[finite], phi[finite], rtol=0, atol=1e-12)
    return t


N_TASKS = 23


@pytest.mark.parametrize("k", range(N_TASKS))
def test_rows_are_the_derivative_of_the_output(panda, k):
    q, qd = _state(panda, seed=k)
    task = _tasks(panda, q)[k]
    if isinstance(task, FrameTask) and task.target is None:
        task.set_target(panda.pose(panda.q_home, "tool"))
    check_rows_against_the_output(panda, task, _m(q, qd))


@pytest.mark.parametrize("k", range(12))
def test_velocity_rows_are_the_derivative_of_the_output(panda, k):
    q, qd = _state(panda, seed=20 + k)
    task = _velocity_tasks(panda)[k]
    assert task.form == "velocity" and task.order in (0, 1)
    check_rows_against_the_output(panda, task, _m(q, qd))


def test_frame_task_rows_and_errors(panda):
    q, qd = _state(panda, 3)
    T = panda.frame_pose(q, "tool")
    task = FrameTask("tool", kp=2.0, kd=1.0, target=T)
    t = task.compute(panda, _m(q, np.zeros(7)))
    np.testing.assert_allclose(t.b, 0.0, atol=1e-12)  # at the target, at rest: no drift
    assert t.switching is None and t.m == 6
    # local rows are the world equations rotated: same solution set
    local = FrameTask(
        "tool", 2.0, 1.0, reference="local", target=panda.frame_pose(panda.q_home, "tool")
    )
    world = FrameTask("tool", 2.0, 1.0, target=panda.frame_pose(panda.q_home, "tool"))
    tl, tw = local.compute(panda, _m(q, qd)), world.compute(panda, _m(q, qd))
    x = np.linalg.lstsq(tw.A, tw.b, rcond=None)[0]
    np.testing.assert_allclose(tl.A @ x, tl.b, atol=1e-10)
    assert (
        FrameTask("tool", 1.0, 1.0, mask="orientation", target=T).compute(panda, _m(q, qd)).m == 3
    )
    with pytest.raises(StateError, match="set_target"):
        FrameTask("tool", 1.0, 1.0).compute(panda, _m(q, qd))
    with pytest.raises(InputValueError, match="mask"):
        FrameTask("tool", 1.0, 1.0, mask="pos")
    with pytest.raises(InputValueError, match="no row"):
        FrameTask("tool", 1.0, 1.0, mask=[0] * 6)
    with pytest.raises(InputValueError, match="kp"):
        FrameTask("tool", -1.0, 1.0)
    with pytest.raises(InputTypeError, match="kd"):
        FrameTask("tool", 1.0, "fast")
    with pytest.raises(InputValueError, match="reference"):
        FrameTask("tool", 1.0, 1.0, reference="base")
    with pytest.raises(InputValueError, match="rotation"):
        FrameTask("tool", 1.0, 1.0, target=2 * np.eye(4))
    assert "frame='tool'" in repr(task)


def test_frame_task_error_is_the_log_map(panda):
    T = panda.frame_pose(panda.q_home, "tool").copy()
    task = FrameTask("tool", 1.0, 1.0, target=T)
    c, s = np.cos(0.3), np.sin(0.3)
    T2 = T.copy()
    T2[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ T[:3, :3]
    T2[:3, 3] += [0.01, 0.0, -0.02]
    task.set_target(T2)
    np.testing.assert_allclose(
        task.error(panda, panda.q_home), [0.01, 0, -0.02, 0, 0, 0.3], atol=1e-12
    )


def test_posture_task(panda):
    q, qd = _state(panda, 4)
    t = PostureTask(kp=2.0, kd=3.0).compute(panda, _m(q, qd))
    np.testing.assert_allclose(t.b, 2.0 * (panda.q_home - q) - 3.0 * qd)  # 000 eq. (31)
    with pytest.raises(ShapeError):
        PostureTask(1.0, 1.0, target=[0.0, 1.0]).compute(panda, _m(q, qd))


def test_joint_limit_rows_switch_on_near_a_limit(panda):
    task = JointLimitTask(margin=0.1, gain=2.0, K=0.5)
    q = panda.q_home.copy()
    t = task.compute(panda, _m(q, np.zeros(7)))
    assert t.switching is not None and not t.switching.any() and t.m == 14
    q[3] = panda.upper[3] - 0.05  # inside the margin: phi_u = 0.05 > 0
    t = task.compute(panda, _m(q, np.zeros(7)))
    assert np.flatnonzero(t.switching).tolist() == [3]
    assert t.A[3, 3] == 0.5 and t.b[3] == -2.0  # K qdd_3 = -u+: decelerate away
    qd = np.zeros(7)
    qd[0] = -1.0  # towards the lower limit: phi_l = (lower + m) - q - K qd
    q2 = panda.q_home.copy()
    q2[0] = panda.lower[0] + 0.3
    assert np.flatnonzero(task.compute(panda, _m(q2, qd)).switching).tolist() == [7]
    with pytest.raises(InputValueError):
        JointLimitTask(margin=-0.1, gain=1.0)
    with pytest.raises(InputValueError):
        JointLimitTask(margin=0.1, gain=1.0, K=0.0)


def test_joint_speed_limit(panda):
    task = JointSpeedLimitTask(gain=3.0)
    qd = np.zeros(7)
    qd[2] = -1.1 * panda.velocity[2]
    t = task.compute(panda, _m(panda.q_home, qd))
    assert np.flatnonzero(t.switching).tolist() == [2]
    assert t.A[2, 2] == -1.0 and t.b[2] == -3.0  # sign(qd) qdd = -u+: slow down
    with pytest.raises(InputValueError):
        JointSpeedLimitTask(gain=1.0, scale=0.0)


def test_force_task_state_and_reset(panda):
    law = SwitchingGain(GainParams(law="m5", W=[0.01, 1.0, 1.0]), 0.002, rows=3)
    task = ForceTask((2, 3, 4), [-15.0, 0.0, 0.0], law, Kc=0.15)
    q, qd = _state(panda, 5)
    w0 = np.array([0.0, 0.0, -10.0, 0.2, -0.1, 0.0])
    t = task.compute(panda, Measurement(0.0, q, qd, wrench=w0))
    np.testing.assert_allclose(task.phi, [5.0, 0.2, -0.1])  # no derivative at the first sample
    np.testing.assert_allclose(t.b, -law.gain * np.sign(task.phi))  # 000 eq. (27)
    assert np.array_equal(task.gain, law.gain)  # the last gain, for a log
    w1 = w0 + [0, 0, 0.002, 0, 0, 0]
    task.compute(panda, Measurement(0.002, q, qd, wrench=w1))
    np.testing.assert_allclose(task.phi[0], 5.002 + 0.15 * 1.0)  # 000 eq. (22)
    task.reset()
    task.compute(panda, Measurement(0.004, q, qd, wrench=w1))
    np.testing.assert_allclose(task.phi[0], 5.002)  # the derivative memory was reset
    with pytest.raises(InputValueError, match="wrench"):
        task.compute(panda, Measurement(0.0, q, qd))
    with pytest.raises(InputTypeError, match="SwitchingGain"):
        ForceTask((2, 3, 4), 0.0, gain_law=None)
    with pytest.raises(InputValueError, match="rows"):
        ForceTask((2, 2, 4), 0.0, law)
    with pytest.raises(InputValueError, match="gain_law"):
        ForceTask((2, 3), 0.0, law)


def test_approach_and_boundary_match_002(panda):
    from stc.papers.p002_cooperative_sanding.constraints import approach_constraint

    q, qd = _state(panda, 6)
    m = _m(q, qd)
    task = ApproachTask(0.002, 2.5, 0.65)
    t = task.compute(panda, m)
    row = approach_constraint(
        0.01, m.extras["n_true"], panda.frame_jacobian(q, "tool")[:3], qd, 0.002, 2.5
    )
    assert task.phi == row.phi and np.array_equal(t.A[0], row.Lg_phi)
    assert t.switching[0] == float(row.phi > 0)
    assert task.row.rate == row.rate and task.row.value == row.value
    with pytest.raises(StateError, match="before the first compute"):
        _ = ApproachTask(0.002, 2.5, 0.65).row
    # 002's J_v, the top rows of the analytic Jacobian: its numbers to the last bit
    Jv = panda.analytic_jacobian(q)[:3]
    analytic = ApproachTask(0.002, 2.5, 0.65, jacobian="analytic").compute(panda, m)
    assert np.array_equal(
        analytic.A[0], approach_constraint(0.01, m.extras["n_true"], Jv, qd, 0.002, 2.5).Lg_phi
    )
    np.testing.assert_allclose(analytic.A, t.A, rtol=0, atol=1e-14)  # the same matrix
    with pytest.raises(InputValueError, match="jacobian"):
        ApproachTask(0.002, 2.5, 0.65, jacobian="geometric")
    with pytest.raises(InputValueError, match="extra"):
        task.compute(panda, Measurement(0.0, q, qd))
    b = BoundaryTask([0, 0, 0], [0.01, 0.01, 0.01], 4.0, 1.6, 0.65, R_w=np.eye(3), o_w=[5.0, 0, 0])
    assert b.compute(panda, m).switching[0] == 1.0  # far outside the small box
    with pytest.raises(InputValueError, match="exponent"):
        BoundaryTask([0, 0, 0], [1, 1, 1], 1.0, 1.6, 0.65)


def test_admittance_task_rows_state_and_errors(panda):
    q, qd = _state(panda, 8)
    m = _m(q, qd)
    F, Jn = m.wrench, panda.frame_jacobian(q, "tool", "local")
    M, C = np.array([10.0, 10.0, 10.0, 1.0, 1.0, 2.0]), np.full(6, 70.0)
    task = AdmittanceTask(M, 70.0, u_plus=0.01, name="manual")
    assert task.v is None
    t = task.compute(panda, m)
    np.testing.assert_array_equal(t.A, M[:, None] * Jn)  # 002 eq. (22): A_3 = M_3 J_n
    v = Jn @ qd
    np.testing.assert_array_equal(t.b, F - C * v - np.sign(C * v - F) * 0.01)  # 002 eq. (22)
    assert t.switching is None and t.m == 6
    np.testing.assert_array_equal(task.v, v)  # the state kept for a log: v_n and C v - F
    np.testing.assert_array_equal(task.s, C * v - F)
    task.reset()
    assert task.v is None and task.s is None
    # the exact drift (002 eq. (21)) gives the admittance of eq. (20): M v_dot + C v = F
    exact = AdmittanceTask(M, C, drift="exact")
    t = exact.compute(panda, m)
    x = np.linalg.lstsq(t.A, t.b, rcond=None)[0]  # Jn has full row rank: solved exactly
    h = 1e-6

    def twist(sign):  # v along the motion with qdd = x
        return panda.frame_jacobian(q + sign * h * qd, "tool", "local") @ (qd + sign * h * x)

    v_dot = (twist(1) - twist(-1)) / (2 * h)
    np.testing.assert_allclose(M * v_dot + C * v, F, atol=1e-6)
    with pytest.raises(InputValueError, match="wrench"):
        task.compute(panda, Measurement(0.0, q, qd))
    with pytest.raises(InputValueError, match="'manual'.M"):
        AdmittanceTask(0.0, 1.0, name="manual")
    with pytest.raises(InputValueError, match="C"):
        AdmittanceTask(1.0, [1.0] * 5)
    with pytest.raises(InputValueError, match="u_plus"):
        AdmittanceTask(1.0, 1.0, u_plus=-0.1)
    with pytest.raises(InputTypeError, match="M"):
        AdmittanceTask("heavy", 1.0)
    with pytest.raises(InputValueError, match="drift"):
        AdmittanceTask(1.0, 1.0, drift="backward")
    with pytest.raises(RobotModelError, match="valid frames"):
        AdmittanceTask(1.0, 1.0, frame="sensor").compute(panda, m)
    assert "drift='exact'" in repr(exact)


def test_plane_task_is_003s_planes(panda):
    from stc.tasks.geometry import pc_sigma

    q, _ = _state(panda, 7)
    task = PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, K=0.5, u_plus=0.2)
    task.compute(panda, _m(q, np.zeros(7)))
    p = panda.position(q)
    np.testing.assert_allclose(task.phi, pc_sigma(p, 0.1, -0.3, 0.6, 0.1), atol=1e-15)
    with pytest.raises(InputValueError):
        PlaneTask(np.ones((2, 2)), [0, 0], 0.5, 0.2)


def test_stack_levels_names_and_reset(panda):
    law = SwitchingGain(GainParams(law="m1", K_int=1.0, W=[1.0]), 0.01, rows=1)
    force = ForceTask((2,), -5.0, law, Kc=0.1)
    frame = FrameTask(
        "tool", 1.0, 1.0, mask="orientation", target=panda.frame_pose(panda.q_home, "tool")
    )
    stack = Stack([[force], [frame, PostureTask(1.0, 1.0)]])
    m = Measurement(0.0, panda.q_home, np.zeros(7), wrench=np.zeros(6))
    h = stack.hierarchy(panda, m)
    assert [lv.name for lv in h.levels] == ["force", "tool+posture"]
    assert [lv.m for lv in h.levels] == [1, 10]
    for _ in range(3):
        stack.hierarchy(panda, m)
    assert law.integral[0] > 0
    stack.reset()
    assert law.integral[0] == 0.0 and force.d_sigma.prev is None
    assert stack["posture"].name == "posture" and "force" in repr(stack)
    with pytest.raises(InputValueError, match="unique"):
        Stack([[PostureTask(1.0, 1.0)], [PostureTask(1.0, 1.0)]])
    with pytest.raises(InputTypeError):
        Stack([PostureTask(1.0, 1.0)])
    with pytest.raises(InputValueError):
        Stack([[]])


def _cascades():
    from solvers import available_backends
    from solvers.registry import compiled_cascades

    return [*available_backends(), *compiled_cascades()]


def panda_stack(robot):
    """Joint limits over a frame task over the posture, the done-when of issue #16."""
    target = robot.frame_pose(robot.q_home, "tool").copy()
    target[:3, 3] += [0.05, -0.03, 0.02]
    return Stack(
        [
            [JointLimitTask(margin=0.3, gain=2.0, K=0.5)],
            [FrameTask("tool", kp=10.0, kd=6.0, target=target)],
            [PostureTask(kp=1.0, kd=2.0)],
        ]
    )


@pytest.mark.parametrize("backend", _cascades())
def test_panda_stack_pinv_and_cascade_agree(panda, backend):
    from solvers import make_resolver

    stack = panda_stack(panda)
    q = panda.q_home.copy()
    q[3] = panda.upper[3] - 0.25  # joint 4 inside its margin: a switching row active
    m = Measurement(0.0, q, np.full(7, 0.1))
    h = stack.hierarchy(panda, m)
    assert h.levels[0].active_switching_rows().tolist() == [3]
    ref = make_resolver("pinv").solve(h).raise_for_status()
    sol = make_resolver("cascade", backend=backend).solve(h).raise_for_status()
    assert np.abs(sol.x - ref.x).max() <= 1e-9, (backend, np.abs(sol.x - ref.x).max())


def test_example_stack_panda_runs(capsys):
    import runpy
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "stack_panda.py"
    main = runpy.run_path(str(path))["main"]
    assert main(["--steps", "5"]) <= 1e-9
    assert "max |qdd_pinv - qdd_cascade" in capsys.readouterr().out
