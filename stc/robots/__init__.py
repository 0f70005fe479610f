"""The three arms of the papers: Sawyer (000), KUKA KR6 R900 (002), PUMA-560 (003).

``get_robot(name, **options)`` builds a fresh ``stc.robot.Robot`` (a Pinocchio model takes a
few milliseconds); ``options`` go to the data module's ``build`` (for example
``get_robot("puma560", base_at_shoulder=True)``).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence

import numpy as np

from stc.errors import RobotModelError
from stc.robot import DHRow, LinkDynamics, Robot

# Imported lazily: the data modules import the helper below from this package.
_MODULES = {"sawyer": "stc.robots.sawyer", "kr6": "stc.robots.kr6", "puma560": "stc.robots.puma560"}


def robot_names() -> tuple[str, ...]:
    """Names accepted by ``get_robot``."""
    return tuple(_MODULES)


def get_robot(name: str, **options) -> Robot:
    """Build the robot ``name``; unknown names raise ``RobotModelError`` listing the valid ones."""
    if name not in _MODULES:
        raise RobotModelError(f"unknown robot {name!r}; valid robots: {', '.join(_MODULES)}")
    return importlib.import_module(_MODULES[name]).build(**options)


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
