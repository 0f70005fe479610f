"""`stc design`: 000 section 6 reproduces the paper's own gains from its Ts; warnings fire."""

import pytest

from stc.app.cli import main
from stc.design import check_000, check_002, design_000, fastest_pole
from stc.errors import ConfigError


def test_000_rules_reproduce_the_papers_values_from_its_Ts():
    d = design_000(0.02, 73.0, 30.0)
    assert d.bandwidths["f_SM"] == pytest.approx(25.0)
    assert not d.warnings
    paper = {"Kc": 0.15, "K_Tp": 3.0, "K_Tv": 5.0, "K3p": 1.0, "K3v": 3.0}  # 000 section 8.1
    assert d.values["Kc"][0] == pytest.approx(0.16)  # the paper rounds down to 0.15
    for k in ("K_Tp", "K_Tv", "K3p", "K3v"):
        assert d.values[k] == pytest.approx(paper[k], rel=0.2), k  # rounded up by the paper
    # the designed poles sit exactly on the guidelines
    assert fastest_pole(d.values["K_Tv"], d.values["K_Tp"]) == pytest.approx(25.0 / 6.0)
    assert fastest_pole(d.values["K3v"], d.values["K3p"]) == pytest.approx(25.0 / 10.0)
    assert check_000({**paper, "Kc": [0.15] * 3}, 0.02) == []


def test_a_period_too_short_for_the_robot_or_filter_warns():
    d = design_000(0.01, 73.0, 30.0)  # f_SM = 50 Hz > 30 Hz robot bandwidth
    assert any("robot controller" in w for w in d.warnings)
    assert any("sensor filter" in w for w in design_000(0.005, 73.0, 300.0).warnings)
    assert check_000({"Kc": [0.01] * 3, "K_Tp": 3.0, "K_Tv": 5.0, "K3p": 1.0, "K3v": 3.0}, 0.02)
    with pytest.raises(ConfigError, match="Ts"):
        design_000(0.0)


def test_002_values_are_well_below_its_smc_frequency():
    d = check_002(0.01, 2.5, 1.6, 1.5, 1.8, 10.0, 70.0, 2.0, 4.2)
    assert not d.warnings and d.bandwidths["level3_manual"] == pytest.approx(7.0)


def test_cli_prints_a_toml_fragment(capsys, tmp_path):
    assert main(["design", "--Ts", "0.02", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "[controller]" in out and "K_Tp = 2.533" in out
    assert (tmp_path / "design.json").exists()
