"""The 000 controller, tick by tick: signs of Level 1, the rank-loss abort, both resolvers."""

import numpy as np
import pytest

from solvers import make_resolver
from stc.errors import RunAborted
from stc.measurement import Measurement
from stc.papers.p000_polishing.controller import SurfaceTreatment, SurfaceTreatmentParams
from stc.robots import get_robot


def controller(resolver="pinv", **kw):
    robot = get_robot("sawyer", tool_length=0.05)
    r = (
        make_resolver(resolver)
        if resolver == "pinv"
        else make_resolver("cascade", backend=resolver)
    )
    return robot, SurfaceTreatment(robot, SurfaceTreatmentParams(**kw), r, 0.02)


def sample(robot, q, wrench, t=0.0):
    return Measurement(t=t, q=q, qd=np.zeros(robot.n), wrench=np.asarray(wrench, dtype=float))


def test_too_little_force_accelerates_the_tool_into_the_surface():
    robot, c = controller()
    q = robot.q_home
    c.reset(sample(robot, q, np.zeros(6)))
    c.step(sample(robot, q, np.zeros(6)))  # F_z = 0 > F_z,ref = -15: phi_z > 0
    qdd = (c.integrator.qd - 0.0) / 0.02
    acc_tool = robot.jacobian(q, "tool") @ qdd
    assert acc_tool[2] > 0  # along +z of the tool frame, into the surface
    assert c.info["phi"][0] > 0


def test_a_restoring_torque_tilts_the_tool_back():
    robot, c = controller(Fz_ref=-15.0)
    q = robot.q_home
    w = np.array([0, 0, -15.0, 0.5, 0, 0])  # torque about tool x from a tilted face
    c.reset(sample(robot, q, w))
    c.step(sample(robot, q, w))
    qdd = c.integrator.qd / 0.02
    # d(F_alpha)/d(alpha) < 0 (restoring), so reducing a positive F_alpha needs alpha_dd > 0
    assert (robot.jacobian(q, "tool") @ qdd)[3] > 0


def test_singular_configuration_aborts_with_the_smallest_singular_value():
    robot, c = controller()
    q = np.zeros(robot.n)  # the stretched Sawyer: Level 1 rows lose rank
    c.reset(sample(robot, robot.q_home, np.zeros(6)))
    with pytest.raises(RunAborted, match=r"Level 1 lost row rank.*000 section 4.4"):
        c.step(sample(robot, q, np.zeros(6)))


@pytest.mark.parametrize("backend", ["daqp", "proxsuite", "quadprog"])
def test_pinv_and_cascade_give_the_same_command(backend):
    robot, a = controller("pinv")
    _, b = controller(backend)
    q = robot.q_home + 0.01
    rng = np.random.default_rng(0)
    for c in (a, b):
        c.reset(sample(robot, q, np.zeros(6)))
    for k in range(20):
        w = np.concatenate([rng.normal(0, 2, 3) + [0, 0, -15], rng.normal(0, 0.1, 3)])
        m = sample(robot, q, w, t=0.02 * k)
        ca, cb = a.step(m), b.step(m)
        np.testing.assert_allclose(cb.value, ca.value, rtol=1e-9, atol=1e-12)
