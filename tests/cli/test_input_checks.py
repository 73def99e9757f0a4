"""Inputs an audit of the commands found unchecked (stop 35): each is one ``error:`` line.

Before: a --failures past 2^64 was a traceback, `compare` with a non-redundant robot a
ZeroDivisionError after the first robot's work, --q on a constant Jacobian was echoed in
the JSON and ignored, --tip-length nan named a temporary file, and `theory --task-dim 1`
counted a 4-dimensional gauge.
"""

from __future__ import annotations

import json

import pytest

import fault_tolerance as ft
from tests.helpers import expect_error


@pytest.mark.parametrize("value", ["99999999999999999999", "1e30", "1e3999"])
def test_huge_failure_counts_are_refused_with_a_short_number(run_cli, value: str) -> None:
    line = expect_error(run_cli, "analyze", "table2-7r", "--failures", value,
                        match="--failures must be <= 7")
    assert len(line) < 200  # the order of magnitude, not 4,000 digits
    with pytest.raises(ft.InputError, match="must be <= 7"):
        ft.analyze(ft.load("table2-7r").jacobian(), 2**70)


def test_compare_refuses_a_robot_that_is_not_redundant_before_any_work(run_cli) -> None:
    line = expect_error(run_cli, "compare", "panda", "planar4r", "--samples", "100",
                        "--no-progress", match="not redundant")
    assert "planar4r" in line and "4 joints" in line
    with pytest.raises(ft.NotRedundantError):
        ft.compare(["panda", "planar4r"], samples=100)


@pytest.mark.parametrize("source", ["eq11-jacobian", "table1-gsp7"])
def test_a_configuration_for_a_constant_jacobian_is_refused(run_cli, source: str) -> None:
    expect_error(run_cli, "analyze", source, "--q", "1,2,3,4,5,6,7",
                 match="constant Jacobian with no configuration")
    code, out, _ = run_cli("analyze", source, "--json")
    assert code == 0 and json.loads(out)["failures"][0]["worst"] > 0


@pytest.mark.parametrize("value", ["nan", "inf", "1e300"])
def test_design_names_a_tip_length_out_of_range(run_cli, value: str) -> None:
    expect_error(run_cli, "design", "--n", "7", "--tip-length", value,
                 match="--tip-length must be a finite length")


@pytest.mark.parametrize("m,gauge", [(1, 1), (4, 7), (5, 11), (2, 2), (3, 4), (6, 7)])
def test_theory_gauge_of_every_task_dimension(run_cli, m: int, gauge: int) -> None:
    code, out, _ = run_cli("theory", str(m + 2), "--task-dim", str(m), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["gauge"] == gauge
    assert doc["free_parameters_effective"] == doc["free_parameters"] - gauge
    named = {2: "planar-position", 3: "position", 6: "spatial"}
    assert doc["task"] == named.get(m, "unconstrained")


@pytest.mark.slow
def test_compare_honours_its_time_limit_and_max_work(run_cli) -> None:
    # both options were accepted and dropped: a 5 s limit ran 70 s and said nothing
    import time

    t = time.perf_counter()
    code, out, err = run_cli("compare", "panda", "table2-7r", "--samples", "2000", "--cell",
                             "0.4", "--time-limit", "3", "--no-progress", "--json")
    assert code == 0, err
    assert time.perf_counter() - t < 30
    doc = json.loads(out)
    assert doc["timed_out"] is True and doc["requested"] == ["panda", "table2-7r"]
    assert any(r["timed_out"] for r in doc["robots"])
    expect_error(run_cli, "compare", "panda", "table2-7r", "--samples", "2000", "--cell",
                 "0.05", "--max-work", "1", "--no-progress", match="--max-work")
