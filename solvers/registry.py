"""Resolver names -> factories; which QP backends this machine has; what each resolver can do.

Every resolver class declares its :class:`~stc.hierarchy.Capabilities` (``capabilities``);
:func:`capabilities` answers by name, without building one, so that a caller asks what a name
can do instead of testing which table it is in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from stc.errors import ConfigError, ConfigTypeError, SolverNotFound
from stc.hierarchy import Capabilities, Resolver

METHODS = ("pinv", "cascade")


class CascadeLike(Resolver, Protocol):
    """A cascade resolver (general or compiled): a :class:`Resolver` with the acceptance
    tolerance of each level's QP answer."""

    accuracy: float


#: whole cascades compiled into one call, selected as a cascade "backend" by name, every level
#: still by the named solver (solvers/cascade_daqp_compiled.py); what each solves is declared by
#: its class (:func:`capabilities`: daqp-c, the reduced equality cascade only)
COMPILED_CASCADES = {"daqp-c": ("solvers.cascade_daqp_compiled", "CompiledDaqpCascade")}


def available_backends() -> list[str]:
    """QP backend names usable by the ``cascade`` resolver on this machine."""
    import solvers.qp as qp

    return qp.available()


def compiled_cascades() -> list[str]:
    """The :data:`COMPILED_CASCADES` that can run here (their solver binding checked itself)."""
    return [name for name in COMPILED_CASCADES if _compiled_class(name) is not None]


def _compiled_class(name: str, runnable: bool = True):
    """The class of a compiled cascade; ``None`` if it cannot be imported (or, with
    ``runnable``, if its solver binding cannot run here)."""
    import importlib

    module, cls = COMPILED_CASCADES[name]
    try:
        mod = importlib.import_module(module)
    except ImportError:
        return None
    return getattr(mod, cls) if mod.capi.AVAILABLE or not runnable else None


def capabilities(name: str) -> Capabilities:
    """What the resolver called ``name`` can do: ``"pinv"``, a QP backend of the cascade
    (``"osqp"``) or a compiled cascade (``"daqp-c"``), with or without the ``"cascade:"``
    prefix. Declared by the resolver's class; nothing is built or solved.

    Raises:
        SolverNotFound: an unknown name, or a compiled cascade whose module cannot be imported.
    """
    from solvers.qp import BACKENDS, _listing

    backend = name.removeprefix("cascade:")
    if name == "pinv":
        from solvers.pinv import PinvResolver

        return PinvResolver.capabilities
    if backend in COMPILED_CASCADES:
        cls = _compiled_class(backend, runnable=False)
        if cls is None:
            raise SolverNotFound(f"compiled cascade {backend!r} cannot be imported here")
        return cls.capabilities
    if backend in BACKENDS:
        from solvers.cascade import CascadeResolver

        return CascadeResolver.capabilities
    raise SolverNotFound(
        f"unknown resolver {name!r} (not 'pinv', a QP backend or a compiled cascade); "
        f"{_listing()}; compiled cascades: {', '.join(compiled_cascades()) or 'none'}"
    )


def cascade_resolver(backend: str, **options: Any) -> CascadeLike:
    """``CascadeResolver(backend, **options)``, or the compiled cascade of that name."""
    if backend in COMPILED_CASCADES:
        cls = _compiled_class(backend)
        if cls is None:
            raise SolverNotFound(f"cascade backend {backend!r} cannot run here (`stc backends`)")
        return cls(**options)
    from solvers.cascade import CascadeResolver

    return CascadeResolver(backend, **options)


def make_resolver(method: str, backend: str | None = None, **options) -> Resolver:
    """Build a resolver by name.

    Args:
        method: ``"pinv"`` or ``"cascade"``.
        backend: QP backend for ``"cascade"`` (ignored, and must be ``None``, for ``"pinv"``).
        **options: the resolver's own options (``rtol``, ``damping``, ``form``, ``qp_native``).

    Raises:
        SolverNotFound: unknown method or backend (the message lists what is available).
        ConfigError: an option the resolver does not take, or a bad value.
    """
    factory: Callable[..., Resolver]
    if method == "pinv":
        from solvers.pinv import PinvResolver

        if backend not in (None, "", "none"):
            raise ConfigError("resolver.backend", f"pinv takes no backend, got {backend!r}")
        factory = PinvResolver
    elif method == "cascade":
        if not backend:
            raise ConfigError(
                "resolver.backend", f"cascade needs a backend, one of {available_backends()}"
            )
        options = {"backend": backend, **options}
        factory = cascade_resolver
    else:
        raise SolverNotFound(f"unknown resolver method {method!r}; choose one of {METHODS}")
    try:
        return factory(**options)
    except ConfigTypeError:  # a TypeError too, but already naming the option and its value
        raise
    except TypeError as exc:
        raise ConfigError("resolver", f"{method} does not take these options: {exc}") from exc
