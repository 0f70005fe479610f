"""The example scripts of the stack and own-controller pages, run briefly."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _main(name: str):
    return runpy.run_path(str(EXAMPLES / name))["main"]


def test_own_controller_presses_the_plate(capsys):
    force = _main("own_controller.py")(["--duration", "3", "--resolver", "cascade:daqp"])
    assert abs(force - (-10.0)) < 0.5  # the force PD has settled within 3 s (1 Hz loop)
    assert "failed ticks" in capsys.readouterr().out


def test_stack_press_circle_pinv_and_cascade_agree(capsys):
    from stc.errors import MissingExtra
    from stc.robots.example_robots import urdf_path

    try:
        urdf_path("panda")
    except MissingExtra:
        pytest.skip("example-robot-data missing")
    out = _main("stack_press_circle.py")(["--duration", "2"])
    pinv, cascade = out["metrics"].values()
    assert out["max_q_difference"] < 1e-9
    assert abs(pinv["force_final_N"] - cascade["force_final_N"]) < 1e-6
    assert pinv["contact_lost_s"] == 0.0
    assert "largest joint difference" in capsys.readouterr().out
