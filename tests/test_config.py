"""Typed TOML config: unknown keys, wrong types and bad values are errors naming the key."""

import pytest

from stc.config import load_config, parse_override
from stc.errors import ConfigError


def write(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def test_defaults_and_a_cascade_config(tmp_path):
    cfg = load_config(None)
    assert cfg.resolver.method == "pinv" and cfg.resolver.rtol == 1e-2
    p = write(tmp_path, '[resolver]\nmethod = "cascade"\nbackend = "daqp"\nrtol = 1e-3\n')
    cfg = load_config(p)
    assert cfg.resolver.resolver_options() == {
        "backend": "daqp",
        "rtol": 1e-3,
        "form": "reduced",
        "qp_native": False,
    }


@pytest.mark.parametrize(
    "text, key, message",
    [
        ("[resolver]\nrtoll = 1e-3\n", "resolver.rtoll", "unknown key"),
        ("[resolvr]\n", "resolvr", "unknown key"),
        ('[resolver]\nrtol = "small"\n', "resolver.rtol", "must be a number"),
        ("[resolver]\nrtol = 2.0\n", "resolver.rtol", r"must be in \[0, 1\)"),
        ("[resolver]\nrtol = -1e-3\n", "resolver.rtol", "must be in"),
        ("[resolver]\nqp_native = 1\n", "resolver.qp_native", "true or false"),
        ('[resolver]\nmethod = "lsq"\n', "resolver.method", "'pinv' or 'cascade'"),
        ('[resolver]\nmethod = "cascade"\n', "resolver.backend", "needs a backend"),
        ("[equiv]\ndraws = 0\n", "equiv.draws", ">= 1"),
        ("[equiv]\ndraws = 1.5\n", "equiv.draws", "integer"),
        ("[resolver]\nrtol = nan\n", "resolver.rtol", "finite"),
    ],
)
def test_bad_config_names_the_key(tmp_path, text, key, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_config(write(tmp_path, text))
    assert info.value.key == key


def test_overrides_go_through_the_same_checks(tmp_path):
    cfg = load_config(
        None, ["resolver.rtol=1e-4", "resolver.method=cascade", "resolver.backend=osqp"]
    )
    assert cfg.resolver.rtol == 1e-4 and cfg.resolver.backend == "osqp"
    with pytest.raises(ConfigError, match="resolver.rtol"):
        load_config(None, ["resolver.rtol=abc"])
    with pytest.raises(ConfigError, match="key=value"):
        parse_override("resolver.rtol")


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, "[resolver\n"))


def test_an_error_inside_a_nested_table_names_the_full_key():
    from stc.config import build_dataclass, qualify
    from stc.controllers import controller_classes

    assert qualify("controller.gains", "gains.law") == "controller.gains.law"
    assert qualify("controller", "Kc") == "controller.Kc"
    assert qualify("plant", "plant.Ts") == "plant.Ts"
    assert qualify("plant", "scenario.duration_s") == "scenario.duration_s"
    _, params = controller_classes("surface_treatment")
    with pytest.raises(ConfigError) as exc:
        build_dataclass(params, {"gains": {"law": "nosuch"}}, "controller")
    assert exc.value.key == "controller.gains.law" and "'nosuch'" in str(exc.value)
