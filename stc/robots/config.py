"""``[robot]`` of a config: which arm a run controls, by name, file or pip package.

Exactly one source:

- ``name = "sawyer"``: a robot of :func:`stc.robots.get_robot` (the papers' arms, and the Panda
  and UR arms of example-robot-data);
- ``urdf = "path/arm.urdf"`` or ``mjcf = "path/arm.xml"`` with ``tip = "FRAME"``: a model file
  (a relative path is read from the working directory);
- ``package = "DIST:MODEL"``: a model a pip distribution ships. ``example-robot-data:panda``
  (``ur3``, ``ur5``, ``ur10``) is the robot of :mod:`stc.robots.example_robots`; any other
  ``DIST:relative/path.urdf`` (or ``.xml``) is the file of that path among the files the
  distribution installed, with ``tip``.

``options`` go to the robot's builder (``tool_length`` for the Sawyer, ``base`` / ``tool`` /
``q_home`` for a model file).
"""

from __future__ import annotations

import importlib.metadata
import os
from dataclasses import dataclass, field
from pathlib import Path

from stc.errors import ConfigError, MissingExtra, RobotModelError

SOURCES = ("name", "urdf", "mjcf", "package")


@dataclass
class RobotConfig:
    """``[robot]``: the arm (module docstring)."""

    name: str = ""
    urdf: str = ""
    mjcf: str = ""
    package: str = ""
    tip: str = ""  # the frame to control, for a model file
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        given = [s for s in SOURCES if getattr(self, s)]
        if len(given) != 1:
            raise ConfigError(
                "robot", f"needs exactly one of {list(SOURCES)}, got {given or 'none'}"
            )
        if (self.urdf or self.mjcf) and not self.tip:
            raise ConfigError("robot.tip", "a model file needs tip = FRAME, the frame to control")
        if self.package and ":" not in self.package:
            raise ConfigError(
                "robot.package",
                f"must look like 'DIST:MODEL' (e.g. 'example-robot-data:panda'), "
                f"got {self.package!r}",
            )

    @property
    def source(self) -> str:
        return next(s for s in SOURCES if getattr(self, s))


def robot_source(cfg: RobotConfig, base_dir: str | os.PathLike | None = None):
    """``(name_or_path, options)`` for :func:`stc.robots.get_robot` (what the plant builds)."""
    options = dict(cfg.options)
    if cfg.tip:
        options["tip"] = cfg.tip
    if cfg.name:
        return cfg.name, options
    if cfg.urdf or cfg.mjcf:
        path = Path(cfg.urdf or cfg.mjcf)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        key = f"robot.{cfg.source}"
        suffix = ".urdf" if cfg.urdf else ".xml"
        if path.suffix.lower() != suffix:
            raise ConfigError(key, f"must name a {suffix} file, got {str(path)!r}")
        if not path.is_file():
            raise ConfigError(key, f"no such file {str(path)!r}")
        return str(path), options
    return _package(cfg.package), options


def _package(spec: str) -> str:
    """``DIST:MODEL`` -> a robot name of example-robot-data, or the path of a shipped file."""
    from stc.robots.example_robots import DISTRIBUTION, ROBOTS

    dist, _, model = spec.partition(":")
    if dist == DISTRIBUTION and model in ROBOTS:
        return model
    if not model.lower().endswith((".urdf", ".xml")):
        known = [f"{DISTRIBUTION}:{r}" for r in ROBOTS]
        raise ConfigError(
            "robot.package",
            f"{spec!r} names no known model; known: {known}, or 'DIST:path/inside/it.urdf'",
        )
    try:
        files = importlib.metadata.distribution(dist).files or []
    except importlib.metadata.PackageNotFoundError:
        raise ConfigError(
            "robot.package", f"the distribution {dist!r} is not installed (pip install {dist})"
        ) from None
    hits = [f.locate() for f in files if str(f).replace("\\", "/").endswith(model)]
    for hit in hits:
        if Path(hit).is_file():
            return str(hit)
    raise ConfigError("robot.package", f"{dist!r} ships no file ending in {model!r}")


def build_robot(cfg: RobotConfig, base_dir: str | os.PathLike | None = None):
    """The :class:`stc.robot.Robot` of ``[robot]``; the builder's errors name ``robot.*``."""
    from stc.robots import get_robot

    name, options = robot_source(cfg, base_dir)
    try:
        return get_robot(name, **options)
    except TypeError as exc:  # an option the builder does not take
        raise ConfigError("robot.options", f"{exc}") from exc
    except (RobotModelError, MissingExtra) as exc:
        key = "robot.tip" if "frame" in str(exc) and cfg.tip else f"robot.{cfg.source}"
        raise ConfigError(key, str(exc)) from exc
