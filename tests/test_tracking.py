"""003's controller in pieces: filters, constraint gradients, SAA/PCA/RRS logic, eq. (5)."""

import math

import numpy as np
import pytest

from sim.plant import Plant, PlantConfig
from sim.scenes.spray import SprayScene, flower_path
from solvers import make_resolver
from stc.config import build_dataclass
from stc.controllers import controller_classes
from stc.errors import ConfigError, StateError
from stc.hierarchy import Hierarchy, Level, Task
from stc.measurement import Measurement
from stc.papers.p003_tracking.constraints import (
    PC_GRAD,
    link_points,
    rr_approach,
    tick_kinematics,
)
from stc.papers.p003_tracking.controller import (
    PathConditioning,
    RedundancyResolution,
    SpeedAutoRegulation,
    Tracking,
    TrackingParams,
    null_space_basis,
)
from stc.papers.p003_tracking.filters import ButterworthFilter, FirstOrderFilter
from stc.papers.p003_tracking.params import flower_reference
from stc.papers.p003_tracking.tasks import NullSpaceTask, RedundancyBarrierTask
from stc.robots import get_robot
from stc.tasks import Stack

P = TrackingParams()
T = 0.0005
ROBOT = get_robot("puma560", base_at_shoulder=True)
Q0 = np.array([*P.q0, 0.0])


def test_first_order_filter_is_the_exact_step_response():
    f = FirstOrderFilter(20.0, T, size=2)
    ys = [f.update([1.0, -2.0]).copy() for _ in range(400)]
    t = T * np.arange(1, 401)
    np.testing.assert_allclose(np.array(ys)[:, 0], 1 - np.exp(-20.0 * t), atol=1e-13)
    np.testing.assert_allclose(np.array(ys)[:, 1], -2 * (1 - np.exp(-20.0 * t)), atol=1e-13)


def test_butterworth_is_the_exact_step_response_with_unit_dc_gain():
    a = 20.0
    f = ButterworthFilter(a, T, size=3)
    u = np.array([0.15, 0.0, -0.15])
    ys = np.array([f.update(u)[0] for _ in range(4000)])
    t = T * np.arange(1, 4001)
    w = a / math.sqrt(2.0)  # zeta = 1/sqrt(2): sigma = wd = alpha / sqrt(2)
    step = 1 - np.exp(-w * t) * (np.cos(w * t) + np.sin(w * t))
    np.testing.assert_allclose(ys, 0.15 * step, atol=1e-13)
    assert f.f[0] == pytest.approx(0.15, abs=1e-9) and f.f[1] == 0.0  # DC gain 1, state kept
    assert ys.max() > 0.15 * 1.04  # a Butterworth overshoots 4.3 %


def test_flower_reference_is_the_scenes_path():
    lam = np.linspace(0.0, 2 * math.pi, 101)
    ours = np.array([flower_reference(x) for x in lam])
    np.testing.assert_allclose(ours, flower_path(lam)[0], atol=1e-15)


def _fd(fun, q, h=1e-6):
    cols = []
    for j in range(5):
        dq = np.zeros(6)
        dq[j] = h
        cols.append((fun(q + dq) - fun(q - dq)) / (2 * h))
    return np.array(cols).T


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rr_gradients_and_the_jacobian_match_finite_differences(seed):
    q = Q0 + np.random.default_rng(seed).uniform(-0.3, 0.3, 6) * (np.arange(6) < 5)
    kin = tick_kinematics(ROBOT, q, P)
    np.testing.assert_allclose(kin.J, _fd(ROBOT.position, q), atol=1e-8)
    fd = _fd(lambda x: tick_kinematics(ROBOT, x, P).sigma_rr, q)
    np.testing.assert_allclose(kin.grad_rr, fd, atol=1e-7)
    assert np.all(kin.grad_rr[0] == 0)  # p1, the shoulder, never moves (003 footnote 7)
    # p5 lies between p4 and p6 on the gun axis; the tracked point 0.25 m beyond the nozzle
    p4, p5, p6 = kin.points[3:6]
    assert np.linalg.norm(np.cross(p5 - p4, p6 - p4)) < 1e-12
    assert np.linalg.norm(kin.p - p6) == pytest.approx(0.25, abs=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_link_point_jacobians_from_the_model_agree_with_the_dh_columns(seed):
    """The model's Jacobians (any joint axes) against 003's ``z_j x (x - o_j)`` (DH robots)."""
    q = Q0 + np.random.default_rng(seed).uniform(-0.3, 0.3, 6) * (np.arange(6) < 5)
    pts, dh = link_points(ROBOT, q, 5, P.flange_distance, P.nozzle_distance)
    pts_m, model = link_points(ROBOT, q, 5, P.flange_distance, P.nozzle_distance, "model")
    np.testing.assert_array_equal(pts, pts_m)
    np.testing.assert_allclose(model, dh, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(model[0], 0.0)  # p1, the shoulder, never moves
    with pytest.raises(ConfigError, match="jacobians"):
        link_points(ROBOT, q, 5, P.flange_distance, P.nozzle_distance, "numeric")


def test_null_space_basis_is_orthonormal_and_kept_continuous():
    J = tick_kinematics(ROBOT, Q0, P).J
    B = null_space_basis(J)
    np.testing.assert_allclose(B.T @ B, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(J @ B, 0, atol=1e-12)
    c, s = math.cos(2.0), math.sin(2.0)
    turned = B @ np.array([[c, -s], [s, c]]) @ np.diag([1.0, -1.0])  # rotated and flipped
    np.testing.assert_allclose(null_space_basis(J, turned), turned, atol=1e-12)


def test_saa_stops_the_path_while_a_speed_limit_is_reached_and_resumes():
    saa = SpeedAutoRegulation(P, T)
    a = math.exp(-P.alpha_sa * T)
    fast = np.array([0.7, 0, 0])  # ||pd_d|| > pd_max = 0.6: sigma_SA,W >= 0 (eq. 11)
    assert saa.step(fast, np.zeros(5)) == 0.0 and list(saa.u) == [0.0, 1.0]
    for _ in range(200):
        saa.step(np.zeros(3), np.zeros(5))
    assert saa.f[0] == pytest.approx(1 - a**200, rel=1e-12)  # eq. (15) from rest
    ld = saa.step(np.zeros(3), np.full(5, 1.2))  # a joint above qd_max (eq. 12)
    assert list(saa.u) == [1.0, 0.0]
    assert ld == pytest.approx(saa.f[0] * saa.f[1] * P.lambda_dot_d)  # eq. (14), split
    one = SpeedAutoRegulation(TrackingParams(saa_split=False), T)
    one.step(np.zeros(3), np.full(5, 1.2))
    assert list(one.u) == [0.0]  # eq. (13): one signal for every constraint


def test_pca_pushes_along_the_normalised_sum_of_active_gradients():
    pca = PathConditioning(P, T)
    inside = np.array([0.78, -0.15, 0.0])
    assert np.all(pca.step(inside, inside, np.zeros(3)) == inside)  # nothing active: f_PC = 0
    corner = np.array([0.78, P.y_a + 0.01, P.z_c + 0.01])  # beyond planes a and c
    out = pca.step(corner, corner, np.zeros(3))
    assert list(pca.active) == [True, False, True, False]
    d = (out - corner)[1:]
    assert d[0] < 0 and d[1] < 0 and d[0] == pytest.approx(d[1])  # along -(e_y + e_z)
    approaching = np.array([0.78, P.y_a - 0.001, 0.0])  # inside, but fast towards plane a
    pca.reset()
    pca.step(approaching, approaching, np.array([0, 0.1, 0]))  # phi = -0.001 + 0.03 * 0.1
    assert list(pca.active) == [True, False, False, False]


def test_rrs_action_lies_in_the_null_space_and_lowers_the_active_constraint():
    kin = tick_kinematics(ROBOT, Q0, P)
    B = null_space_basis(kin.J)
    rrs = RedundancyResolution(P, T, rr_approach(P), 2)
    sigma = kin.sigma_rr.copy()
    i = 14  # joint 3, at its limit in 003's q(0) (q_norm = -0.995)
    sigma[i] = 0.001
    b = rrs.step(sigma, kin.grad_rr, np.zeros(5), B)
    assert np.flatnonzero(rrs.active).tolist() == [i]
    np.testing.assert_allclose(kin.J @ (B @ b), 0, atol=1e-12)  # the main task is untouched
    assert kin.grad_rr[i] @ (B @ b) < 0  # sigma_q3 decreases
    assert np.linalg.norm(b) == pytest.approx((1 - math.exp(-P.alpha_rr * T)) * P.u_rr_norm)


def _eq5(J, pd, B, b):
    return J.T @ np.linalg.solve(J @ J.T, pd) + B @ b  # 003 eq. (5), J^+ = J^T (J J^T)^-1


@pytest.mark.parametrize("resolver", ["pinv", "daqp", "quadprog"])
def test_the_hierarchy_is_eq5(resolver):
    r = make_resolver("pinv") if resolver == "pinv" else make_resolver("cascade", backend=resolver)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = Q0 + rng.uniform(-0.4, 0.4, 6) * (np.arange(6) < 5)
        J = tick_kinematics(ROBOT, q, P).J
        B = null_space_basis(J)
        pd, b = rng.normal(size=3), rng.normal(size=2)
        h = Hierarchy([Level([Task(J, pd, "tracking")]), Level([Task(B.T, b, "null_space")])])
        x = r.solve(h).raise_for_status().x
        np.testing.assert_allclose(x, _eq5(J, pd, B, b), rtol=0, atol=1e-10)


def test_the_closed_loop_command_is_eq5_tick_by_tick():
    """On the MuJoCo PUMA: every command equals a direct numpy eq. (5) of the same tick."""
    plant = Plant(SprayScene(), PlantConfig(Ts=0.005, timestep=0.0005, servo="velocity"))
    c = Tracking(plant.robot, TrackingParams(substeps=1), make_resolver("pinv"), 0.005)
    m = plant.reset(c.initial_q)
    c.reset(m)
    worst = rr_used = 0.0
    for _ in range(300):  # 1.5 s: the transient, PC plane a and RR p2e become active
        cmd = c.step(m)
        J = tick_kinematics(plant.robot, m.q, c.p).J
        ref = _eq5(J, c.info["pd_d"], c.B, c.info["f_rr"])
        worst = max(worst, float(np.abs(cmd.value[:5] - ref).max()))
        rr_used = max(rr_used, float(np.linalg.norm(c.info["f_rr"])))
        assert cmd.value[5] == 0.0  # joint 6 held
        plant.apply(cmd)
        plant.step()
        m = plant.read()
    assert worst < 1e-11
    assert rr_used > 0.1  # the RRS acted (p2e, 003 eq. (36)) while eq. (5) held


def test_registered_and_bad_params_name_the_key():
    cls, params = controller_classes("tracking")
    assert cls is Tracking and params is TrackingParams
    for data, key in [
        ({"substeps": 0}, "controller.substeps"),
        ({"q0": [0.0, 1.0]}, "controller.q0"),
        ({"rr_velocity": "sensed"}, "controller.rr_velocity"),
        ({"y_b": 0.2}, "controller.y_b"),
        ({"K_pc": -0.03}, "controller.K_pc"),
        ({"canvas_normal": [1.0, 1.0, 0.0]}, "controller.canvas_normal"),
    ]:
        with pytest.raises(ConfigError, match=key):
            build_dataclass(TrackingParams, data, "controller")


def test_qp_native_variant_poses_barrier_rows():
    r = make_resolver("cascade", backend="daqp", qp_native=True)
    c = Tracking(ROBOT, P, r, 0.005)
    assert c.native
    kin = tick_kinematics(ROBOT, Q0, P)
    B = null_space_basis(kin.J)
    c.reset(Measurement(0.0, Q0, np.zeros(6)))
    c._set_reference(kin.p, np.zeros(3))
    h = c._hierarchy(Measurement(0.0, Q0, np.zeros(6)), kin, B, np.zeros(2))
    assert [lv.name for lv in h.levels] == ["tracking+pc", "null_space+rr"]
    _, _, G, hv = h.levels[1].split()
    assert G.shape == (len(rr_approach(P)), 5)
    np.testing.assert_allclose(hv, -kin.sigma_rr)  # K grad^T qd <= -sigma (003 eq. (25))
    _, _, G1, _ = h.levels[0].split()
    np.testing.assert_allclose(G1, P.K_pc * PC_GRAD @ kin.J)


def test_discrete_switching_poses_the_constraints_one_period_ahead():
    from dataclasses import replace

    Ts = 0.005
    c = Tracking(ROBOT, replace(P, switching="discrete"), make_resolver("pinv"), Ts)
    assert c.discrete and c.barriers and not c.native
    kin = tick_kinematics(ROBOT, Q0, P)
    B = null_space_basis(kin.J)
    m = Measurement(0.0, Q0, np.zeros(6))
    c.reset(m)
    c._set_reference(kin.p, np.zeros(3))
    h = c._hierarchy(m, kin, B, np.zeros(2))
    assert [lv.name for lv in h.levels] == ["pc+joint_speed", "tracking", "rr", "null_space"]
    (pc, speed), rr = h.levels[0].tasks, h.levels[2].tasks[0]
    assert pc.kind == rr.kind == speed.kind == "inequality"
    np.testing.assert_allclose(pc.A, (P.K_pc + Ts) * PC_GRAD @ kin.J, atol=1e-14)
    np.testing.assert_allclose(rr.b, -kin.sigma_rr)  # (K + Ts) grad^T qd <= -sigma
    # |qd| <= qd_max (003 section 7.3 v) on the five driven joints (the held sixth's rows
    # have no column in the stack)
    np.testing.assert_array_equal(speed.A, np.vstack([np.eye(6), -np.eye(6)])[:, :5])
    np.testing.assert_array_equal(speed.b[[*range(5), *range(6, 11)]], np.r_[P.qd_max, P.qd_max])
    sol = c.resolver.solve(h)
    assert sol.found and (pc.A @ sol.x <= pc.b + 1e-9).all()
    # a reference far away asks for more than the limits allow: the rows bind, tracking yields
    c._set_reference(kin.p, np.array([0.0, 5.0, 5.0]))
    fast = c.resolver.solve(c._hierarchy(m, kin, B, np.zeros(2)))
    free = np.linalg.lstsq(kin.J, np.array([0.0, 5.0, 5.0]) * 1.0, rcond=None)[0]
    assert np.abs(free).max() > 1.0 and fast.found
    assert np.abs(fast.x).max() <= max(P.qd_max) + 1e-9
    assert np.isclose(np.abs(fast.x).max(), 1.0)  # bound, not merely slow
    with pytest.raises(ConfigError, match="controller.speed_margin"):
        Tracking(ROBOT, replace(P, switching="discrete", speed_margin=-0.1),
                 make_resolver("pinv"), Ts)  # fmt: skip
    with pytest.raises(ConfigError, match="controller.switching"):
        Tracking(ROBOT, replace(P, switching="discrete"),
                 make_resolver("cascade", backend="daqp", qp_native=True), Ts)  # fmt: skip


def test_003s_tasks_rows_are_the_derivative_of_their_output_in_qd():
    """NullSpaceTask (``B^T qd = b``) and RedundancyBarrierTask (``phi_RR = A qd - b``, eq.
    (25)) in velocity form, over the five driven joints (the stack takes them as they are)."""
    kin = tick_kinematics(ROBOT, Q0, P)
    B = null_space_basis(kin.J)
    null, rr = NullSpaceTask(), RedundancyBarrierTask(rr_approach(P))
    qd = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.7])
    m = Measurement(0.0, Q0, qd)
    with pytest.raises(StateError, match="set"):
        null.compute(ROBOT, m)
    with pytest.raises(StateError, match="set"):
        rr.compute(ROBOT, m)
    null.set(B, np.array([0.1, -0.2]))
    rr.set(kin.sigma_rr, kin.grad_rr)
    for task in (null, rr):
        t = task.compute(ROBOT, m)
        assert t.A.shape[1] == 5  # joint 6 held
        fd = np.empty_like(t.A)
        for j in range(5):
            d = np.zeros(6)
            d[j] = 1e-6
            hi, lo = (
                task.output(ROBOT, Measurement(0, Q0, qd + d)),
                task.output(ROBOT, Measurement(0, Q0, qd - d)),
            )
            fd[:, j] = (hi - lo) / 2e-6
        np.testing.assert_allclose(t.A, fd, atol=1e-8)
    t = rr.compute(ROBOT, m)
    np.testing.assert_allclose(t.A @ qd[:5] - t.b, rr.output(ROBOT, m), atol=1e-14)  # eq. (25)
    assert t.switching.all()  # barrier rows: posed at every tick
    h = Stack([[null]], joints=range(5)).hierarchy(ROBOT, m)
    A = h.levels[0].tasks[0].A
    assert np.shares_memory(A, B) and A.strides == B.T.strides  # taken as it is, layout kept
    null.reset()
    assert null.B is None


def test_the_native_variant_is_asked_of_the_resolver_not_read_off_its_name():
    from solvers.replay import RecordingResolver

    native = make_resolver("cascade", backend="daqp", qp_native=True)
    assert Tracking(ROBOT, P, RecordingResolver(native), 0.005).native
    assert not Tracking(ROBOT, P, RecordingResolver(make_resolver("pinv")), 0.005).native
    assert not Tracking(ROBOT, P, make_resolver("cascade", backend="daqp"), 0.005).native
    # a name is a label: one ending in ":native" does not make the resolver pose inequalities
    labelled = RecordingResolver(make_resolver("cascade", backend="daqp"))
    labelled.name = "cascade:daqp:native"
    assert not Tracking(ROBOT, P, labelled, 0.005).native
