"""Kinematics of the three arms: Pinocchio vs a plain DH product vs CasADi vs finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from stc.errors import NonFiniteError, RobotModelError, ShapeError
from stc.robot import DHRow, Robot, dh_fk
from stc.robot_symbolic import rpy_from_matrix_sx
from stc.robots import get_robot, kr6, puma560, robot_names, sawyer
from stc.rotations import quat_to_rpy, rpy_to_matrix

N_CONFIGS = 50
H = 1e-6  # central differences: truncation ~H^2, round-off ~1e-16 / H


@pytest.fixture(scope="module", params=["sawyer", "kr6", "puma560"])
def robot(request) -> Robot:
    return get_robot(request.param)


@pytest.fixture(scope="module")
def configs(robot):
    """Seeded random configurations inside the limits (5 % margin keeps FD steps inside)."""
    rng = np.random.default_rng(20261201 + robot.n)
    return [robot.random_configuration(rng, margin=0.05) for _ in range(N_CONFIGS)]


def _max(values) -> float:
    return float(max(values))


def test_pinocchio_fk_matches_dh_product(robot, configs):
    err = _max(
        np.abs(robot.fk(q) - dh_fk(robot.dh, q, robot.base, robot.tool)).max() for q in configs
    )
    assert err < 1e-9


def test_joint_origins_are_dh_frame_origins(robot, configs):
    for q in configs[:10]:
        ref = [dh_fk(robot.dh[:k], q[:k], robot.base)[:3, 3] for k in range(robot.n + 1)]
        np.testing.assert_allclose(robot.joint_origins(q), np.array(ref), atol=1e-9)
        np.testing.assert_allclose(robot.joint_origins(q)[-1], robot.fk(q, "flange")[:3, 3])


def test_casadi_fk_and_position_match_pinocchio(robot, configs):
    sym = robot.symbolic()
    assert _max(np.abs(np.array(sym.fk(q)) - robot.fk(q)).max() for q in configs) < 1e-9
    err = _max(np.abs(np.array(sym.position(q)).ravel() - robot.position(q)).max() for q in configs)
    assert err < 1e-9


def _fd_world_jacobian(robot: Robot, q: np.ndarray) -> np.ndarray:
    J = np.zeros((6, robot.n))
    for i in range(robot.n):
        dq = np.zeros(robot.n)
        dq[i] = H
        Tp, Tm = robot.fk(q + dq), robot.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * H)
        # R(q+h) R(q-h)^T is a world-frame rotation by about 2 h omega.
        J[3:, i] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * H)
    return J


def test_world_jacobian_matches_finite_differences(robot, configs):
    err = _max(np.abs(robot.jacobian(q) - _fd_world_jacobian(robot, q)).max() for q in configs)
    assert err < 1e-6


def test_casadi_jacobian_matches_pinocchio(robot, configs):
    sym = robot.symbolic()
    assert _max(np.abs(np.array(sym.jacobian(q)) - robot.jacobian(q)).max() for q in configs) < 1e-9


def test_tool_jacobian_is_rotated_world_jacobian(robot, configs):
    for q in configs:
        Rt = robot.fk(q)[:3, :3].T
        np.testing.assert_allclose(
            robot.jacobian(q, "tool"), np.kron(np.eye(2), Rt) @ robot.jacobian(q), atol=1e-9
        )


def _away_from_gimbal_lock(robot, configs):
    return [q for q in configs if abs(np.cos(robot.rpy(q)[1])) > 0.1]


def test_analytic_jacobian_matches_finite_differences_of_rpy(robot, configs):
    err = []
    for q in _away_from_gimbal_lock(robot, configs):
        fd = np.zeros((6, robot.n))
        for i in range(robot.n):
            dq = np.zeros(robot.n)
            dq[i] = H
            diff = robot.pose(q + dq) - robot.pose(q - dq)
            diff[3:] = (diff[3:] + np.pi) % (2 * np.pi) - np.pi  # angles wrap at +-pi
            fd[:, i] = diff / (2 * H)
        err.append(np.abs(robot.analytic_jacobian(q) - fd).max())
    assert len(err) > N_CONFIGS // 2
    assert max(err) < 1e-6


def test_casadi_rpy_and_analytic_jacobian_match(robot, configs):
    sym = robot.symbolic()
    for q in _away_from_gimbal_lock(robot, configs):
        np.testing.assert_allclose(np.array(sym.rpy(q)).ravel(), robot.rpy(q), atol=1e-9)
        np.testing.assert_allclose(
            np.array(sym.analytic_jacobian(q)), robot.analytic_jacobian(q), atol=1e-9
        )


def test_rpy_round_trip(robot, configs):
    for q in configs:
        np.testing.assert_allclose(rpy_to_matrix(robot.rpy(q)), robot.fk(q)[:3, :3], atol=1e-9)


def test_rpy_gimbal_lock_branch():
    for pitch in (np.pi / 2, -np.pi / 2):
        R = rpy_to_matrix([0.3, pitch, -0.7])
        rpy = quat_to_rpy(pin.Quaternion(R).coeffs())
        assert rpy[0] == 0.0  # the pseudo-code's convention: roll set to 0
        np.testing.assert_allclose(rpy_to_matrix(rpy), R, atol=1e-6)
        R_sx = ca.SX.sym("R", 3, 3)
        f = ca.Function("rpy", [R_sx], [rpy_from_matrix_sx(R_sx)])
        np.testing.assert_allclose(np.array(f(R)).ravel(), rpy, atol=1e-12)


def test_home_postures():
    np.testing.assert_array_equal(get_robot("sawyer").q_home, sawyer.Q0_000)
    for name in robot_names():
        r = get_robot(name)
        assert np.all((r.lower <= r.q_home) & (r.q_home <= r.upper))
        assert abs(np.cos(r.rpy(r.q_home)[1])) > 0.1  # home is away from RPY gimbal lock


def test_kr6_tool_pose_is_table_2_with_d_tool():
    r, rng = get_robot("kr6"), np.random.default_rng(2)
    for _ in range(20):
        q = r.random_configuration(rng)
        np.testing.assert_allclose(r.fk(q), dh_fk(kr6.TABLE_002, q, r.base), atol=1e-12)
    # KUKA HOME (A2 = -90, A3 = 90 deg): upper arm up, forearm forward, flange at 0.98 m reach.
    flange = r.fk(r.postures["kuka_home"], "flange")[:3, 3]
    np.testing.assert_allclose(flange, [0.025 + 0.42 + 0.08, 0.0, 0.4 + 0.455 + 0.035], atol=1e-12)


def test_puma_003_initial_point_is_reference_minus_error():
    """003 eq. 40 at lambda = 0 minus e_p(0) is the tracked point at the given q(0)."""
    r = get_robot("puma560", base_at_shoulder=True)
    p_ref0 = np.array([0.7818, -0.1501 + 0.0, 0.0266 + 0.0])  # sin(4 * 0) = 0
    e0 = np.array([0.05, 0.1, -0.05])
    assert np.abs(r.position(puma560.Q0_003) - (p_ref0 - e0)).max() < 0.5e-3


def test_puma_gravity_at_qn_matches_toolbox():
    r = get_robot("puma560")
    tau = pin.computeGeneralizedGravity(r.model, r.data, r.postures["qn"])
    np.testing.assert_allclose(tau, [0, 31.6399, 6.0351, 0, 0.0283, 0], atol=1e-4)


def test_tool_state_is_the_three_separate_calls(robot, configs):
    """One kinematics pass for a control tick: the same numbers as jacobian/analytic/pose."""
    for q in configs[:10]:
        Jn, J, p = robot.tool_state(q)
        np.testing.assert_array_equal(Jn, robot.jacobian(q, "tool"))
        np.testing.assert_array_equal(J, robot.analytic_jacobian(q))
        np.testing.assert_array_equal(p, robot.pose(q))
    with pytest.raises(NonFiniteError):
        robot.tool_state(np.full(robot.n, np.nan))


def test_validation_fast_path_still_names_bad_entries():
    """as_finite's shortcut for float arrays (a finite sum) keeps every error it raised."""
    from stc.validate import as_finite

    a = np.ones((3, 4))
    assert as_finite("a", a, ndim=2) is a  # no copy on the fast path
    a[1, 2] = np.inf
    with pytest.raises(NonFiniteError, match=r"\(1, 2\)"):
        as_finite("a", a, ndim=2)
    big = np.full(4, 1e308)  # finite entries whose sum overflows: the full check accepts them
    assert as_finite("big", big, shape=(4,)) is big
    with pytest.raises(ShapeError):
        as_finite("a", np.ones(3), ndim=2)
    with pytest.raises(ShapeError):
        as_finite("a", np.ones((2, 3)), shape=(2, 4))


def test_bad_q_shape_and_values():
    r = get_robot("kr6")
    with pytest.raises(ShapeError):
        r.fk(np.zeros(5))
    with pytest.raises(ShapeError):
        r.jacobian(np.zeros((6, 1)))
    q = np.zeros(6)
    q[3] = np.nan
    with pytest.raises(NonFiniteError, match=r"\(3,\)"):
        r.analytic_jacobian(q)
    with pytest.raises(NonFiniteError):
        r.rpy([0, 0, np.inf, 0, 0, 0])


def _sawyer_args(**changes):
    args = dict(
        name="s", dh=sawyer.DH_000, lower=sawyer.LOWER, upper=sawyer.UPPER,
        velocity=sawyer.VELOCITY, q_home=sawyer.Q0_000,
    )  # fmt: skip
    args.update(changes)
    return args


def test_bad_limits_raise_naming_joint_and_values():
    lower, upper = sawyer.LOWER.copy(), sawyer.UPPER.copy()
    lower[2], upper[2] = 1.0, -1.0
    with pytest.raises(RobotModelError, match=r"joint3.*lower=1\.0.*upper=-1\.0"):
        Robot(**_sawyer_args(lower=lower, upper=upper, q_home=np.zeros(7)))
    upper = sawyer.UPPER.copy()
    upper[4] = np.inf
    with pytest.raises(RobotModelError, match="upper limit of joint5 is inf"):
        Robot(**_sawyer_args(upper=upper))
    with pytest.raises(RobotModelError, match="velocity limit of joint1"):
        Robot(**_sawyer_args(velocity=np.r_[0.0, sawyer.VELOCITY[1:]]))
    with pytest.raises(RobotModelError, match="q_home of joint7"):
        Robot(**_sawyer_args(q_home=np.r_[sawyer.Q0_000[:6], 5.0]))
    with pytest.raises(RobotModelError, match="shape"):
        Robot(**_sawyer_args(lower=sawyer.LOWER[:6]))
    with pytest.raises(RobotModelError, match="rigid transform"):
        Robot(**_sawyer_args(tool=np.diag([2.0, 1, 1, 1])))
    with pytest.raises(RobotModelError, match="DH row of joint1"):
        Robot(**_sawyer_args(dh=(DHRow(0.0, np.nan, 0.0, 0.0), *sawyer.DH_000[1:])))


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(RobotModelError, match="sawyer, kr6, puma560"):
        get_robot("ur42")  # "ur5" is a robot since example-robot-data models (issue #16)
    r = get_robot("sawyer")
    with pytest.raises(RobotModelError, match="tool, flange"):
        r.fk(r.q_home, frame="elbow")
    with pytest.raises(RobotModelError, match="world, tool"):
        r.jacobian(r.q_home, frame="base")
