"""``switching="discrete"``: the one-sided sliding-mode rows posed for the next sample
(stc.smc.next_sample_task, stc.tasks.velocity.next_sample_velocity_task).

Per task: the row's ``b`` is the one-step prediction of ``phi`` (checked against ``phi`` moved
along the state by a central difference, the approach task on a planar surface whose ``d`` and
``n`` follow the tool); with ``phi`` well negative the row is inactive in the solution (the
lower level's answer is unchanged); a row that the lower level would cross binds, at
``phi_next = -margin``, in the pinv and in the cascade.
"""

from __future__ import annotations

import numpy as np
import pytest

from solvers.cascade import CascadeResolver
from solvers.pinv import PinvResolver
from solvers.qp import available
from stc.errors import InputValueError
from stc.hierarchy import Hierarchy, Level, Task
from stc.measurement import Measurement
from stc.papers.p002_cooperative_sanding.controller import CooperativeSandingParams
from stc.robots import get_robot
from stc.tasks import ApproachTask, BoundaryTask, JointLimitTask, JointSpeedLimitTask, PlaneTask

TS = 0.01
N_SURF = np.array([0.0, 0.6, -0.8])  # the surface's normal, tool towards the surface


@pytest.fixture(scope="module")
def panda():
    return get_robot("panda")


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    q = robot.random_configuration(rng, margin=0.1)
    return q, rng.uniform(-0.8, 0.8, robot.n), rng.uniform(-3.0, 3.0, robot.n)


def _surface_point(robot, q):
    """A point of a plane (normal ``N_SURF``) 5 cm from the tool at ``q``."""
    return robot.position(q, "tool") + 0.05 * N_SURF


def _m(robot, q, qd, surface=None):
    extras = {"panel_pose": np.array([0.4, 0.1, 0.3, 0.9238795, 0.0, 0.3826834, 0.0])}
    if surface is not None:  # the distance to the plane, as a sensor would read it at q
        extras["d_true"] = np.array([float(N_SURF @ (surface - robot.position(q, "tool")))])
        extras["n_true"] = N_SURF
    return Measurement(0.0, q, qd, extras=extras)


def _discrete_tasks():
    return [
        ApproachTask(0.002, 2.5, 0.65, switching="discrete", switching_margin=1e-3, Ts=TS),
        BoundaryTask([0.0] * 3, [0.2, 0.25, 0.35], 4.0, 1.6, 0.65, switching="discrete", Ts=TS),
        PlaneTask.canvas(0.1, -0.3, 0.6, 0.1, 0.5, 0.2, switching="discrete", Ts=TS),
        JointLimitTask(0.2, 2.0, 0.4, switching="discrete", switching_margin=0.01, Ts=TS),
        JointSpeedLimitTask(3.0, 0.1, switching="discrete", Ts=TS),
    ]


@pytest.mark.parametrize("k", range(5))
def test_b_is_the_one_step_prediction_of_phi(panda, k):
    q, qd, qdd = _state(panda, seed=k)
    task = _discrete_tasks()[k]
    surface = _surface_point(panda, q)
    m = _m(panda, q, qd, surface)
    t = task.compute(panda, m)
    assert t.kind == "inequality"
    phi = task.output(panda, m)
    margin = task.switching_margin

    def phi_at(h):  # phi along the state's motion under qdd
        return task.output(panda, _m(panda, q + h * qd, qd + h * qdd, surface))

    h = 1e-6
    rate = (phi_at(h) - phi_at(-h)) / (2 * h)  # d phi / dt = L_f phi + L_g phi qdd
    predicted = phi + TS * rate
    # the row A qdd <= b is phi_next <= -margin, divided by Ts
    np.testing.assert_allclose(TS * (t.A @ qdd - t.b) - margin, predicted, rtol=1e-6, atol=1e-8)
    if k == 4:  # both sides of |qd_i + Ts qdd_i| <= lim_i, exactly
        lim = 0.1 * panda.velocity
        np.testing.assert_allclose(
            t.b, np.concatenate([(lim - qd) / TS, (lim + qd) / TS]), rtol=1e-12
        )


def _pull(robot, x_free: np.ndarray) -> Level:
    """The lower level: ``qdd = x_free``."""
    return Level([Task(np.eye(robot.n), x_free, "pull")])


def _resolvers():
    out = [PinvResolver()]
    if "daqp" in available():
        out.append(CascadeResolver("daqp"))
    return out


def test_a_row_well_inside_is_inactive_in_the_solution(panda):
    # the tool well inside a large superellipse, at rest: phi_b ~ -1, the row leaves the
    # lower level's acceleration as it is
    q = panda.q_home.copy()
    p = panda.position(q, "tool")
    task = BoundaryTask(p, [1.0, 1.0, 1.0], 4.0, 1.6, 0.65, R_w=np.eye(3), o_w=np.zeros(3),
                        switching="discrete", Ts=TS)  # fmt: skip
    x_free = np.linspace(-1.0, 1.0, panda.n)
    for resolver in _resolvers():
        row = task.compute(panda, Measurement(0.0, q, np.zeros(panda.n)))
        assert task.phi < -0.9
        sol = resolver.solve(Hierarchy([Level([row]), _pull(panda, x_free)]))
        assert sol.found
        np.testing.assert_allclose(sol.x, x_free, atol=1e-7, err_msg=repr(resolver))
        assert (row.A @ sol.x < row.b - 1.0).all()  # far from binding


def test_a_row_that_would_be_crossed_binds(panda):
    # joint 0 moving towards its upper limit: the lower level's push would take phi_u over 0 in
    # one tick; the row holds phi_next at -margin exactly, the other joints keep the push
    margin = 0.01
    task = JointLimitTask(0.2, 2.0, 0.4, switching="discrete", switching_margin=margin, Ts=TS)
    q = panda.q_home.copy()
    q[0] = panda.upper[0] - 0.2 - 0.5  # sigma_u = -0.5
    qd = np.zeros(panda.n)
    qd[0] = 1.0  # phi_u = -0.5 + 0.4 = -0.1
    m = Measurement(0.0, q, qd)
    row = task.compute(panda, m)
    x_free = np.full(panda.n, 0.5)
    x_free[0] = 50.0  # phi_next = -0.1 + Ts (1 + 0.4 * 50) = +0.11 without the row
    for resolver in _resolvers():
        sol = resolver.solve(Hierarchy([Level([row]), _pull(panda, x_free)]))
        assert sol.found
        phi_next = task.phi[0] + TS * (qd[0] + 0.4 * sol.x[0])
        assert phi_next == pytest.approx(-margin, abs=1e-9), repr(resolver)
        np.testing.assert_allclose(sol.x[1:], x_free[1:], atol=1e-7)
    # the paper's row is off there (phi_u < 0): the push goes through, and phi crosses 0
    paper = JointLimitTask(0.2, 2.0, 0.4).compute(panda, m)
    assert paper.switching is not None and not paper.switching.any()


def test_velocity_form_speed_row_binds_the_command(panda):
    task = JointSpeedLimitTask(scale=0.5, form="velocity", switching="discrete", Ts=0.005)
    q = panda.q_home.copy()
    m = Measurement(0.0, q, np.zeros(panda.n))  # at rest: the paper's rows are all off
    row = task.compute(panda, m)
    lim = 0.5 * panda.velocity
    want = np.where(np.arange(panda.n) % 2 == 0, 3.0, -3.0) * lim
    sol = PinvResolver().solve(Hierarchy([Level([row]), _pull(panda, want)]))
    np.testing.assert_allclose(sol.x, np.clip(want, -lim, lim), atol=1e-9)


def test_bad_switching_options_are_typed_errors():
    with pytest.raises(InputValueError, match="switching.*not one of"):
        ApproachTask(0.002, 2.5, 0.65, switching="sampled")
    with pytest.raises(InputValueError, match="Ts"):
        BoundaryTask([0] * 3, [1] * 3, 4.0, 1.6, 0.65, switching="discrete")
    with pytest.raises(InputValueError, match="switching_margin"):
        JointLimitTask(0.1, 1.0, switching_margin=0.1)  # a margin needs discrete
    with pytest.raises(InputValueError, match="m >= 2"):
        BoundaryTask([0] * 3, [1] * 3, 1.5, 1.6, 0.65, switching="discrete", Ts=TS)
    with pytest.raises(InputValueError, match="activation"):
        PlaneTask(np.eye(3), [0, 0, 0], 0.2, form="velocity", activation="always",
                  switching="discrete", Ts=TS)  # fmt: skip


def test_the_002_params_take_the_switching():
    from stc.errors import ConfigError

    assert CooperativeSandingParams().switching == "paper"
    assert CooperativeSandingParams(switching="discrete", switching_margin=0.01).switching_margin
    with pytest.raises(ConfigError, match="controller.switching"):
        CooperativeSandingParams(switching="next")
    with pytest.raises(ConfigError, match="controller.switching_margin"):
        CooperativeSandingParams(switching_margin=0.01)


def test_003_rr_rows_one_robot_period_ahead(panda):
    from stc.papers.p003_tracking.params import TrackingParams
    from stc.papers.p003_tracking.tasks import RedundancyBarrierTask

    rng = np.random.default_rng(3)
    K, grad, sigma = np.array([0.1, 0.03]), rng.normal(size=(2, 5)), np.array([-0.2, -0.01])
    task = RedundancyBarrierTask(K, switching="discrete", Ts=0.005)
    task.set(sigma, grad)
    qd = rng.normal(size=panda.n)
    row = task.compute(panda, Measurement(0.0, panda.q_home, qd))
    assert row.kind == "inequality"
    np.testing.assert_allclose(row.A, (K + 0.005)[:, None] * grad, rtol=1e-15)
    np.testing.assert_array_equal(row.b, -sigma)
    # phi at q + Ts qd_c, with sigma linear in q: the row's A qd - b
    np.testing.assert_allclose(task.output(panda, Measurement(0.0, panda.q_home, qd)),
                               row.A @ qd[:5] - row.b, rtol=1e-12)  # fmt: skip
    assert TrackingParams().switching == "paper"
    from stc.errors import ConfigError

    with pytest.raises(ConfigError, match="controller.switching"):
        TrackingParams(switching="next")


def test_a_stack_over_some_joints_keeps_the_inequality_rows(panda):
    # the stack selects the joints' columns: the rows must stay inequality rows (a lost kind
    # would make them equalities A x = b, a different and here contradictory level)
    from stc.tasks import Stack

    planes = PlaneTask.canvas(
        0.1, -0.3, 0.6, 0.1, 0.5, form="velocity", switching="discrete", Ts=TS
    )
    stack = Stack([[planes]], joints=range(5))
    h = stack.hierarchy(panda, Measurement(0.0, panda.q_home, np.zeros(panda.n)))
    (row,) = h.levels[0].tasks
    assert row.kind == "inequality" and row.A.shape == (4, 5)
