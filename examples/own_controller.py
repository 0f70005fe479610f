"""A controller of your own in the loop: a hand-written force row over a posture, on the plant.

The controller below is what ``stc`` asks of one (the ``Controller`` protocol of
``stc.controllers.base``): a ``name``, an ``info`` dict for the tick log, ``reset(measurement)``
and ``step(measurement) -> Command``. It writes its hierarchy by hand each tick (``Task``,
``Level``, ``Hierarchy``) and hands it to whatever resolver it was given (the ``Resolver``
protocol: ``solve(hierarchy) -> Solution``), here the pinv or a cascade. The plant is the Sawyer
in front of the ``surface`` scene's compliant plate; ``run_loop`` moves the data and ``RunLog``
keeps every tick::

    python examples/own_controller.py --duration 5 --resolver cascade:daqp
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # when run from anywhere

from sim.loop import run_loop  # noqa: E402
from sim.plant import Plant, PlantConfig  # noqa: E402
from sim.record import RunLog, read_log  # noqa: E402
from sim.scenes import make_scene  # noqa: E402
from solvers import make_resolver  # noqa: E402
from stc.controllers.base import AccelerationIntegrator, solution_info  # noqa: E402
from stc.hierarchy import Hierarchy, Level, Resolver, Task  # noqa: E402
from stc.measurement import Command, Measurement  # noqa: E402
from stc.robot import Robot  # noqa: E402


class PressAndHold:
    """Level 1: the tool's z acceleration from a force PD (``F_z`` to ``F_ref``, tool frame);
    level 2: the home posture. The wrench is what the plate exerts on the tool, so pressing
    reads ``F_z < 0``.

    With a plate of stiffness ``k`` the force error obeys ``e'' + kv e' + k kf e = 0`` in
    contact: ``kf = w^2 / k`` and ``kv = 2 w`` give a critically damped force loop of natural
    frequency ``w`` (here 1 Hz on the scene's 5000 N/m plate).
    """

    name = "press_and_hold"

    def __init__(self, robot: Robot, resolver: Resolver, Ts: float, F_ref=-10.0, k=5000.0):
        w = 2.0 * math.pi * 1.0
        self.robot, self.resolver, self.F_ref = robot, resolver, F_ref
        self.kf, self.kv = w * w / k, 2.0 * w
        self.integrator = AccelerationIntegrator(Ts, "velocity")
        self.info: dict = {}

    def reset(self, m: Measurement) -> None:
        self.integrator.reset(m.q, m.qd)

    def step(self, m: Measurement) -> Command:
        assert m.wrench is not None, "the plant's F/T sensor"
        Jn = self.robot.frame_jacobian(m.q, "tool", "local")  # rows [v; w] in the tool's axes
        v_z = float(Jn[2] @ m.qd)
        e = m.wrench[2] - self.F_ref  # > 0: not pressing hard enough
        a_z = self.kf * e - self.kv * v_z  # accelerate along +z (into the plate) while e > 0
        press = Task(Jn[2:3], np.array([a_z]), "press")
        posture = Task(np.eye(self.robot.n), 1.0 * (self.robot.q_home - m.q) - 3.0 * m.qd, "home")
        sol = self.resolver.solve(Hierarchy([Level([press]), Level([posture])]))
        self.info = {**solution_info(sol), "force_error": e}
        if not sol.found:  # the loop counts failed ticks and stops the run after a few
            return self.integrator.hold()
        return self.integrator.command(sol.x)


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated s (default 5)")
    ap.add_argument("--resolver", default="pinv", help="pinv or cascade:<backend> (default pinv)")
    args = ap.parse_args(argv)
    method, _, backend = args.resolver.partition(":")
    resolver = make_resolver(method, backend=backend or None)
    scene = make_scene("surface", {"robot": "sawyer"})
    plant = Plant(scene, PlantConfig(Ts=0.02, servo="velocity", velocity_gain=188.5))
    controller = PressAndHold(plant.robot, resolver, plant.config.Ts)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "press.runlog.jsonl"
        with RunLog(path, {"controller": controller.name}) as log:
            result = run_loop(plant, controller, args.duration, log)
        records = read_log(path)[1]
    last = records[-max(1, len(records) // 10) :]  # the last tenth of the run
    force = float(np.mean([r["wrench"][2] for r in last]))
    print(
        f"{result.ticks} ticks with {args.resolver}: F_z over the last tenth {force:.2f} N "
        f"(target {controller.F_ref:.0f} N), {result.failed_ticks} failed ticks, "
        f"{result.realtime_factor:.1f} x real time"
    )
    return force


if __name__ == "__main__":
    main()
