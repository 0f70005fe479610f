"""Arms of example-robot-data (the ``stc[robots]`` extra): Franka Panda, UR3, UR5, UR10.

example-robot-data 6 ships no Python module, only its ``share/example-robot-data/robots``
folder (inside ``cmeel.prefix`` for the pip wheel): it is found through the files the
distribution installed (``importlib.metadata``), then under ``sys.prefix``; if neither has it,
``MissingExtra`` names the ``pip install`` that brings it.

Tips: the Panda's ``panda_hand`` (its fingers, not on the chain, are locked at 0), the UR's
``tool0``. Homes: the Panda's "ready" posture of libfranka / MoveIt, the UR's classic
``(0, -90, 90, -90, -90, 0)`` deg; both point the tool down, away from the RPY gimbal lock.
"""

from __future__ import annotations

import importlib.metadata
import math
import sys
from pathlib import Path

import numpy as np

from stc.errors import MissingExtra, RobotModelError
from stc.robot import Robot

pi = math.pi
DISTRIBUTION = "example-robot-data"

# name -> (URDF inside share/example-robot-data/robots, default tip, home)
_UR_HOME = (0.0, -pi / 2, pi / 2, -pi / 2, -pi / 2, 0.0)
ROBOTS = {
    "panda": (
        "panda_description/urdf/panda.urdf",
        "panda_hand",
        (0.0, -pi / 4, 0.0, -3 * pi / 4, 0.0, pi / 2, pi / 4),
    ),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0", _UR_HOME),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", _UR_HOME),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0", _UR_HOME),
}


def urdf_path(name: str) -> Path:
    """Path of the URDF of ``name``; ``MissingExtra`` if example-robot-data is not installed."""
    relative = ROBOTS[name][0]
    suffix = f"example-robot-data/robots/{relative}"
    try:
        files = importlib.metadata.distribution(DISTRIBUTION).files or []
    except importlib.metadata.PackageNotFoundError:
        files = []
    candidates = [f.locate() for f in files if str(f).endswith(suffix)]
    candidates.append(Path(sys.prefix) / "share" / suffix)
    for path in candidates:
        if Path(path).is_file():
            return Path(path)
    raise MissingExtra(
        f"robot {name!r} is read from example-robot-data ({relative}), which is not installed: "
        "pip install 'stc[robots]'"
    )


def build(name: str, tip: str | None = None, **options) -> Robot:
    """The robot ``name`` of ``ROBOTS``; ``options`` go to ``Robot.from_urdf`` (``tool``,
    ``base``, ``q_home``, ``postures``)."""
    if name not in ROBOTS:
        raise RobotModelError(f"unknown robot {name!r}; valid robots: {', '.join(ROBOTS)}")
    _, default_tip, ready = ROBOTS[name]
    tip = tip or default_tip
    home = np.array(ready) if tip == default_tip else None
    options.setdefault("q_home", home)
    postures = {"home": home} if home is not None else {}
    options.setdefault("postures", postures)
    return Robot.from_urdf(urdf_path(name), tip=tip, name=name, **options)
