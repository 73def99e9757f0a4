"""Outputs a researcher could misread, found by stop 35's audit, and how they read now."""

from __future__ import annotations

import re

import pytest

from fault_tolerance.cli.map import _percent_interval


def test_a_percentage_shows_the_interval_it_lies_in() -> None:
    # 0.155 % in [0.085, 0.225] printed to one decimal read 0.2 % [0.1, 0.2]
    assert _percent_interval(0.00156, 0.00085, 0.00225) == "0.16 % [0.08, 0.22]"
    assert _percent_interval(0.0007, 0.00031, 0.00116) == "0.070 % [0.031, 0.116]"
    assert _percent_interval(0.42, 0.30, 0.55) == "42.0 % [30.0, 55.0]"
    assert _percent_interval(0.0, 0.0, 0.0) == "0.0 % [0.0, 0.0]"
    for text in (_percent_interval(0.00156, 0.00085, 0.00225),
                 _percent_interval(0.123456, 0.123, 0.1239)):
        v, lo, hi = (float(x) for x in re.findall(r"[\d.]+", text))
        assert lo < v < hi


def test_the_verdict_says_its_tolerance(run_cli) -> None:
    code, out, _ = run_cli("analyze", "table2-7r")
    assert code == 0
    assert ("verdict: equally fault tolerant to 1 failure (every ρ within 0.001 of the bound, "
            "the tolerance on eq. (13))") in out
    code, out, _ = run_cli("analyze", "table2-7r", "--tolerance", "1e-6")
    assert "equally fault tolerant" not in out and "worst 1-failure rho = 0.3775" in out


def test_a_zero_rho_has_a_zero_sigma_min(run_cli) -> None:
    code, out, _ = run_cli("analyze", "fig4-gsp8", "--failures", "2")
    line = next(ln for ln in out.splitlines() if ln.startswith("f = 2"))
    assert "worst ρ = 0.0000" in line and "σ_min 0.8898 → 0 (0.00 %)" in line


@pytest.mark.parametrize("argv,paper", [(("7",), "(the paper's count 9 - 2r = 7)"),
                                        (("4", "--task-dim", "1", "--failures", "3"), None)])
def test_theory_credits_the_paper_only_with_its_count(run_cli, argv, paper) -> None:
    code, out, _ = run_cli("theory", *argv)
    line = next(ln for ln in out.splitlines() if ln.startswith("free parameters"))
    assert (paper in line) if paper else ("paper's count" not in line.split("orthogonal")[1])


@pytest.mark.slow
def test_design_files_record_the_orthogonality_found(run_cli, tmp_path) -> None:
    path = tmp_path / "arm8.csv"
    code, _, _ = run_cli("design", "--n", "8", "--failures", "2", "--dh-out", str(path))
    assert code == 0
    head = path.read_text().splitlines()[0]
    assert "orthogonal (J J^T diagonal) = True (required: False)" in head


@pytest.mark.parametrize("argv,unit", [
    (("table2-7r",), "11.0164 m³ (the task's 3 linear rows in m/rad"),
    (("planar3r", "--task", "planar-position"), " m² (the task's 2 linear rows"),
    (("table2-7r", "--task", "orientation", "--failures", "1"), "(dimensionless: angular"),
    (("eq11-jacobian",), "w(J) = 11.0233, σ_min"),  # a constant Jacobian: the table's units
])
def test_manipulability_carries_its_unit(run_cli, argv, unit) -> None:
    code, out, err = run_cli("analyze", *argv)
    assert code == 0, err
    line = next(ln for ln in out.splitlines() if ln.startswith("manipulability"))
    assert unit in line
