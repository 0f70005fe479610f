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
