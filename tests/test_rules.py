"""One definition of each rule (issue #15): the rank decision, the rtol check.

Each test fails if a rule grows a second home again: a copied constant, a constructor with its
own rtol check, a message in another style.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from stc import rank
from stc.config import ResolverConfig
from stc.errors import ConfigError, ConfigTypeError

ROOT = Path(__file__).resolve().parents[1]


def _sources(*folders: str):
    for folder in folders:
        yield from sorted((ROOT / folder).rglob("*.py"))


def test_noise_floor_is_defined_once():
    """``NOISE_FLOOR = ...`` appears in stc/rank.py only (solvers and codegen import it)."""
    homes = []
    for path in _sources("stc", "solvers"):
        for node in ast.walk(ast.parse(path.read_text())):
            targets = node.targets if isinstance(node, ast.Assign) else []
            if isinstance(node, ast.AnnAssign):
                targets = [node.target]
            if any(isinstance(t, ast.Name) and t.id == "NOISE_FLOOR" for t in targets):
                homes.append(path.relative_to(ROOT).as_posix())
    assert homes == ["stc/rank.py"]


def test_every_user_of_the_floor_holds_the_same_object():
    import solvers.cascade_daqp_compiled
    import solvers.cascade_projector
    import solvers.pinv
    from stc.codegen import solve_000

    for module in (solvers.pinv, solvers.cascade_projector, solvers.cascade_daqp_compiled):
        assert module.NOISE_FLOOR is rank.NOISE_FLOOR, module.__name__
    assert solve_000.NOISE_FLOOR is rank.NOISE_FLOOR


def test_threshold_is_the_rule_of_000_section_7():
    s = np.array([2.0, 1e-3])
    assert rank.threshold(s, 1e-2, 1.0) == 2e-2  # rtol * s_max
    assert rank.threshold(s, 0.0, 5.0) == rank.NOISE_FLOOR * 5.0  # the floor
    assert rank.truncated_svd(np.diag([2.0, 1e-3]), 1e-2, 2.0).rank == 1


def _constructors():
    """Every resolver constructor that takes ``rtol``, and the config."""
    from solvers.cascade import CascadeResolver
    from solvers.pinv import PinvResolver
    from solvers.qp import available
    from solvers.registry import compiled_cascades, make_resolver

    yield "pinv", lambda r: PinvResolver(rtol=r)
    for b in available()[:1]:
        yield f"cascade:{b}", lambda r, b=b: CascadeResolver(b, rtol=r)
    for b in compiled_cascades():
        yield f"cascade:{b}", lambda r, b=b: make_resolver("cascade", backend=b, rtol=r)
    yield "config", lambda r: ResolverConfig(rtol=r).validate()


BAD = [
    (True, ConfigTypeError, "must be a number, got bool True"),  # True is 1.0 to numpy
    ("0.1", ConfigTypeError, "must be a number, got str '0.1'"),
    (1.0, ConfigError, r"must be in \[0, 1\), got 1.0"),
    (-1e-3, ConfigError, r"must be in \[0, 1\), got -0.001"),
    (float("nan"), ConfigError, r"must be in \[0, 1\), got nan"),
]


@pytest.mark.parametrize("value, error, message", BAD)
def test_rtol_is_checked_once_with_one_message(value, error, message):
    """Each constructor and the config refuse a bad rtol with check_rtol's error and words."""
    with pytest.raises(error, match=message) as expected:
        rank.check_rtol(value)
    for label, build in _constructors():
        with pytest.raises(error) as info:
            build(value)
        assert info.value.key == "resolver.rtol", label
        assert str(info.value) == str(expected.value), label


def test_rtol_check_accepts_the_range():
    assert rank.check_rtol(0) == 0.0 and isinstance(rank.check_rtol(0), float)
    assert rank.check_rtol(np.float64(1e-2)) == 1e-2
    with pytest.raises(ConfigError, match="'equiv.rtol'"):
        rank.check_rtol(2.0, key="equiv.rtol")


# --- resolvers declare capabilities ------------------------------------------------------------


def _resolver_names() -> list[str]:
    from solvers.qp import available
    from solvers.registry import compiled_cascades

    return ["pinv", *available(), *compiled_cascades()]


def _build(name: str, **options):
    from solvers.registry import make_resolver

    if name == "pinv":
        return make_resolver("pinv", **options)
    return make_resolver("cascade", backend=name, **options)


@pytest.mark.parametrize("name", _resolver_names())
def test_capabilities_match_what_the_resolver_accepts(name):
    """Every form and variant a resolver declares it builds; every other one is a ConfigError."""
    from solvers.cascade import FORMS
    from solvers.registry import capabilities

    caps = capabilities(name)
    assert _build(name).capabilities == caps
    if name != "pinv":
        assert capabilities(f"cascade:{name}") == caps
    for form in FORMS:
        if form in caps.forms:
            assert _build(name, form=form).capabilities == caps
        else:
            with pytest.raises(ConfigError):
                _build(name, form=form)
    if caps.qp_native:
        assert caps.inequalities  # the variant poses inequality rows
        assert _build(name, qp_native=True).qp_native
    else:
        with pytest.raises(ConfigError):
            _build(name, qp_native=True)
    assert _build(name).qp_native is False


def test_daqp_c_is_a_compiled_cascade_of_the_reduced_form():
    from solvers.registry import COMPILED_CASCADES, capabilities, compiled_cascades, make_resolver
    from stc.hierarchy import Capabilities

    caps = capabilities("daqp-c")
    assert caps == Capabilities(forms=("reduced",), compiled=True)
    assert capabilities("cascade:daqp-c") == caps
    assert not capabilities("daqp").compiled and capabilities("daqp").forms == ("reduced", "frozen")
    assert set(compiled_cascades()) <= set(COMPILED_CASCADES)
    if "daqp-c" in compiled_cascades():  # still selected as a backend name, as configs do
        r = make_resolver("cascade", backend="daqp-c")
        assert r.name == "cascade:daqp-c" and r.capabilities.compiled
        cfg = ResolverConfig(method="cascade", backend="daqp-c")
        cfg.validate()
        assert make_resolver(cfg.method, **cfg.resolver_options()).capabilities == caps


def test_capabilities_of_an_unknown_name_is_solver_not_found():
    from solvers.registry import capabilities
    from stc.errors import SolverNotFound

    with pytest.raises(SolverNotFound, match="nope"):
        capabilities("nope")


def test_equivalence_asks_the_capabilities():
    """``stc equiv`` runs each backend in the forms it declares: daqp-c in the reduced form."""
    from solvers.equivalence import run_equivalence
    from solvers.registry import compiled_cascades

    backends = ["daqp", *compiled_cascades()]
    out = run_equivalence(draws=2, backends=backends, forms=("reduced", "frozen"))
    expected = {"cascade:daqp", "cascade:daqp:frozen"} | {f"cascade:{b}" for b in backends[1:]}
    assert set(out) == expected
    with pytest.raises(ConfigError, match="no resolver to check"):
        run_equivalence(draws=2, backends=compiled_cascades() or ["nope"], forms=("frozen",))


def test_recording_resolver_forwards_what_a_controller_asks():
    from solvers.registry import make_resolver
    from solvers.replay import RecordingResolver

    for inner in (make_resolver("pinv"), make_resolver("cascade", backend="daqp", qp_native=True)):
        rec = RecordingResolver(inner)
        assert rec.capabilities == inner.capabilities
        assert rec.qp_native == inner.qp_native
        assert rec.name == inner.name


# --- no import cycle through solvers/__init__ --------------------------------------------------


def test_no_module_of_solvers_imports_the_package_init():
    """Inside ``solvers/`` a name is imported from the submodule that defines it: never
    ``from solvers import X`` (X resolved through ``solvers/__init__``), nor ``import solvers``."""
    offenders = []
    for path in _sources("solvers"):
        for node in ast.walk(ast.parse(path.read_text())):
            bare = isinstance(node, ast.Import) and any(a.name == "solvers" for a in node.names)
            if bare or (isinstance(node, ast.ImportFrom) and node.module == "solvers"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def test_a_kernel_imports_without_the_registry():
    """``import solvers.cascade_kernel`` in a fresh interpreter: the package's ``__init__`` runs
    (Python runs it first) but loads nothing, the registry and the resolvers stay unimported; the
    package's names still load on first use."""
    import subprocess
    import sys

    code = (
        "import sys, solvers.cascade_kernel\n"
        "loaded = {m for m in sys.modules if m.startswith(('solvers', 'stc'))}\n"
        "assert not loaded & {'solvers.registry', 'stc.hierarchy', 'solvers.pinv'}, loaded\n"
        "from solvers import METHODS, make_resolver\n"
        "assert METHODS == ('pinv', 'cascade') and make_resolver('pinv').name == 'pinv'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_every_raise_of_stc_names_a_specific_error():
    """No bare ``raise StcError(...)`` in stc, solvers or sim: each raise is a subclass that says
    what went wrong, and each subclass is also the builtin a caller would catch (``ValueError``
    for a bad value, ``TypeError``, ``LookupError``, ``RuntimeError``, ``OSError``,
    ``ImportError``), so that ``except ValueError`` works as it does for numpy and scipy."""
    from stc import errors

    bare = []
    for package in ("stc", "solvers", "sim"):
        for path in _sources(package):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
                    f = node.exc.func
                    if isinstance(f, ast.Name) and f.id == "StcError":
                        bare.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert bare == []
    builtins = (ValueError, TypeError, LookupError, RuntimeError, OSError, ImportError)
    for name in dir(errors):
        cls = getattr(errors, name)
        if isinstance(cls, type) and issubclass(cls, errors.StcError):
            if cls in (errors.StcError, errors.Interrupted):  # the base; a signal, not a fault
                continue
            assert issubclass(cls, builtins), name
