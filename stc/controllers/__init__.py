"""Controllers by name: each module builds a hierarchy per tick from a Measurement.

The generic ones live here (``hold_press``; ``base`` is what every controller shares), each
paper's in its package under ``stc.papers``. A controller registers itself where it is defined,
``@register_controller("tracking", params=TrackingParams)``; nothing else lists the names.
"""

from __future__ import annotations

from stc.registry import Registry

CONTROLLERS = Registry("scenario.controller", ("stc.controllers", "stc.papers"))


def register_controller(name: str, params: type, tables: tuple[str, ...] = ()):
    """Class decorator: the controller ``name``, built with a ``params`` dataclass (the
    ``[controller]`` table) and, as keyword arguments of the same names, the top-level config
    tables ``tables`` it reads besides (the ``stack`` controller: ``("stack",)``)."""
    return CONTROLLERS.register(name, params=params, tables=tuple(tables))


def controller_names() -> list[str]:
    return CONTROLLERS.names()


def controller_classes(name: str):
    """``(ControllerClass, ParamsClass)`` for ``name``; unknown names list the valid ones."""
    entry = CONTROLLERS.get(name)
    return entry.obj, entry.info["params"]


def controller_tables(name: str) -> tuple[str, ...]:
    """The top-level config tables the controller ``name`` is given besides ``[controller]``."""
    return CONTROLLERS.get(name).info.get("tables", ())
