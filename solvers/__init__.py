"""The backend layer: resolvers that implement :class:`stc.hierarchy.Resolver`.

The names below are loaded from :mod:`solvers.registry` on first use (PEP 562), so that importing
a submodule (``solvers.cascade_kernel``, ``solvers.qp``) does not import the registry, and no
module of this package imports from this file: each imports the submodule that defines a name.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from solvers.registry import METHODS, available_backends, make_resolver

__all__ = ["METHODS", "available_backends", "make_resolver"]


def __getattr__(name: str):
    if name in __all__:
        return getattr(importlib.import_module("solvers.registry"), name)
    raise AttributeError(f"module 'solvers' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
