"""Faults 29-33: inputs that gave raw tracebacks or were silently accepted are typed errors that
name the key or field and the value (issue #14)."""

import numpy as np
import pytest

from solvers import make_resolver
from stc.app.cli import main
from stc.config import load_config
from stc.design import check_002, design_000
from stc.errors import ConfigError, ConfigTypeError, InputTypeError, InputValueError, ShapeError
from stc.hierarchy import Hierarchy, Level, Task


def test_29_non_utf8_config_names_the_file_and_byte(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"[resolver]\nrtol = 0.01 # caf\xe9\n")
    with pytest.raises(ConfigError, match=r"bad\.toml.*not UTF-8.*0xe9 at offset 28"):
        load_config(bad)
    out = str(tmp_path / "out")
    assert main(["run", str(bad), "--out", out]) == 2
    assert main(["equiv", "--config", str(bad), "--out", out]) == 2
    assert "not UTF-8" in capsys.readouterr().err


@pytest.mark.parametrize(
    "override, key",
    [
        ("scenario.seed=-1", "scenario.seed"),
        ("equiv.seed=-5", "equiv.seed"),
        ("plant.seed=-1", "plant.seed"),  # checked where the table is built (stc.app.experiment)
    ],
)
def test_29_negative_seed_names_the_key(override, key):
    from sim.plant import PlantConfig
    from stc.config import build_dataclass

    value = override.split("=")[1]
    with pytest.raises(ConfigError, match=rf"'{key}'.*>= 0, got {value}"):
        cfg = load_config(None, [override])
        build_dataclass(PlantConfig, cfg.plant, "plant")
    with pytest.raises(ConfigError, match=r"'scenario.seed'.*<= 2\*\*63 - 1"):
        load_config({"scenario": {"seed": 2**64}})


@pytest.mark.parametrize("value", ["1e-300", "0", "-0.02", "nan", "inf", "1e300"])
def test_29_degenerate_design_period_names_ts(value, capsys):
    assert main(["design", "--Ts", value]) == 2
    assert f"config key 'Ts': must be in [1e-09, 1000], got {float(value)!r}" in (
        capsys.readouterr().err
    )


def test_29_degenerate_design_bandwidths_name_the_argument():
    for kwargs, key in (
        ({"filter_hz": 0.0}, "filter_hz"),
        ({"robot_hz": float("nan")}, "robot_hz"),
    ):
        with pytest.raises(ConfigError, match=rf"'{key}'.*got (0.0|nan)"):
            design_000(0.02, **kwargs)
    with pytest.raises(ConfigTypeError, match=r"'Ts'.*must be a number, got str '0.02'"):
        design_000("0.02")
    with pytest.raises(ConfigError, match="'Ts'"):
        check_002(1e-300, 2.5, 1.6, 1.5, 1.8, 10.0, 70.0, 2.0, 4.2)


@pytest.mark.parametrize(
    "A, needle",
    [
        (np.eye(2) * (1 + 1j), "complex values are not accepted"),
        ([["1", "2"], ["3", "4"]], "expected real numbers, got dtype <U1 \\(first entry '1'\\)"),
        (
            np.array([[1.0, "2"], [3.0, 4.0]], dtype=object),
            "expected real numbers, got str '2' at index \\(0, 1\\)",
        ),
    ],
)
def test_30_complex_and_string_arrays_are_type_errors(A, needle):
    with pytest.raises(InputTypeError, match=rf"task 'force'\.A: {needle}"):
        Task(A, np.zeros(2), "force")
    assert isinstance(InputTypeError("x"), TypeError)


def test_30_config_strings_where_numbers_belong_are_type_errors():
    with pytest.raises(ConfigTypeError, match=r"'controller.Kc\[0\]'.*number, got str '0.1'"):
        from stc.config import build_dataclass
        from stc.papers.p000_polishing.controller import SurfaceTreatmentParams

        build_dataclass(SurfaceTreatmentParams, {"Kc": ["0.1", "0.1", "0.1"]}, "controller")
    with pytest.raises(ConfigTypeError, match=r"'resolver.rtol'.*got str '0.1'"):
        load_config(None, ['resolver.rtol="0.1"'])
    with pytest.raises(ConfigTypeError, match=r"'resolver.qp_native'.*got str 'no'"):
        load_config(None, ["resolver.qp_native=no"])
    from stc.config import ResolverConfig

    with pytest.raises(ConfigTypeError, match=r"'resolver.qp_native'.*got str 'no'"):
        ResolverConfig(method="cascade", backend="daqp", qp_native="no").validate()


@pytest.mark.parametrize(
    "method, options, key, shown",
    [
        ("cascade", {"backend": "daqp", "qp_native": "no"}, "qp_native", "str 'no'"),
        ("cascade", {"backend": "daqp-c", "qp_native": 1}, "qp_native", "int 1"),
        ("cascade", {"backend": "daqp", "accuracy": float("nan")}, "accuracy", "nan"),
        ("cascade", {"backend": "daqp", "accuracy": 0.0}, "accuracy", "0.0"),
        ("cascade", {"backend": "daqp", "accuracy": -1e-9}, "accuracy", "-1e-09"),
        ("cascade", {"backend": "daqp-c", "accuracy": float("inf")}, "accuracy", "inf"),
        ("cascade", {"backend": "daqp-c", "iter_limit": 2.5}, "iter_limit", "float 2.5"),
        ("cascade", {"backend": "daqp", "rtol": False}, "rtol", "bool False"),
        ("pinv", {"rtol": "0.1"}, "rtol", "str '0.1'"),
        ("pinv", {"damping": True}, "damping", "bool True"),
        ("pinv", {"rtol": np.float64(1.5)}, "rtol", "1.5"),  # plain, not np.float64(1.5)
    ],
)
def test_31_resolver_options_of_wrong_type_or_range(method, options, key, shown):
    with pytest.raises(ConfigError) as info:
        make_resolver(method, **options)
    text = str(info.value)
    assert f"'resolver.{key}'" in text and text.endswith(f"got {shown}"), text
    assert "np." not in text
    if "'" in shown or " " in shown:  # a type problem is also a TypeError
        assert isinstance(info.value, ConfigTypeError | TypeError)


def test_32_level_and_hierarchy_constructors_name_what_is_wrong():
    t2, t3 = Task(np.eye(2), np.ones(2), "two"), Task(np.eye(3), np.ones(3), "three")
    cases = [
        (lambda: Level(None), InputTypeError, "level None: expected a list of Task, got NoneType"),
        (lambda: Level(t2), InputTypeError, "expected a list of Task, got Task"),
        (lambda: Level([]), InputValueError, "needs at least one task"),
        (lambda: Level([t2, "x"]), InputTypeError, "task 1: expected Task, got str"),
        (lambda: Level([t2, t3]), ShapeError, r"task 'three'\.A.*\(\*, 2\), got \(3, 3\)"),
        (lambda: Hierarchy([None]), InputTypeError, "level 0: expected Level, got NoneType"),
        (lambda: Hierarchy(Level([t2])), InputTypeError, "expected a list of Level, got Level"),
        (lambda: Hierarchy([]), InputValueError, "needs at least one level"),
        (lambda: Hierarchy([Level([t2]), Level([t3])]), ShapeError, r"level 1.*\(\*, 2\)"),
        (lambda: Task(np.eye(2), [1, 1], "s", [0.5, 1]), InputValueError, r"0 or 1, got 0\.5$"),
    ]
    for build, error, needle in cases:
        with pytest.raises(error, match=needle):
            build()
