"""The three arms of the papers: Sawyer (000), KUKA KR6 R900 (002), PUMA-560 (003); and models.

``get_robot(name, **options)`` builds a fresh ``stc.robot.Robot`` (a Pinocchio model takes a
few milliseconds); ``options`` go to the data module's ``build`` (for example
``get_robot("puma560", base_at_shoulder=True)``). It also builds the Panda and the UR3 / UR5 /
UR10 of example-robot-data (``stc.robots.example_robots``, the ``stc[robots]`` extra) and any
``.urdf`` or MJCF ``.xml`` file given by its path (``get_robot("arm.urdf", tip="tool0")``).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence

import numpy as np

from stc.errors import RobotModelError
from stc.robot import DHRow, LinkDynamics, Robot

# Imported lazily: the data modules import the helper below from this package.
_MODULES = {"sawyer": "stc.robots.sawyer", "kr6": "stc.robots.kr6", "puma560": "stc.robots.puma560"}


def robot_names() -> tuple[str, ...]:
    """Names of the papers' robots accepted by ``get_robot`` (see also ``model_robot_names``)."""
    return tuple(_MODULES)


def model_robot_names() -> tuple[str, ...]:
    """Names of the example-robot-data robots accepted by ``get_robot`` (``stc[robots]``)."""
    from stc.robots.example_robots import ROBOTS

    return tuple(ROBOTS)


def get_robot(name: str | os.PathLike, **options) -> Robot:
    """Build the robot ``name``: a paper's arm, an example-robot-data arm, or the path of a
    ``.urdf`` / MJCF ``.xml`` file (``options``: ``tip=`` frame, required, and those of
    ``Robot.from_urdf``); unknown names raise ``RobotModelError`` listing the valid ones."""
    if isinstance(name, str) and name in _MODULES:
        return importlib.import_module(_MODULES[name]).build(**options)
    if isinstance(name, str) and name in model_robot_names():
        from stc.robots.example_robots import build

        return build(name, **options)
    path = os.fspath(name) if isinstance(name, (str, os.PathLike)) else ""
    suffix = os.path.splitext(path)[1].lower()
    if suffix in (".urdf", ".xml"):
        if "tip" not in options:
            raise RobotModelError(f"get_robot({path!r}) needs tip=FRAME, the frame to control")
        build_from = Robot.from_urdf if suffix == ".urdf" else Robot.from_mjcf
        return build_from(path, **options)
    valid = ", ".join((*_MODULES, *model_robot_names()))
    raise RobotModelError(
        f"unknown robot {name!r}; valid robots: {valid}, or the path of a .urdf or MJCF .xml file"
    )


def rod_dynamics(
    table: Sequence[DHRow], masses: Sequence[float], radius: float
) -> tuple[LinkDynamics, ...]:
    """Approximate link inertias where only masses are known: a solid rod per link.

    Link i spans from the origin of DH frame i-1 to that of frame i; in frame i the former is
    the constant ``C_i^-1 0`` (the joint rotation leaves the origin in place), so the rod, its
    COM (the midpoint) and its inertia are constant. The diagonal of the rod's inertia tensor is
    kept: the diagonal of a physical inertia satisfies the triangle inequality MuJoCo checks. A
    zero-length link is a solid sphere of the given radius.
    """
    links = []
    for row, m in zip(table, masses, strict=True):
        start = np.linalg.inv(row.transform(0.0))[:3, 3]
        length = float(np.linalg.norm(start))
        if length < 1e-9:
            second = np.eye(3) * (m * radius**2 / 5.0)  # sphere: int x^2 dm = m r^2 / 5
        else:
            u = start / length
            second = m * (
                length**2 / 12.0 * np.outer(u, u) + radius**2 / 4.0 * (np.eye(3) - np.outer(u, u))
            )
        inertia = np.trace(second) * np.eye(3) - second  # from second moments to inertia
        cx, cy, cz = (float(c) for c in start / 2.0)
        ixx, iyy, izz = (float(v) for v in np.diag(inertia))
        links.append(LinkDynamics(float(m), (cx, cy, cz), (ixx, iyy, izz)))
    return tuple(links)
