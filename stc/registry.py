"""Names a module declares for what it provides, found by importing its package's modules.

dm_control's suite pattern: a controller, a scene or a figure set registers itself where it is
defined (``@CONTROLLERS.register("tracking", params=TrackingParams)``) and no other file keeps a
list of names. The first lookup imports every module of the registry's packages (``pkgutil``),
so a new module is found by being there; names are then listed sorted, so the list a
:class:`~stc.errors.ConfigError` shows does not depend on the order modules were found.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field

from stc.errors import ConfigError


@dataclass(frozen=True)
class Entry:
    """What one name stands for: the registered object and the facts given with it."""

    name: str
    obj: object
    info: dict = field(default_factory=dict)


class Registry:
    """One kind of name (controllers, scenes, ...), looked up under one config key.

    Args:
        key: the config key an unknown name is reported against (``scenario.controller``).
        packages: dotted names of the packages whose modules (recursively) may register.
        noun: said before the name in the unknown-name message (``"scene "``), may be empty.
    """

    def __init__(self, key: str, packages: tuple[str, ...], noun: str = ""):
        self.key, self.packages, self.noun = key, packages, noun
        self._entries: dict[str, Entry] = {}
        self._discovered = False

    def register(self, name: str, **info):
        """Decorator: register the decorated object under ``name`` with ``info``."""

        def decorate(obj):
            known = self._entries.get(name)
            if known is not None and known.obj is not obj:
                raise ValueError(f"{self.key}: {name!r} registered twice ({known.obj}, {obj})")
            self._entries[name] = Entry(name, obj, dict(info))
            return obj

        return decorate

    def _discover(self) -> None:
        if self._discovered:
            return
        for package in self.packages:
            pkg = importlib.import_module(package)
            for mod in pkgutil.walk_packages(pkg.__path__, package + "."):
                importlib.import_module(mod.name)
        self._discovered = True

    def names(self) -> list[str]:
        self._discover()
        return sorted(self._entries)

    def find(self, name: str) -> Entry | None:
        """The entry of ``name``, or None when nothing registered it."""
        self._discover()
        return self._entries.get(name)

    def get(self, name: str) -> Entry:
        """The entry of ``name``; an unknown name is a ConfigError listing the known ones."""
        entry = self.find(name)
        if entry is None:
            raise ConfigError(self.key, f"unknown {self.noun}{name!r}; valid: {self.names()}")
        return entry
