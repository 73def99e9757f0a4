"""``fault-tolerance theory``: the JSON document, the text, the plot and bad input."""

from __future__ import annotations

import json
from math import comb

import numpy as np
import pytest

import fault_tolerance as ft


def _cli(run_cli, *argv):
    """``fault-tolerance theory ARGV`` (numbers and paths as they are typed)."""
    return run_cli("theory", *map(str, argv))


def test_cli_theory_json(run_cli):
    code, out, err = _cli(run_cli, 16, "--failures", 3, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["schema"] == "fault-tolerance/theory/1" and d["version"] == ft.__version__
    assert (d["n"], d["m"], d["r"], d["max_failures"]) == (16, 6, 10, 3)
    assert d["free_parameters_paper"] == 4 and d["free_parameters_effective"] == -3
    levels = d["failures"]
    assert [lv["f"] for lv in levels] == [1, 2, 3]
    assert [lv["verdict"] for lv in levels] == ["possible", "impossible", "impossible"]
    assert levels[1]["bound"] == pytest.approx(np.sqrt(comb(10, 2) / comb(16, 2)))
    assert "Theorem 4" in levels[1]["reason"] and "Theorem 3" in levels[2]["reason"]
    assert levels[0]["worst"] == pytest.approx(levels[0]["bound"])
    assert levels[1]["speed_bound"] == pytest.approx(levels[1]["bound"] ** (1 / 6))


def test_cli_theory_text(run_cli):
    code, out, _ = _cli(run_cli, 6, "--task-dim", 3, "--failures", 2)
    assert code == 0
    assert "f = 2: bound (9) 0.447214, equal fault tolerance possible" in out
    assert "icosahedron" in out
    code, out, _ = _cli(run_cli, 6, "--task", "planar", "--failures", 2)
    assert "equal fault tolerance impossible" in out
    code, out, _ = _cli(run_cli, 8, "--failures", 2)
    assert "24 - 2r" in out and "17 - 2r" in out and "20 (the paper's count" in out
    assert "13 effective" in out and "Theorem 2" in out and "bound 89.09 %" in out
    assert "proven optimum 0.095671" in out and "(at the optimum 67.63 %)" in out
    code, out, _ = _cli(run_cli, 4, "--task", "planar-position", "--failures", 2)
    assert "proven optimum 0.353553" in out


@pytest.mark.parametrize(
    "argv, word",
    [((6,), "N >= 7"), ((7, "--failures", 0), "--failures"), ((7, "--task-dim", 0), "--task-dim"),
     ((8, "--task", "planar", "--task-dim", 6), "--task planar"), (("x",), "whole number"),
     ((7, "--failures", "1.5"), "whole number")],
)
def test_cli_theory_bad_input(run_cli, argv, word):
    code, out, err = _cli(run_cli, *argv)
    assert code == 2 and out == ""
    assert err.startswith("error:") and word in err and "Traceback" not in err


def test_cli_theory_plot(tmp_path, run_cli):
    out = tmp_path / "th.png"
    code, stdout, err = _cli(run_cli, 10, "--failures", 4, "--plot", out)
    assert code == 0 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "f = 4: bound (9) 0.069007" in stdout and f"wrote {out}" in err
    code, stdout, err = _cli(run_cli, 10, "--plot", tmp_path / "no" / "th.png")
    assert code == 2 and stdout == "" and err.startswith("error:")
    code, stdout, err = _cli(run_cli, 10, "--plot", tmp_path / "th.txt")
    assert code == 2 and not (tmp_path / "th.txt").exists()


def test_cli_theory_levels_follow_the_json_vocabulary(run_cli):
    code, out, _ = _cli(run_cli, 8, "--failures", 2, "--json")
    levels = json.loads(out)["failures"]
    for lv in levels:
        assert {"f", "worst", "worst_joints", "bound", "gap", "verdict"} <= set(lv)
    assert levels[1]["gap"] == pytest.approx(1 / np.sqrt(28) - 2 * np.sin(np.pi / 8) / 8)
    code, out, _ = _cli(run_cli, 9, "--failures", 2, "--json")
    assert json.loads(out)["failures"][1]["worst"] is None  # no proven optimum: null
    assert json.loads(out)["failures"][1]["gap"] is None


def test_cli_theory_refuses_more_failures_than_joints(run_cli):
    # K = N exits 0 (the levels past r are 0); K = N + 1 printed f = 9 of an 8-joint arm
    assert _cli(run_cli, 8, "--failures", 8, "--json")[0] == 0
    code, out, err = _cli(run_cli, 8, "--failures", 9)
    assert code == 2 and out == ""
    assert err == "error: --failures must be <= 8 (cannot fail 9 of 8 joints), got 9\n"


def test_theory_and_equal_fault_tolerance_refuse_more_failures_than_joints():
    with pytest.raises(ft.InputError, match=r"max_failures must be <= 8 \(cannot fail 9 of 8"):
        ft.theory(8, 6, 9)
    with pytest.raises(ft.InputError, match=r"f must be <= 7 \(cannot fail 8 of 7 joints") as e:
        ft.equal_fault_tolerance(7, 6, 8)
    assert e.value.parameter == "f"
    assert ft.equal_fault_tolerance(7, 6, 7)[0] is False  # K = n: every rho is 0
    with pytest.raises(ft.InputError, match="max_failures must be a whole number") as e:
        ft.theory(8, 6, "2")
    assert e.value.parameter == "max_failures"
