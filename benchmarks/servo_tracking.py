"""Tracking error of the plant's joint servo, per engine (docs/performance.md).

A sine on every joint (amplitude ``amp`` rad, ``hz``) is commanded each tick, as a position
command with its velocity feed-forward or as a velocity command, in free space (the "empty"
scene) or on 000's sheet (the "polishing" scene, the tool starting in contact and pressed by a
small downward offset of the sine's centre). The errors are taken at the samples (tick ends):
position ``q - q_cmd``, velocity ``qd - qd_cmd``.

    python benchmarks/servo_tracking.py            # the table of docs/performance.md
"""

from __future__ import annotations

import math

import numpy as np

from sim.plant import Plant, PlantConfig
from sim.scenes import make_scene
from stc.measurement import Command


def tracking(
    scene: str, engine: str, servo: str, seconds: float = 2.0, amp: float = 0.05, hz: float = 1.0
) -> dict:
    """rms and max tracking error over ``seconds`` (skipping the first 0.2 s)."""
    table = {"robot": "sawyer"} if scene == "empty" else {}
    plant = Plant(make_scene(scene, table), PlantConfig(servo=servo, engine=engine))
    q0, Ts, w = plant.robot.q_home.copy(), plant.config.Ts, 2.0 * math.pi * hz
    errs = []
    for k in range(round(seconds / Ts)):
        t = (k + 1) * Ts  # the command is where the joint should be at the end of the tick
        q_cmd, qd_cmd = q0 + amp * math.sin(w * t), np.full(plant.n, amp * w * math.cos(w * t))
        if servo == "position":
            plant.apply(Command("position", q_cmd, qd_ff=qd_cmd))
        else:
            plant.apply(Command("velocity", qd_cmd))
        plant.step()
        m = plant.read()
        if t > 0.2:
            errs.append(m.q - q_cmd if servo == "position" else m.qd - qd_cmd)
    e = np.abs(np.array(errs))
    return {"rms": float(np.sqrt(np.mean(e**2))), "max": float(e.max())}


def main() -> None:
    print("| scene | servo | engine | rms error | max error |")
    print("|---|---|---|---|---|")
    for scene in ("empty", "polishing"):
        for servo in ("position", "velocity"):
            for engine in ("python", "c"):
                r = tracking(scene, engine, servo)
                unit = "rad" if servo == "position" else "rad/s"
                print(f"| {scene} | {servo} | {engine} | {r['rms']:.2e} {unit} | "
                      f"{r['max']:.2e} {unit} |")  # fmt: skip


if __name__ == "__main__":
    main()
