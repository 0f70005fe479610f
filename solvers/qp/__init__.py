"""QP backends: one module per solver, one uniform ``solve(problem, state)`` (see ``base``).

Backends are discovered from the data table :data:`BACKENDS`, never imported eagerly: a solver
that is not installed is simply not available, and :func:`missing` says which pip package would
provide it. CasADi plugins also need ``casadi.has_conic``; qpsolvers names need the solver to be in
``qpsolvers.available_solvers``.

Example:
    >>> from solvers.qp import available, make_backend
    >>> backend = make_backend("proxsuite")
    >>> result, state = backend.solve(problem)            # doctest: +SKIP
    >>> result, state = backend.solve(next_problem, state)  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import NamedTuple

from stc.errors import SolverNotFound

from .base import QPBackend, QPProblem, QPResult, QPStatus, accuracy_of, check


class Entry(NamedTuple):
    """Where a backend lives: module (relative to this package), constructor args, pip name."""

    module: str
    args: tuple
    pip: str


#: every backend this package knows, in order of preference (direct APIs first)
BACKENDS: dict[str, Entry] = {
    "proxsuite": Entry("proxsuite_", (), "proxsuite"),
    "osqp": Entry("osqp_", (), "osqp"),
    "daqp": Entry("daqp_", (), "daqp"),
    "quadprog": Entry("quadprog_", (), "quadprog"),
    "piqp": Entry("piqp_", (), "piqp"),
    **{
        f"qpsolvers:{s}": Entry("qpsolvers_", (s,), f"qpsolvers[{s}]")
        for s in ("clarabel", "daqp", "osqp", "piqp", "proxqp", "quadprog")
    },
    **{
        f"casadi:{p}": Entry("casadi_", (p,), "casadi")
        for p in ("qpoases", "osqp", "proxqp", "highs")
    },
}


#: backends that run but are not certified: selectable by name, left out of ``available()``
EXPERIMENTAL: dict[str, str] = {
    "casadi:highs": "HiGHS returns status 'Not Set' with no answer on some well-posed cascade "
    "levels, and its best agreement with pinv is ~1.4e-9 (stc equiv, 200 draws)",
}


def _usable(name: str, module) -> bool:
    """Importable is not enough for the wrapper backends: the inner solver must be there too."""
    entry = BACKENDS[name]
    if entry.module == "casadi_":
        return bool(module.casadi.has_conic(entry.args[0]))
    if entry.module == "qpsolvers_":
        return entry.args[0] in module.qpsolvers.available_solvers
    return True


def _probe(name: str):
    """The backend's module if the backend can run here, else ``None``."""
    try:
        module = importlib.import_module(f".{BACKENDS[name].module}", __name__)
    except ImportError:
        return None
    try:
        return module if _usable(name, module) else None
    except Exception:  # a broken plugin loader must not take discovery down with it
        return None


def backend_names() -> list[str]:
    """Every backend name this package knows, available here or not."""
    return list(BACKENDS)


def available(experimental: bool = False) -> list[str]:
    """The certified backend names that can run on this machine (and the experimental ones)."""
    return [
        name
        for name in BACKENDS
        if (experimental or name not in EXPERIMENTAL) and _probe(name) is not None
    ]


def missing() -> dict[str, str]:
    """Backend name -> pip package (or extra) that would make it available."""
    return {name: BACKENDS[name].pip for name in BACKENDS if _probe(name) is None}


def _listing() -> str:
    extra = [n for n in available(experimental=True) if n in EXPERIMENTAL]
    text = f"available here: {', '.join(available()) or 'none'}"
    return text + (f"; experimental: {', '.join(extra)}" if extra else "")


def make_backend(name: str) -> QPBackend:
    """Build the backend called ``name``.

    Raises:
        SolverNotFound: the name is unknown, or its package is not installed; the message lists
            the available names (and, for a missing one, the pip package that installs it).
    """
    if name not in BACKENDS:
        raise SolverNotFound(f"unknown QP backend {name!r}; {_listing()}")
    module = _probe(name)
    if module is None:
        raise SolverNotFound(
            f"QP backend {name!r} is not installed here (pip install {BACKENDS[name].pip}); "
            f"{_listing()}"
        )
    return module.Backend(*BACKENDS[name].args)


__all__ = [
    "BACKENDS",
    "EXPERIMENTAL",
    "QPBackend",
    "QPProblem",
    "QPResult",
    "QPStatus",
    "accuracy_of",
    "available",
    "backend_names",
    "check",
    "make_backend",
    "missing",
]
