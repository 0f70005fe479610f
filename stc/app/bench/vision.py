"""The camera network's registration against MuJoCo's true panel pose, and its cost per frame.

Run as ``python -m stc.app.bench.vision`` (002's vision loop, ``sim.scenes.sanding_vision``; the
figures quoted in docs/reproduction_002.md).
"""

from __future__ import annotations

import numpy as np

from sim.plant import Plant, PlantConfig
from sim.scenes.sanding import PanelMove
from sim.scenes.sanding_vision import VisionSanding, VisionSandingConfig
from stc.measurement import Command


def bench(frames: int = 60, relocate: bool = True) -> dict:
    """Registration error against MuJoCo's true pose and wall cost per frame, arm at home.

    With ``relocate`` the panel is carried 6 cm and 0.25 rad during the frames (002's
    relocation), so the tracking lag at 30 Hz is part of the figures.
    """
    moves = (PanelMove(0.5, 1.5, pos=(0.55, 0.04, 0.53), rpy=(0.02, -0.02, 0.25)),)
    config = VisionSandingConfig(panel_moves=moves if relocate else ())
    scene = VisionSanding(config)  # its config is this one, validated in place
    plant = Plant(scene, PlantConfig(Ts=1.0 / config.vision.rate_hz, timestep=1.0 / 3000))
    errors = []
    for _ in range(frames):
        plant.apply(Command("position", plant.robot.q_home))
        plant.step()
        ex = plant.read().extras
        errors.append(np.linalg.norm(ex["panel_pose_vision"][:3] - ex["panel_pose"][:3]) * 1e3)
    ms = np.array(scene.frame_ms[1:])  # the first frame starts from the nominal pose
    return {
        "frames": len(ms),
        "position_error_mm_median": float(np.median(errors)),
        "position_error_mm_max": float(np.max(errors)),
        "frame_ms_median": float(np.median(ms)),
        "frame_ms_p95": float(np.percentile(ms, 95)),
    }


if __name__ == "__main__":
    for relocate in (False, True):
        print("relocating" if relocate else "static", bench(relocate=relocate))
