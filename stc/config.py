"""Typed configuration from TOML: plain dataclasses, validated with errors that name the key.

A config file is a set of TOML tables that map onto the dataclasses below. Unknown keys, wrong
types and out-of-range values raise :class:`stc.errors.ConfigError` naming the dotted key
(``resolver.rtol``) and the value; nothing is silently swapped, clipped or defaulted. Overrides
from the command line (``--set resolver.rtol=1e-3``) are parsed as TOML values and go through the
same checks.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from stc.errors import ConfigError, ConfigTypeError
from stc.rank import check_rtol
from stc.validate import bool_option, int_option, plain

#: seeds feed ``np.random.default_rng``, which takes integers >= 0 only; the top is TOML's int64
SEED_RANGE = (0, 2**63 - 1)


@dataclass
class ResolverConfig:
    """``[resolver]``: which formulation solves the hierarchy, and how."""

    method: str = "pinv"  # "pinv" or "cascade"
    backend: str = ""  # QP backend for "cascade" (see `stc backends`)
    rtol: float = 1e-2  # 000 section 7: singular values below 1/100 of the largest dropped
    damping: float = 0.0  # pinv only: damping of the step (never of the projector)
    form: str = "reduced"  # cascade: "reduced" (null-space coordinates) or "frozen"
    qp_native: bool = False  # cascade: switching rows as inequalities (a different controller)
    accuracy: float = 0.0  # cascade: acceptance tolerance of each QP; 0 = the backend's own
    # pinv, 000 only: run the whole tick as compiled C (stc.codegen, docs/codegen.md), the
    # Python tick answering where the C cannot certify the pinv's ranks
    compiled_tick: bool = False

    def validate(self) -> None:
        # the types first (a dataclass built in Python skips _coerce): "no" is not False
        for key in ("qp_native", "compiled_tick"):
            bool_option(f"resolver.{key}", getattr(self, key))
        if self.method not in ("pinv", "cascade"):
            raise ConfigError(
                "resolver.method", f"must be 'pinv' or 'cascade', got {self.method!r}"
            )
        if self.method == "cascade" and not self.backend:
            raise ConfigError("resolver.backend", "cascade needs a backend (see `stc backends`)")
        if self.method == "pinv" and self.backend:  # else the run would record a backend unused
            raise ConfigError(
                "resolver.backend", f"method 'pinv' takes no backend, got {self.backend!r}"
            )
        check_rtol(self.rtol)  # the rule of every resolver constructor (stc.rank)
        _check_range("resolver.damping", self.damping, 0.0, math.inf)
        _check_range("resolver.accuracy", self.accuracy, 0.0, 1.0)
        if self.form not in ("reduced", "frozen"):
            raise ConfigError("resolver.form", f"must be 'reduced' or 'frozen', got {self.form!r}")
        if self.compiled_tick and (self.method != "pinv" or self.damping):
            raise ConfigError(
                "resolver.compiled_tick",
                "the compiled tick reproduces the undamped pinv: needs method = 'pinv' and "
                f"damping = 0, got method {self.method!r}, damping {self.damping!r}",
            )

    @property
    def label(self) -> str:
        """``"pinv"`` or ``"cascade:<backend>"`` (``":native"`` for the QP-native variant)."""
        if self.method == "pinv":
            return "pinv:compiled" if self.compiled_tick else "pinv"
        return f"cascade:{self.backend}" + (":native" if self.qp_native else "")

    def resolver_options(self) -> dict:
        """Keyword options for :func:`solvers.make_resolver`."""
        if self.method == "pinv":
            return {"rtol": self.rtol, "damping": self.damping}
        opts = {"backend": self.backend, "rtol": self.rtol, "form": self.form}
        opts["qp_native"] = self.qp_native
        if self.accuracy:
            opts["accuracy"] = self.accuracy
        return opts


@dataclass
class EquivConfig:
    """``[equiv]``: the random equivalence check."""

    draws: int = 200
    seed: int = 0
    tolerance: float = 1e-9  # max relative disagreement with pinv allowed per backend

    def validate(self) -> None:
        int_option("equiv.draws", self.draws, 1)
        check_seed("equiv.seed", self.seed)
        _check_range("equiv.tolerance", self.tolerance, 0.0, 1.0)


@dataclass
class ScenarioConfig:
    """``[scenario]``: which scene, which controller, how long."""

    name: str = "polishing"  # a scene of sim.scenes
    controller: str = "hold_press"  # a controller of stc.controllers
    duration_s: float = 10.0
    experiment: str = ""  # a scene/controller variant, e.g. "comparison" (000) or "1" (002)
    seed: int = 0

    def validate(self) -> None:
        _check_range("scenario.duration_s", self.duration_s, 1e-9, math.inf)
        check_seed("scenario.seed", self.seed)


@dataclass
class CompareConfig:
    """``[compare]``: the cross-checks of a run.

    ``closed_loop`` lists further resolvers to run the whole scenario with (``"pinv"``,
    ``"pinv:compiled"`` (the C tick of 000), ``"cascade:<backend>"``,
    ``"cascade:<backend>:native"``); ``replay`` lists the cascade backends that re-solve every
    recorded tick of the main run (``"all"``: every available one).
    """

    closed_loop: list[str] = field(default_factory=list)
    replay: list[str] = field(default_factory=lambda: ["all"])

    def validate(self) -> None:
        for i, spec in enumerate(self.closed_loop):
            if not (spec in ("pinv", "pinv:compiled") or spec.startswith("cascade:")):
                raise ConfigError(
                    f"compare.closed_loop[{i}]",
                    f"must be 'pinv', 'pinv:compiled' or 'cascade:<backend>', got {spec!r}",
                )


@dataclass
class Config:
    """A whole configuration file.

    ``plant``, ``scene`` and ``controller`` are tables checked by the dataclass of the plant,
    the scene and the controller that the run builds (they live beside their code), with the
    same rules: unknown keys and wrong types name the key. ``robot`` (which arm,
    :class:`stc.robots.config.RobotConfig`) replaces the scene's own robot; ``stack`` (a task
    stack, :mod:`stc.stack_config`) is read by the ``stack`` controller.
    """

    resolver: ResolverConfig = field(default_factory=ResolverConfig)
    equiv: EquivConfig = field(default_factory=EquivConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    compare: CompareConfig = field(default_factory=CompareConfig)
    plant: dict = field(default_factory=dict)
    safety: dict = field(default_factory=dict)
    scene: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    robot: dict = field(default_factory=dict)
    stack: dict = field(default_factory=dict)

    def validate(self) -> Config:
        for f in dataclasses.fields(self):
            section = getattr(self, f.name)
            if hasattr(section, "validate"):
                section.validate()
        if self.robot:
            from stc.robots.config import RobotConfig

            build_dataclass(RobotConfig, self.robot, "robot")
        return self


def resolver_from_spec(spec: str, rtol: float) -> ResolverConfig:
    """``"pinv"`` / ``"cascade:<backend>[:native]"`` -> a validated ResolverConfig."""
    if spec in ("pinv", "pinv:compiled"):
        cfg = ResolverConfig(method="pinv", rtol=rtol, compiled_tick=spec == "pinv:compiled")
    else:
        backend = spec.removeprefix("cascade:")
        native = backend.endswith(":native")
        cfg = ResolverConfig(
            method="cascade", backend=backend.removesuffix(":native"), rtol=rtol, qp_native=native
        )
    cfg.validate()
    return cfg


def _check_range(key, value, lo, hi, hi_open=False) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # a dataclass built in
        raise ConfigTypeError(key, f"must be a number, got {_kind(value)}")  # Python, unchecked
    if not math.isfinite(value) or value < lo or value > hi or (hi_open and value >= hi):
        bracket = ")" if hi_open else "]"
        raise ConfigError(key, f"must be in [{lo}, {hi}{bracket}, got {plain(value)}")


def check_seed(key: str, value) -> int:
    """A seed numpy accepts: an integer in :data:`SEED_RANGE` (``default_rng(-1)`` raises a
    bare ValueError deep inside a run otherwise)."""
    seed = int_option(key, value, SEED_RANGE[0])
    if seed > SEED_RANGE[1]:
        raise ConfigError(key, f"must be <= 2**63 - 1, got {seed}")
    return seed


def _coerce(key: str, value, typ):
    """Check ``value`` against the annotation ``typ``; ints are accepted where floats are."""
    origin = typing.get_origin(typ)
    if dataclasses.is_dataclass(typ):
        if not isinstance(value, dict):
            raise ConfigTypeError(key, f"must be a table, got {_kind(value)}")
        return build_dataclass(typ, value, key)
    if origin in (list, tuple):
        (item,) = typing.get_args(typ)[:1]
        if not isinstance(value, list):
            raise ConfigTypeError(key, f"must be an array, got {_kind(value)}")
        return [_coerce(f"{key}[{i}]", v, item) for i, v in enumerate(value)]
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(typ):
            try:
                return _coerce(key, value, option)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(key, f"value {value!r} fits none of {typing.get_args(typ)}")
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigTypeError(key, f"must be a number, got {_kind(value)}")
        if not math.isfinite(value):
            raise ConfigError(key, f"must be finite, got {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigTypeError(key, f"must be an integer, got {_kind(value)}")
        if key.rsplit(".", 1)[-1] == "seed":  # every table's seed (plant, scene, ...)
            check_seed(key, value)
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigTypeError(key, f"must be true or false, got {_kind(value)}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise ConfigTypeError(key, f"must be a string, got {_kind(value)}")
        return value
    if typ is dict:
        if not isinstance(value, dict):
            raise ConfigTypeError(key, f"must be a table, got {_kind(value)}")
        return dict(value)
    if typ is type(None):
        if value is not None:
            raise ConfigError(key, f"must be empty, got {value!r}")
        return None
    raise ConfigError(key, f"unsupported type {typ!r}")  # a bug in the schema, not the file


def _kind(value) -> str:
    return f"{type(value).__name__} {plain(value)}"


def build_dataclass(cls, data: dict, prefix: str = ""):
    """``cls(**data)`` with every key and type checked; errors name ``prefix.key``."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else key
            raise ConfigError(where, f"unknown key; valid keys here: {sorted(names)}")
    kwargs = {k: _coerce(f"{prefix}.{k}" if prefix else k, v, hints[k]) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError as exc:  # a dataclass's own check names its key from where it stands
        full = qualify(prefix, exc.key)
        if full == exc.key:
            raise
        raise type(exc)(full, exc.detail) from exc


def qualify(prefix: str, key: str) -> str:
    """The full dotted name of ``key`` checked inside the table ``prefix``: ``("controller.gains",
    "gains.law") -> "controller.gains.law"``, ``("controller", "Kc") -> "controller.Kc"``; a key
    already under ``prefix`` is kept."""
    if not prefix or key == prefix or key.startswith(prefix + "."):
        return key
    if key.split(".")[0] in {f.name for f in dataclasses.fields(Config)}:
        return key  # already named from the top of the file
    parts = prefix.split(".")
    for i in range(1, len(parts)):
        tail = ".".join(parts[i:])
        if key == tail or key.startswith(tail + "."):
            return ".".join([*parts[:i], key])
    return f"{prefix}.{key}"


def parse_override(text: str) -> tuple[list[str], object]:
    """``"a.b=1e-3"`` -> ``(["a", "b"], 0.001)``; the value is a TOML literal or a bare string."""
    if "=" not in text:
        raise ConfigError(text, "an override must look like key=value")
    key, raw = text.split("=", 1)
    path = [p for p in key.strip().split(".") if p]
    if not path:
        raise ConfigError(text, "an override needs a key before '='")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # bare words such as gains.law=m5
    return path, value


def load_config(source: str | Path | dict | None = None, overrides=()) -> Config:
    """Read a TOML file (or a dict), apply ``key=value`` overrides, validate, return a Config."""
    if source is None:
        data: dict = {}
    elif isinstance(source, dict):
        data = copy.deepcopy(source)  # the overrides below must not write into the caller's
    else:
        path = Path(source)
        if not path.is_file():
            raise ConfigError("CONFIG", f"no such file {str(path)!r}")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))  # TOML is UTF-8 by definition
        except UnicodeDecodeError as exc:
            raise ConfigError(
                str(path),
                f"not UTF-8 text: byte {exc.object[exc.start]:#04x} at offset {exc.start}",
            ) from exc
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(str(path), f"not valid TOML: {exc}") from exc
    for text in overrides:
        path_keys, value = parse_override(text)
        full = ".".join(path_keys)
        node: typing.Any = data
        for k in path_keys[:-1]:
            node = _child(node, k, full)
        last, index = _indexed(path_keys[-1])
        if index is not None:
            _array(node, last, index, full)[index] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise ConfigError(full, f"{last!r} is inside an array, not a table")
    return build_dataclass(Config, data).validate()


def _indexed(key: str) -> tuple[str, int | None]:
    """``"level[2]"`` -> ``("level", 2)``; ``"rtol"`` -> ``("rtol", None)``."""
    name, sep, rest = key.partition("[")
    if not sep or not rest.endswith("]") or not rest[:-1].isdigit():
        return key, None
    return name, int(rest[:-1])


def _array(node, name: str, index: int, full: str) -> list:
    """The array ``name`` of the table ``node``, which must have an entry ``index``."""
    array = node.get(name) if isinstance(node, dict) else None
    if not isinstance(array, list) or index >= len(array):
        size = len(array) if isinstance(array, list) else 0
        raise ConfigError(full, f"{name}[{index}]: the array {name!r} has {size} entries")
    return array


def _child(node, key: str, full: str):
    """The table (or array entry, ``name[i]``) ``key`` under ``node``, made if absent."""
    name, index = _indexed(key)
    if not isinstance(node, dict):
        raise ConfigError(full, f"{name!r} is inside an array, not a table")
    if index is not None:
        return _array(node, name, index, full)[index]
    child = node.setdefault(name, {})
    if not isinstance(child, dict | list):
        raise ConfigError(full, f"{name!r} is not a table")
    return child
