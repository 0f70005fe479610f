"""A task stack from a config: ``[[stack.level]]`` tables of :mod:`stc.tasks` tasks.

In the spirit of OpenSoT's YAML stacks: each level (index 0 the highest priority) lists its
tasks, each task names its class of :mod:`stc.tasks` with ``type`` and gives the keyword
arguments of its constructor::

    [[stack.level]]
    [[stack.level.task]]
    type = "ForceTask"
    rows = ["Fz"]            # or wrench indices: [2]
    target = -10.0           # N: what the surface exerts on the tool, so pressing is < 0
    Kc = 0.1
    gains = { law = "m5", u_plus = 0.5, W = [0.02] }

    [[stack.level]]
    [[stack.level.task]]
    type = "FrameTask"
    frame = "tool"
    kp = 25.0
    kd = 10.0
    target = { kind = "circle", radius = 0.05, period = 8.0, start_s = 2.0 }

A FrameTask's ``target`` is a trajectory table of :mod:`stc.trajectories` (default: hold the
start pose). A PostureTask's ``target`` is a list of joint values, a table ``{joint = value}``
(the others at home) or the name of one of the robot's postures. A ForceTask's ``gains`` is a
:class:`stc.gains.GainParams` table (its ``W`` one weight per row). Everything is checked when
the stack is built against the robot: unknown task types, parameters, frames and joints raise
:class:`~stc.errors.ConfigError` naming the full key (``stack.level[1].task[0].kp``) and listing
what exists.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import numpy as np

from stc.config import build_dataclass, qualify
from stc.errors import ConfigError, StcError
from stc.gains import GainParams, SwitchingGain
from stc.robot import Robot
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
from stc.trajectories import PoseReference, trajectory_from_table

TASK_TYPES: dict[str, type[TaskBase]] = {
    cls.__name__: cls
    for cls in (
        FrameTask,
        PostureTask,
        JointLimitTask,
        JointSpeedLimitTask,
        ForceTask,
        ApproachTask,
        BoundaryTask,
        PlaneTask,
        AdmittanceTask,
    )
}
#: names of the rows of a wrench ``[F; tau]`` (ForceTask ``rows``)
WRENCH_ROWS = ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")
#: parameters given per joint (a list of ``robot.n`` values, or one number)
PER_JOINT = {
    "PostureTask": ("kp", "kd", "target"),
    "JointLimitTask": ("margin",),
    "JointSpeedLimitTask": ("limit",),
}


@dataclass
class StackTask:
    """One task of the stack with where it came from and, for a FrameTask, its trajectory."""

    task: TaskBase
    key: str  # stack.level[i].task[j]
    level: int
    trajectory: object = None
    reference: PoseReference | None = None


class ConfiguredStack:
    """The :class:`stc.tasks.Stack` of a config and the targets that move its tasks."""

    def __init__(self, entries: list[StackTask], levels: int):
        self.entries = entries
        grouped: list[list[TaskBase]] = [[] for _ in range(levels)]
        for e in entries:
            grouped[e.level].append(e.task)
        self.stack = Stack(grouped)

    def of_type(self, cls) -> list[StackTask]:
        return [e for e in self.entries if isinstance(e.task, cls)]

    def reset(self, robot: Robot, q: np.ndarray) -> None:
        """Bind every FrameTask's trajectory to the frame's pose at ``q``; reset task states."""
        self.stack.reset()
        for e in self.entries:
            if e.trajectory is not None:
                task = e.task
                assert isinstance(task, FrameTask)
                e.reference = PoseReference(e.trajectory, robot.frame_pose(q, task.frame))
        self.set_targets(0.0)

    def set_targets(self, tau: float) -> None:
        """Every FrameTask's target, twist and its rate at ``tau`` s since the reset (the pose
        alone where the task differences its targets, ``target_rates = "backward"``)."""
        for e in self.entries:
            if e.reference is not None:
                task = e.task
                assert isinstance(task, FrameTask)
                pose = e.reference.pose(tau)
                task.set_target(*(pose[:1] if task.target_rates == "backward" else pose))


def build_stack(table: dict, robot: Robot, Ts: float) -> ConfiguredStack:
    """The stack of a ``[stack]`` table for ``robot`` (``Ts``: the gain laws' period)."""
    if not isinstance(table, dict) or "level" not in table:
        raise ConfigError("stack", "needs [[stack.level]] tables, each with [[stack.level.task]]")
    for k in table:
        if k != "level":
            raise ConfigError(f"stack.{k}", "unknown key; valid keys here: ['level']")
    levels = table["level"]
    if not isinstance(levels, list) or not levels:
        raise ConfigError("stack.level", "needs at least one [[stack.level]] table")
    entries: list[StackTask] = []
    names: dict[str, str] = {}
    for i, lv in enumerate(levels):
        key = f"stack.level[{i}]"
        if not isinstance(lv, dict):
            raise ConfigError(key, f"must be a table, got {lv!r}")
        for k in lv:
            if k != "task":
                raise ConfigError(f"{key}.{k}", "unknown key; valid keys here: ['task']")
        tasks = lv.get("task")
        if isinstance(tasks, dict):
            tasks = [tasks]
        if not isinstance(tasks, list) or not tasks:
            raise ConfigError(f"{key}.task", "a level needs at least one [[stack.level.task]]")
        for j, spec in enumerate(tasks):
            tkey = f"{key}.task[{j}]"
            entry = build_task(spec, tkey, i, robot, Ts)
            name = entry.task.name
            if name in names:
                raise ConfigError(
                    f"{tkey}.name",
                    f"task name {name!r} is taken by {names[name]}; give each task a name",
                )
            names[name] = tkey
            entries.append(entry)
    return ConfiguredStack(entries, len(levels))


def _parameters(cls: type) -> dict[str, inspect.Parameter]:
    params = dict(inspect.signature(cls).parameters)
    if cls is ForceTask:  # the gain law is a table of GainParams here
        params["gains"] = params.pop("gain_law").replace(name="gains")
    if cls is FrameTask or "switching" in params:
        # the backward differences' and the next-sample rows' period is the plant's Ts
        params.pop("Ts")
    return params


def build_task(spec, tkey: str, level: int, robot: Robot, Ts: float) -> StackTask:
    """One ``[[stack.level.task]]`` table -> its task, every key checked (module docstring)."""
    if not isinstance(spec, dict):
        raise ConfigError(tkey, f"must be a table with type = one of {sorted(TASK_TYPES)}")
    kind = spec.get("type")
    if kind not in TASK_TYPES:
        raise ConfigError(
            f"{tkey}.type", f"unknown task {kind!r}; valid tasks: {sorted(TASK_TYPES)}"
        )
    cls = TASK_TYPES[kind]
    params = _parameters(cls)
    kwargs = {k: v for k, v in spec.items() if k != "type"}
    for k in kwargs:
        if k not in params:
            raise ConfigError(
                f"{tkey}.{k}", f"unknown parameter of {kind}; valid: {['type', *sorted(params)]}"
            )
    for k, p in params.items():
        if p.default is inspect.Parameter.empty and k not in kwargs:
            raise ConfigError(f"{tkey}.{k}", f"{kind} needs {k!r} (required parameter)")
    if "frame" in params:
        frame = kwargs.get("frame", params["frame"].default)
        try:
            robot.frame_id(frame)
        except StcError as exc:
            raise ConfigError(f"{tkey}.frame", str(exc)) from exc
    trajectory = None
    if cls is FrameTask:
        if kwargs.get("orientation", "log") == "rpy":  # a 6-vector target, the papers' reading
            raise ConfigError(
                f"{tkey}.orientation",
                "'rpy' takes [x y z roll pitch yaw] targets, the trajectories of a config give "
                "poses: use 'log' (the default) here; 'rpy' is for the paper controllers",
            )
        trajectory = trajectory_from_table(kwargs.pop("target", {}), f"{tkey}.target")
        if "backward" in (kwargs.get("drift"), kwargs.get("target_rates")):
            kwargs["Ts"] = Ts
    if kwargs.get("switching") == "discrete":  # docs/discrete-switching.md
        kwargs["Ts"] = Ts
    if cls is PostureTask and "target" in kwargs:
        kwargs["target"] = _posture(kwargs["target"], f"{tkey}.target", robot)
    for k in PER_JOINT.get(kind, ()):
        if k in kwargs:
            _per_joint(kwargs[k], f"{tkey}.{k}", robot)
    if cls is ForceTask:
        kwargs["rows"] = _rows(kwargs.get("rows", params["rows"].default), f"{tkey}.rows")
        gkey = f"{tkey}.gains"
        gains = build_dataclass(GainParams, _table(kwargs.pop("gains", {}), gkey), gkey)
        try:
            kwargs["gain_law"] = SwitchingGain(gains, Ts, rows=len(kwargs["rows"]))
        except ConfigError as exc:
            raise ConfigError(qualify(f"{tkey}.gains", exc.key), exc.detail) from exc
    try:
        task = cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(qualify(tkey, exc.key), exc.detail) from exc
    except StcError as exc:
        raise ConfigError(_culprit(str(exc), tkey, kwargs), str(exc)) from exc
    return StackTask(task, tkey, level, trajectory)


def _table(value, key: str) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(key, f"must be a table, got {value!r}")
    return value


def _culprit(message: str, tkey: str, kwargs: dict) -> str:
    """The key a task's own error is about: the parameter its message names (``'force'.Kc:``)."""
    for k in kwargs:
        if f".{k}:" in message or f".{k} " in message or message.startswith(f"{k}:"):
            return f"{tkey}.{k}"
    return tkey


def _rows(rows, key: str) -> list[int]:
    if not isinstance(rows, list | tuple) or not rows:
        raise ConfigError(key, f"must be a list of wrench rows {list(WRENCH_ROWS)} or 0..5")
    out = []
    for k, r in enumerate(rows):
        if isinstance(r, str):
            if r not in WRENCH_ROWS:
                raise ConfigError(f"{key}[{k}]", f"unknown row {r!r}; valid: {list(WRENCH_ROWS)}")
            r = WRENCH_ROWS.index(r)
        if isinstance(r, bool) or not isinstance(r, int) or not 0 <= r < 6:
            raise ConfigError(f"{key}[{k}]", f"must be a row name or an index 0..5, got {r!r}")
        out.append(r)
    return out


def _per_joint(value, key: str, robot: Robot) -> None:
    if isinstance(value, list) and len(value) != robot.n:
        raise ConfigError(
            key,
            f"needs one value per joint ({robot.n}: {list(robot.joint_names)}) or one number, "
            f"got {len(value)}",
        )


def _posture(value, key: str, robot: Robot):
    """A posture target: a list, ``{joint = value}`` (others at home) or a posture's name."""
    if isinstance(value, str):
        postures = {"home": robot.q_home, **robot.postures}
        if value not in postures:
            raise ConfigError(key, f"unknown posture {value!r}; valid: {sorted(postures)}")
        return np.array(postures[value], float)
    if isinstance(value, dict):
        q = robot.q_home.copy()
        for joint, v in value.items():
            if joint not in robot.joint_names:
                raise ConfigError(
                    f"{key}.{joint}", f"unknown joint; valid joints: {list(robot.joint_names)}"
                )
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ConfigError(f"{key}.{joint}", f"must be a number, got {v!r}")
            q[robot.joint_names.index(joint)] = float(v)
        return q
    return value
