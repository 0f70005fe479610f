"""stc: sliding-mode task control.

The public names load on first use (PEP 562), so that ``import stc`` stays cheap (no Pinocchio,
no numba) and never imports the solvers or the plant::

    from stc import FrameTask, PostureTask, JointLimitTask, Stack, get_robot
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

if TYPE_CHECKING:
    from stc.errors import (
        InputTypeError,
        InputValueError,
        NonFiniteError,
        RobotModelError,
        ShapeError,
        SolverFailure,
        StateError,
        StcError,
    )
    from stc.hierarchy import Hierarchy, Level, Solution, Status, Task
    from stc.measurement import Measurement
    from stc.robot import Robot
    from stc.robots import get_robot
    from stc.tasks import (
        AdmittanceTask,
        ApproachTask,
        BoundaryTask,
        ForceTask,
        FrameTask,
        JointLimitTask,
        JointSpeedLimitTask,
        PlaneTask,
        PostureTask,
        Stack,
        TaskBase,
    )

_WHERE = {
    **dict.fromkeys(("Hierarchy", "Level", "Solution", "Status", "Task"), "stc.hierarchy"),
    "Measurement": "stc.measurement",
    "Robot": "stc.robot",
    "get_robot": "stc.robots",
    **dict.fromkeys(
        (
            "AdmittanceTask",
            "ApproachTask",
            "BoundaryTask",
            "ForceTask",
            "FrameTask",
            "JointLimitTask",
            "JointSpeedLimitTask",
            "PlaneTask",
            "PostureTask",
            "Stack",
            "TaskBase",
        ),
        "stc.tasks",
    ),
    **dict.fromkeys(
        (
            "InputTypeError",
            "InputValueError",
            "NonFiniteError",
            "RobotModelError",
            "ShapeError",
            "SolverFailure",
            "StateError",
            "StcError",
        ),
        "stc.errors",
    ),
}

__all__ = [
    "AdmittanceTask",
    "ApproachTask",
    "BoundaryTask",
    "ForceTask",
    "FrameTask",
    "Hierarchy",
    "InputTypeError",
    "InputValueError",
    "JointLimitTask",
    "JointSpeedLimitTask",
    "Level",
    "Measurement",
    "NonFiniteError",
    "PlaneTask",
    "PostureTask",
    "Robot",
    "RobotModelError",
    "ShapeError",
    "Solution",
    "SolverFailure",
    "Stack",
    "StateError",
    "Status",
    "StcError",
    "Task",
    "TaskBase",
    "get_robot",
]
assert sorted(__all__) == sorted(_WHERE)  # one list, two spellings (ruff reads the literal)


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'stc' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
