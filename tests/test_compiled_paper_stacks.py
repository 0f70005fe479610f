"""The paper controllers whose hierarchy is a stc.tasks Stack take ``[controller] compiled``
(stc.controllers.stack_solve): in their closed loops the compiled rows, certified every tick,
never fail and give the Python rows' trajectory; without the option nothing changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.loop import run_loop
from stc.app.build import build_closed_loop
from stc.config import load_config
from stc.errors import ConfigError

CONFIGS = Path(__file__).resolve().parent.parent / "examples" / "configs"


def _run(name: str, seconds: float, sets: list[str]):
    cfg = load_config(CONFIGS / name, sets)
    plant, controller, _, safety = build_closed_loop(cfg, cfg.resolver)
    run_loop(plant, controller, seconds, safety=safety)
    return plant.read().q.copy(), controller


@pytest.mark.parametrize("resolver", ["pinv", "cascade"])
def test_belt_grinding_compiled_rows_in_closed_loop(resolver):
    """001 (the backward-difference drift of both FrameTasks carried in the graph's J): with
    pinv the rows and the solve fused, with a cascade the compiled rows solved by daqp."""
    sets = [] if resolver == "pinv" else ["resolver.method='cascade'", "resolver.backend='daqp'"]
    q_py, c_py = _run("grinding_belt.toml", 0.4, sets)
    assert "compiled" not in c_py.info  # the default: the Python rows, the log as before
    on = [*sets, "controller.compiled=true", "controller.check_every=1"]
    q_c, c = _run("grinding_belt.toml", 0.4, on)
    cs = c.rows.compiled
    assert cs.ticks == cs.checks == 400 and cs.failures == 0
    assert c.info["compiled"] and c.info["compiled_failures"] == 0
    np.testing.assert_allclose(q_c, q_py, rtol=0, atol=1e-9)
    # certified one tick in 100: the compiled rows answer the others, the same trajectory
    q_f, c_f = _run("grinding_belt.toml", 0.4, [*sets, "controller.compiled=true"])
    assert c_f.rows.compiled.checks == 4 and c_f.rows.compiled.failures == 0
    np.testing.assert_allclose(q_f, q_py, rtol=0, atol=1e-9)


def test_belt_grinding_compiled_options_are_checked():
    from stc.papers.p001_belt_grinding.controller import BeltGrindingParams

    with pytest.raises(ConfigError, match="controller.compiled"):
        BeltGrindingParams(compiled="yes")
    with pytest.raises(ConfigError, match="controller.check_every"):
        BeltGrindingParams(check_every=0)


def test_tracking_compiled_rows_in_closed_loop():
    """003's default variant (tracking, then 003 eq. (5)'s null space, whose compiler the paper
    registers): certified every algorithm period, the Python rows' trajectory."""
    q_py, _ = _run("spray_puma560.toml", 0.3, [])
    on = ["controller.compiled=true", "controller.check_every=1"]
    q_c, c = _run("spray_puma560.toml", 0.3, on)
    cs = c.rows.compiled
    assert cs.ticks == cs.checks == 600 and cs.failures == 0  # 60 ticks of 10 substeps
    assert c.info["compiled"] and c.info["compiled_failures"] == 0
    np.testing.assert_allclose(q_c, q_py, rtol=0, atol=1e-9)


def test_tracking_barrier_variants_are_refused_naming_the_task():
    from stc.errors import NotCompilable

    with pytest.raises(NotCompilable, match="'pc' \\(PlaneTask\\)"):
        _run("spray_puma560.toml", 0.01, ["controller.compiled=true",
                                          "controller.switching='discrete'"])  # fmt: skip


def test_null_space_task_shape_and_the_compiler_registry(tmp_path):
    from stc.codegen.stack_rows import register_rows_compiler
    from stc.codegen.stack_tick import CompiledStack
    from stc.errors import NotCompilable, ShapeError
    from stc.papers.p003_tracking.compiled_rows import null_space_rows
    from stc.papers.p003_tracking.tasks import NullSpaceTask
    from stc.robots import get_robot
    from stc.tasks import FrameTask, Stack

    robot = get_robot("puma560")
    track = FrameTask("tool", kp=2.0, mask="position", form="velocity")
    with pytest.raises(NotCompilable, match="shape"):
        CompiledStack(Stack([[track], [NullSpaceTask()]], joints=range(5)), robot,
                      cache_dir=tmp_path)  # fmt: skip
    null = NullSpaceTask(shape=(5, 2))
    with pytest.raises(ShapeError, match="null_space"):
        null.set(np.zeros((5, 3)), np.zeros(3))
    with pytest.raises(ShapeError, match="driven joints"):  # its rows need the stack's joints
        CompiledStack(Stack([[track], [null]]), robot, cache_dir=tmp_path)
    register_rows_compiler(NullSpaceTask)(null_space_rows)  # the same one again: no change
    with pytest.raises(ValueError, match="registered already"):
        register_rows_compiler(NullSpaceTask)(lambda task, kin: null_space_rows(task, kin))


def test_cooperative_sanding_compiled_rows_in_both_modes():
    """002 (experiment 1: automatic, then the weight on the handle from 1 s: manual): a compiled
    stack per mode of Level 3, Levels 1-2 shared; certified every tick, never failed (the
    switching drift's sign at a zero sliding variable, 002's first automatic tick, counts as
    zero in both: stc.tasks.frame.SIGN_ZERO), the Python rows' trajectory; the level breakdown
    (Fig. 8) read from the compiled rows."""
    q_py, c_py = _run("sanding_kr6_exp1.toml", 1.3, [])
    on = ["controller.compiled=true", "controller.check_every=1"]
    q_c, c = _run("sanding_kr6_exp1.toml", 1.3, on)
    ticks = {manual: rows.compiled.ticks for manual, rows in c.rows.items()}
    assert ticks[True] > 0 and ticks[False] > 0, ticks  # both modes ran
    for rows in c.rows.values():
        assert rows.compiled.checks == rows.compiled.ticks and rows.compiled.failures == 0
    assert c.info["compiled"] and c.info["mode"] == 1
    np.testing.assert_allclose(q_c, q_py, rtol=0, atol=1e-9)
    for a, b in zip(c.info["qdd_levels"], c_py.info["qdd_levels"], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9)


def test_polishing_compiled_rows_in_closed_loop():
    """000 through its stack (ForceTask, the rpy FrameTask with backward drift and backward
    target rates, posture): certified every tick, no failure, the Python rows' trajectory and
    logged pose; with [resolver] compiled_tick (the whole tick compiled) it is refused."""
    q_py, c_py = _run("polishing_sawyer.toml", 1.0, [])
    q_c, c = _run("polishing_sawyer.toml", 1.0, ["controller.compiled=true",
                                                 "controller.check_every=1"])  # fmt: skip
    cs = c.rows.compiled
    assert cs.ticks == cs.checks == 50 and cs.failures == 0
    np.testing.assert_allclose(q_c, q_py, rtol=0, atol=1e-9)
    np.testing.assert_allclose(c.info["pose"], c_py.info["pose"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(c.info["gain"], c_py.info["gain"], rtol=1e-9, atol=1e-12)
    with pytest.raises(ConfigError, match="controller.compiled"):
        _run("polishing_sawyer.toml", 0.1, ["controller.compiled=true",
                                            "resolver.compiled_tick=true"])  # fmt: skip
