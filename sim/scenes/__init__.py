"""Scenes by name. Each module holds one workcell and its config dataclass, and registers it.

``@register_scene("polishing", config=PolishingConfig)`` on the scene class; a scene without a
config table (``config=None``) takes only the robot's name. Nothing else lists the names.
"""

from __future__ import annotations

from stc.config import build_dataclass
from stc.errors import ConfigError
from stc.registry import Registry

SCENES = Registry("scenario.name", ("sim.scenes",), noun="scene ")


def register_scene(name: str, config: type | None):
    """Class decorator: the scene ``name``, configured by the ``[scene]`` table as ``config``."""
    return SCENES.register(name, config=config)


def scene_names() -> list[str]:
    return SCENES.names()


def make_scene(name: str, table: dict | None = None, robot: str = "sawyer"):
    """Build the scene ``name`` from its ``[scene]`` table (checked key by key)."""
    entry = SCENES.get(name)
    cls, cfg_cls = entry.obj, entry.info["config"]
    if cfg_cls is None:
        table = dict(table or {})
        robot = table.pop("robot", robot)
        if table:
            raise ConfigError(f"scene.{next(iter(table))}", "unknown key; valid keys: ['robot']")
        return cls(robot)
    return cls(build_dataclass(cfg_cls, table or {}, "scene"))
