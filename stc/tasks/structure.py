"""Task attributes a compiled graph takes as constants, and a counter of their changes.

``stc.codegen.CompiledStack`` compiles a stack's rows once; what its graph bakes in (a frame's
name, the selected rows, the reference, the form, the orientation error, the drift, the
activation, the switching) must not change behind it. Its certificate catches such a change one
tick in ``check_every``; :class:`Structural` makes it visible at once: every assignment of one
of these attributes (on any task) bumps :func:`version`, so that a compiled stack compares one
integer a tick and looks at its own tasks only when it moved. Reads cost a Python call (~0.1 us),
on the Python rows' path only; the compiled path packs targets and gains, never these.

An array attribute changed in place (``task.rows[0] = 2``) is not seen here; the certificate
still is (docs/codegen.md).
"""

from __future__ import annotations

_MISSING = object()
_version = 0


def version() -> int:
    """How many structural assignments have been made, on all tasks, since import."""
    return _version


def structural_names(cls: type) -> tuple[str, ...]:
    """The attributes of ``cls`` (and its bases) declared :class:`Structural`."""
    found = {n for k in cls.__mro__ for n, v in vars(k).items() if isinstance(v, Structural)}
    return tuple(sorted(found))


class Structural:
    """A data descriptor for a structural task attribute (module docstring)."""

    def __init__(self, default=_MISSING):
        self.default = default
        self.name = self.key = ""

    def __set_name__(self, owner, name: str) -> None:
        self.name, self.key = name, f"_structural_{name}"

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        try:
            return obj.__dict__[self.key]
        except KeyError:
            if self.default is _MISSING:
                raise AttributeError(
                    f"{type(obj).__name__!s} has no attribute {self.name!r}"
                ) from None
            return self.default

    def __set__(self, obj, value) -> None:
        global _version
        obj.__dict__[self.key] = value
        _version += 1
