"""Resolver names -> factories; which QP backends this machine has."""

from __future__ import annotations

from stc.errors import ConfigError, ConfigTypeError, SolverNotFound
from stc.hierarchy import Resolver

METHODS = ("pinv", "cascade")


#: whole cascades compiled into one call, selected as a cascade "backend" by name: each solves
#: the reduced equality cascade only (no frozen form, no QP-native variant), every level still
#: by the named solver (solvers/cascade_daqp_compiled.py)
COMPILED_CASCADES = {"daqp-c": ("solvers.cascade_daqp_compiled", "CompiledDaqpCascade")}


def available_backends() -> list[str]:
    """QP backend names usable by the ``cascade`` resolver on this machine."""
    from solvers import qp

    return qp.available()


def compiled_cascades() -> list[str]:
    """The :data:`COMPILED_CASCADES` that can run here (their solver binding checked itself)."""
    return [name for name in COMPILED_CASCADES if _compiled_class(name) is not None]


def _compiled_class(name: str):
    import importlib

    module, cls = COMPILED_CASCADES[name]
    try:
        mod = importlib.import_module(module)
    except ImportError:
        return None
    return getattr(mod, cls) if mod.capi.AVAILABLE else None


def cascade_resolver(backend: str, **options) -> Resolver:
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
