"""stc.codegen.stack_tick: the compiled rows of a stc.tasks stack against the Python rows (1e-9
relative, activations exactly) for every compiled task type, mask, reference and form, on a
robot of placements (Panda) and a DH robot (Sawyer); the run-time certificate (a stale graph is
caught, counted, and the Python rows answer); typed errors; the stack controller's option."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from stc.codegen.frame_rows import log3_sx
from stc.codegen.stack_tick import RTOL, CompiledStack, rows_disagreement
from stc.errors import ConfigError, InputValueError, NotCompilable
from stc.gains import GainParams, SwitchingGain
from stc.hierarchy_check import verify
from stc.measurement import Measurement
from stc.robots import get_robot
from stc.tasks import (
    ForceTask,
    FrameTask,
    JointLimitTask,
    JointSpeedLimitTask,
    PostureTask,
    Stack,
)


@pytest.fixture(scope="module", params=["panda", "sawyer"])
def robot(request):
    return get_robot(request.param)


def _measurements(robot, count, seed=0):
    """States near the limits too (so that limit and speed rows switch on) and random wrenches."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        q = robot.random_configuration(rng, margin=0.0 if k % 2 else 0.2)
        qd = rng.uniform(-1.5, 1.5, robot.n)
        w = rng.uniform(-20.0, 20.0, 6)
        out.append(Measurement(0.02 * k, q, qd, wrench=w))
    return out


def _acceleration_stack(robot):
    law = SwitchingGain(GainParams(law="m5", W=[0.01, 1.0, 1.0]), 0.02, rows=3)
    fsg = SwitchingGain(GainParams(law="fsg", u_plus=0.5, W=[0.2]), 0.02, rows=1)
    return Stack(
        [
            [JointLimitTask(margin=0.3, gain=2.0, K=0.4), JointSpeedLimitTask(gain=1.5, scale=0.5)],
            [ForceTask((2, 3, 4), [-15.0, 0.0, 0.0], law, Kc=0.15)],
            [FrameTask("tool", kp=10.0, kd=6.0, name="world")],
            [
                FrameTask(
                    "tool",
                    kp=[1, 2, 3, 4, 5, 6],
                    kd=3.0,
                    reference="local",
                    name="local",
                    mask="position",
                ),  # fmt: skip
                FrameTask("tool", kp=4.0, kd=2.0, mask=[1, 0, 1, 1, 0, 1], name="masked"),
                ForceTask((2,), -5.0, fsg, Kc=0.1, name="fz"),
            ],
            [FrameTask("tool", kp=2.0, kd=1.0, mask="orientation", reference="local", name="ori")],
            [PostureTask(kp=1.0, kd=np.linspace(1.0, 2.0, robot.n))],
        ]
    )


def _velocity_stack(robot):
    return Stack(
        [
            [JointLimitTask(margin=0.3, K=0.4, form="velocity"),
             JointSpeedLimitTask(scale=0.5, form="velocity", activation="always")],
            [JointSpeedLimitTask(limit=0.4, form="velocity", name="slow")],
            [FrameTask("tool", kp=3.0, form="velocity", name="world")],
            [FrameTask("tool", kp=2.0, reference="local", mask="orientation", form="velocity",
                       name="local")],
        ]
    )  # fmt: skip


def _targets(stack, robot, rng):
    for t in stack.tasks:
        if isinstance(t, FrameTask):
            q = robot.random_configuration(rng, margin=0.3)
            t.set_target(robot.frame_pose(q, "tool"), rng.normal(size=6), rng.normal(size=6))


@pytest.mark.parametrize("make", [_acceleration_stack, _velocity_stack])
def test_compiled_rows_equal_the_python_rows(robot, make, tmp_path):
    stack, twin = make(robot), make(robot)  # the twin runs the Python tick on its own state
    cs = CompiledStack(stack, robot, check_every=10**6, cache_dir=tmp_path)
    active = 0
    for k, m in enumerate(_measurements(robot, 12)):
        _targets(stack, robot, np.random.default_rng(k))
        _targets(twin, robot, np.random.default_rng(k))
        for t in stack.tasks:
            if isinstance(t, ForceTask):
                t.advance(m)  # the state update the compiled tick leaves to Python
        h = cs.compiled_rows(m)
        assert h is not None
        ref = twin.hierarchy(robot, m)
        assert rows_disagreement(h, ref) <= RTOL, k
        for lv in h.levels:
            for t in lv.tasks:
                if t.switching is not None:
                    active += int(t.switching.sum())
        for a, b in zip(stack.tasks, twin.tasks, strict=True):
            if hasattr(b, "phi"):  # what the controller logs
                np.testing.assert_allclose(a.phi, b.phi, rtol=1e-12, atol=1e-12)
    assert active > 0  # the switching rows were exercised, not only their zeros
    # the compiled rows' objects, built without constructors, answer every resolver's reads
    # (a missing has_inequalities or inequality failed the compiled daqp cascade in stc bench)
    assert not h.has_inequalities and not any(lv.has_inequalities for lv in h.levels)
    assert all(t.inequality is False for lv in h.levels for t in lv.tasks)
    verify(h)
    A, b, _ = h.stacked()
    A_ref, b_ref, _ = ref.stacked()
    assert A.shape == A_ref.shape and np.isfinite(A).all()


def test_certificate_every_tick_and_a_stale_graph_caught(tmp_path, caplog):
    robot = get_robot("panda")
    stack = _acceleration_stack(robot)
    _targets(stack, robot, np.random.default_rng(0))
    cs = CompiledStack(stack, robot, check_every=1, cache_dir=tmp_path)
    ms = _measurements(robot, 6)
    for m in ms[:3]:
        cs.hierarchy(robot, m)
    assert (cs.checks, cs.failed_checks, cs.failures) == (3, 0, 0)
    assert cs.last_compiled and cs.last_disagreement <= RTOL
    stack["world"].kp = np.full(6, 11.0)  # a gain changed: an input, the graph follows
    cs.hierarchy(robot, ms[3])
    assert cs.failures == 0
    stack["world"].frame = "panda_link4"  # a frame baked into the graph: the graph is stale
    h = cs.hierarchy(robot, ms[4])  # seen by the structure check, before any certificate
    assert (cs.failed_checks, cs.failures) == (0, 1) and not cs.last_compiled
    assert "the Python rows answer" in caplog.text
    ref_A = robot.frame_jacobian(ms[4].q, "panda_link4", "world")
    world = [t for lv in h.levels for t in lv.tasks if t.name == "world"][0]
    np.testing.assert_array_equal(world.A, ref_A)  # the Python rows answered
    # stale from now on: the Python rows answer without a certificate, until reset
    h = cs.hierarchy(robot, ms[5])
    assert cs.stale and not cs.last_compiled and cs.checks == 4
    world = [t for lv in h.levels for t in lv.tasks if t.name == "world"][0]
    np.testing.assert_array_equal(world.A, robot.frame_jacobian(ms[5].q, "panda_link4", "world"))
    cs.reset()
    assert not cs.stale
    cs.hierarchy(robot, ms[0])  # the first tick after reset is certified: still stale
    assert cs.stale and cs.failed_checks == 1


def test_a_structural_change_makes_the_graph_stale_at_once(tmp_path, caplog):
    from solvers import make_resolver

    robot = get_robot("panda")
    stack = Stack([[FrameTask("tool", kp=5.0, kd=3.0, name="f")], [PostureTask(1.0, 2.0)]])
    _targets(stack, robot, np.random.default_rng(1))
    cs = CompiledStack(stack, robot, check_every=10**6, cache_dir=tmp_path)
    r = make_resolver("pinv")
    ms = _measurements(robot, 8)
    cs.solve(r, robot, ms[0])  # certified
    cs.solve(r, robot, ms[1])
    assert cs.last_compiled
    stack["f"].frame = "tool"  # assigned, but the same: nothing changes
    cs.solve(r, robot, ms[2])
    assert cs.last_compiled and not cs.stale
    stack["f"].frame = "panda_link4"  # baked into the graph: stale before the next rows
    for m in ms[3:]:  # the fused path never answers again, with no certificate due
        sol = cs.solve(r, robot, m)
        ref = r.solve(stack.hierarchy(robot, m))
        assert cs.stale and not cs.last_compiled
        np.testing.assert_allclose(sol.x, ref.x, rtol=1e-12, atol=1e-12)
    assert "frame changed from 'tool' to 'panda_link4'" in caplog.text
    assert cs.checks == 1 and cs.failures == 1


def test_an_array_changed_in_place_is_left_to_the_certificate(tmp_path):
    from solvers import make_resolver

    robot = get_robot("panda")
    stack = Stack([[FrameTask("tool", kp=5.0, kd=3.0, name="f", mask="position")],
                   [PostureTask(1.0, 2.0)]])  # fmt: skip
    _targets(stack, robot, np.random.default_rng(1))
    cs = CompiledStack(stack, robot, check_every=3, cache_dir=tmp_path)
    r = make_resolver("pinv")
    ms = _measurements(robot, 5)
    cs.solve(r, robot, ms[0])
    stack["f"].rows[0] = 3  # in place: no assignment is seen (stc.tasks.structure)
    for m in ms[1:3]:  # the window of check_every: the graph's rows answer
        cs.solve(r, robot, m)
        assert cs.last_compiled
    cs.solve(r, robot, ms[3])  # the certificate finds it
    assert cs.stale and cs.failed_checks == 1


@pytest.mark.parametrize(
    "make, option",
    [
        (lambda: FrameTask("tool", kp=5.0, kd=3.0, orientation="rpy", Ts=0.02), "rpy"),
        (lambda: JointLimitTask(margin=0.1, gain=1.0, switching="discrete", Ts=0.02),
         "switching"),
        (lambda: JointSpeedLimitTask(gain=1.0, switching="discrete", Ts=0.02), "switching"),
    ],
)  # fmt: skip
def test_options_the_graph_does_not_mirror_are_refused(make, option, tmp_path):
    robot = get_robot("panda")
    with pytest.raises(NotCompilable, match=option):
        CompiledStack(Stack([[make()], [PostureTask(1.0, 2.0)]]), robot, cache_dir=tmp_path)


def _backward_stack():
    """001's stack: position and orientation with the backward-difference drift, posture."""
    kw = {"drift": "backward", "Ts": 0.02}
    return Stack(
        [
            [FrameTask("tool", 30.0, 11.0, "position", name="tip", **kw)],
            [FrameTask("tool", 30.0, 11.0, "orientation", name="ori", **kw)],
            [PostureTask(1.0, 2.0)],
        ]
    )


def _path(robot, count):
    """Neighbouring states 20 ms apart, as a loop gives them (the drift differences them)."""
    q0 = robot.random_configuration(np.random.default_rng(4), margin=0.3)
    qd = np.linspace(-0.4, 0.4, robot.n)
    return [Measurement(0.02 * k, q0 + 0.02 * k * qd, qd * (1 + 0.01 * k)) for k in range(count)]


@pytest.mark.parametrize("check_every", [1, 3, 10**6])
def test_backward_drift_carries_the_jacobian_from_tick_to_tick(robot, check_every, tmp_path):
    """000 pseudo-code line 6 compiled: the rows of every tick equal the Python rows of a twin
    stack, whichever ticks the Python rows answer (they advance the difference themselves) and
    whichever the compiled rows answer (the graph's J is stored back); the first tick has no
    previous J (zero drift), and a reset clears it again."""
    from solvers import make_resolver

    stack, twin = _backward_stack(), _backward_stack()
    pinv = make_resolver("pinv")
    cs = CompiledStack(stack, robot, check_every=check_every, cache_dir=tmp_path)
    path = _path(robot, 8)
    for run in range(2):  # the second after a reset
        stack.reset(), twin.reset(), cs.reset()
        for k, m in enumerate(path):
            for t, u in zip(stack.tasks[:2], twin.tasks[:2], strict=True):
                T = robot.frame_pose(path[-1 - k].q, "tool")
                t.set_target(T, np.full(6, 0.1 * k)), u.set_target(T, np.full(6, 0.1 * k))
            ref = twin.hierarchy(robot, m)
            if k % 2:  # the rows and the fused solve take turns
                sol = cs.solve(pinv, robot, m)
                np.testing.assert_allclose(sol.x, pinv.solve(ref).x, rtol=1e-8, atol=1e-10)
            else:
                assert rows_disagreement(cs.hierarchy(robot, m), ref) <= RTOL, (run, k)
            assert cs.failures == 0
            assert cs.last_compiled
            np.testing.assert_allclose(stack.tasks[0].d_J.prev, twin.tasks[0].d_J.prev,
                                       rtol=0, atol=1e-12)  # fmt: skip
    assert cs.checks == 2 * sum(1 for k in range(8) if k % check_every == 0)


class _OwnTask(PostureTask):
    """A user's own task type: no compiler registered for it (a subclass is not its parent)."""


def test_an_unknown_task_is_a_typed_error_naming_it(tmp_path):
    robot = get_robot("panda")
    stack = Stack([[_OwnTask(1.0, 1.0, name="mine")], [PostureTask(1.0, 1.0)]])
    with pytest.raises(NotCompilable, match="'mine' \\(_OwnTask\\)"):
        CompiledStack(stack, robot, cache_dir=tmp_path)
    with pytest.raises(InputValueError, match="check_every"):
        CompiledStack(Stack([[PostureTask(1.0, 1.0)]]), robot, check_every=0, cache_dir=tmp_path)


@pytest.mark.parametrize("angle", [0.0, 1e-7, 1e-3, 0.5, 2.0, np.pi - 0.02, np.pi - 1e-3])
def test_log3_as_pinocchio(angle):
    import casadi as ca

    rng = np.random.default_rng(3)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R = pin.exp3(angle * axis)
    X = ca.SX.sym("R", 3, 3)
    f = ca.Function("log3", [X], [log3_sx(X)])
    np.testing.assert_allclose(f(R).full().ravel(), pin.log3(R), rtol=1e-9, atol=1e-12)


def test_stack_controller_option(tmp_path):
    from stc.controllers.stack import StackParams

    assert StackParams(compiled=True, check_every=5).compiled
    with pytest.raises(ConfigError, match="controller.compiled"):
        StackParams(compiled="yes")
    with pytest.raises(ConfigError, match="controller.check_every"):
        StackParams(check_every=0)


def test_the_stack_controller_runs_the_compiled_rows_in_closed_loop(tmp_path):
    """The Panda stack of examples/configs (force, frame, posture) with and without compiled
    rows, certified every tick: no failure, and the same trajectory."""
    from pathlib import Path

    from sim.loop import run_loop
    from stc.app.build import build_closed_loop
    from stc.config import load_config
    from stc.errors import MissingExtra

    path = Path(__file__).resolve().parent.parent / "examples" / "configs" / "stack_panda.toml"
    finals = []
    for compiled in (False, True):
        sets = [f"controller.compiled={str(compiled).lower()}", "controller.check_every=1"]
        try:
            cfg = load_config(path, sets)
            plant, controller, _, safety = build_closed_loop(cfg, cfg.resolver)
        except MissingExtra:
            pytest.skip("example-robot-data missing")
        run_loop(plant, controller, 1.0, safety=safety)
        if compiled:
            cs = controller.compiled
            assert cs.checks == cs.ticks == 50 and cs.failures == 0
            assert controller.info["compiled"] and controller.info["compiled_failures"] == 0
        finals.append(plant.read().q.copy())
    np.testing.assert_allclose(finals[1], finals[0], rtol=0, atol=1e-9)
