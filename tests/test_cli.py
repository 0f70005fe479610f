"""The `stc` command: JSON written under --out with the documented keys, exit codes."""

import json

import pytest

from stc.app.cli import main


def test_backends_json(tmp_path, capsys):
    assert main(["backends", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "backends.json").read_text())
    assert set(data) >= {"available", "missing"}
    assert "daqp" in data["available"]
    assert "casadi:highs" not in data["available"]  # experimental, listed apart
    assert "daqp" in capsys.readouterr().out


def test_equiv_json_and_exit_status(tmp_path):
    args = ["equiv", "--draws", "6", "--seed", "1", "--backend", "daqp", "--backend", "osqp"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "equiv.json").read_text())
    assert data["tolerance"] == 1e-9
    entry = data["backends"]["cascade:daqp"]
    assert set(entry) >= {"draws", "failures", "max_rel", "median_rel"}
    assert entry["draws"] == 6 and entry["failures"] == 0 and entry["max_rel"] <= 1e-9
    # a tolerance no floating-point answer can meet must make the check fail
    assert main([*args, "--tolerance", "0", "--out", str(tmp_path / "strict")]) == 1


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    code = main(["equiv", "--draws", "2", "--set", "resolver.rtol=3", "--out", str(tmp_path)])
    assert code == 2
    assert "resolver.rtol" in capsys.readouterr().err
    code = main(["equiv", "--draws", "2", "--backend", "nope", "--out", str(tmp_path)])
    assert code == 2
    assert "available here" in capsys.readouterr().err


def test_unwritable_out_is_refused_before_work(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["backends", "--out", str(blocker / "sub")]) == 2
    assert "not writable" in capsys.readouterr().err


@pytest.mark.parametrize("form", ["frozen", "both"])
def test_equiv_forms(tmp_path, form):
    out = tmp_path / form
    assert (
        main(["equiv", "--draws", "3", "--backend", "quadprog", "--form", form, "--out", str(out)])
        == 0
    )
    keys = set(json.loads((out / "equiv.json").read_text())["backends"])
    assert ("cascade:quadprog:frozen" in keys) and (
        ("cascade:quadprog" in keys) == (form == "both")
    )
