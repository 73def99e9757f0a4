"""``fault-tolerance design``: JSON contract, written tables confirmed by ``analyze``, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.helpers import expect_error

V957 = 2 * np.sin(np.pi / 8) / 8


def _json(run_cli, *argv):
    code, out, err = run_cli(*argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_help_has_examples(run_cli):
    code, out, err = run_cli("design", "--help")
    assert code == 0 and err == "" and "examples:" in out


def test_help_text(run_cli):
    code, out, _ = run_cli("design", "--help")
    assert code == 0 and "examples:" in out and "--n 8 --failures 2" in out


@pytest.mark.slow
def test_design_7_then_analyze(run_cli, tmp_path):
    dh = tmp_path / "arm7.csv"
    # one synthesis start already reaches cond 1.1198 (the same as 8 starts)
    d = _json(run_cli, "design", "--n", "7", "--synthesis-starts", "1", "--dh-out", str(dh),
              "--seed", "3")
    assert (d["n"], d["m"], d["r"]) == (7, 6, 1)
    # the closed-form null space has no seed of its own; the synthesis used --seed
    assert d["seed"] == 3 and d["method"] != "numerical"
    assert d["failures"][0]["worst"] == pytest.approx(1 / np.sqrt(7), abs=1e-12)
    assert d["failures"][0]["worst_ties"] == 7  # an optimal design equalizes every rho
    assert d["failures"][0]["bound"] == pytest.approx(1 / np.sqrt(7))
    assert np.array(d["null_space"]).shape == (7, 1)
    assert np.array(d["jacobian"]).shape == (6, 7)
    assert d["condition_number"] <= 1.191
    a = _json(run_cli, "analyze", str(dh))
    rho = [e["rho"] for e in a["failures"][0]["indices"]]
    assert np.allclose(rho, 1 / np.sqrt(7), atol=1e-9)


@pytest.mark.slow
def test_design_8_k2_dh_and_struts_confirmed(run_cli, tmp_path):
    dh, st = tmp_path / "arm8.csv", tmp_path / "gsp8.csv"
    d = _json(run_cli, "design", "--n", "8", "--failures", "2", "--orthogonal",
              "--dh-out", str(dh), "--struts-out", str(st))
    assert [lv["worst"] for lv in d["failures"]] == pytest.approx([0.5, V957], abs=1e-12)
    assert d["orthogonal"] and d["condition_number"] <= 1.060
    assert d["dh_check"] < 1e-9
    for path in (dh, st):
        a = _json(run_cli, "analyze", str(path), "--failures", "2")
        assert a["failures"][0]["worst"] == pytest.approx(0.5, abs=1e-9)
        assert a["failures"][1]["worst"] == pytest.approx(V957, abs=1e-9)
    assert "# base:" in dh.read_text()


def test_design_order_changes_geometry_not_rho(run_cli, tmp_path):
    a_path, b_path = tmp_path / "a.csv", tmp_path / "b.csv"
    run_cli("design", "--n", "8", "--failures", "2", "--synthesis-starts", "1",
            "--dh-out", str(a_path))
    code, _, err = run_cli("design", "--n", "8", "--failures", "2", "--order",
                           "1,3,5,7,2,4,6,8", "--synthesis-starts", "1", "--dh-out", str(b_path))
    assert code == 0, err
    assert a_path.read_text() != b_path.read_text()
    a = _json(run_cli, "analyze", str(a_path), "--failures", "2")
    b = _json(run_cli, "analyze", str(b_path), "--failures", "2")
    for fa, fb in zip(a["failures"], b["failures"]):
        assert fa["worst"] == pytest.approx(fb["worst"], abs=1e-9)


@pytest.mark.slow
def test_design_9_k3_reproducible(run_cli):
    one = _json(run_cli, "design", "--n", "9", "--failures", "3", "--seed", "3",
                "--starts", "4", "--synthesis-starts", "1")
    two = _json(run_cli, "design", "--n", "9", "--failures", "3", "--seed", "3",
                "--starts", "4", "--synthesis-starts", "1")
    assert one == two
    assert [lv["f"] for lv in one["failures"]] == [1, 2, 3]
    for lv in one["failures"]:
        assert lv["worst"] <= lv["bound"] + 1e-12
    assert one["failures"][1]["worst"] == pytest.approx(0.2409707, abs=1e-6)


@pytest.mark.slow
def test_human_output_and_plot(run_cli, tmp_path):
    png = tmp_path / "d.png"
    code, out, err = run_cli("design", "--n", "8", "--failures", "2", "--plot", str(png),
                             "--synthesis-starts", "1")
    assert code == 0, err
    assert "0.095671" in out and "bound" in out and "Theorem 2" in out
    assert png.stat().st_size > 1000


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--n", "6"], "at least 7 joints"),
        (["--n", "8", "--failures", "3"],
         "--failures must be <= 2 (r = 2 degrees of redundancy"),
        (["--n", "8", "--failures", "0"], ">= 1"),
        (["--n", "8", "--order", "1,2,3"], "--order"),
        (["--n", "7", "--task-dim", "3", "--dh-out", "x.csv"], "spatial"),
        (["--n", "13", "--orthogonal", "--method", "numerical", "--starts", "1",
          "--synthesis-starts", "1"], "dimension count"),
        (["--n", "x"], "whole number"),
        (["--joints", "7"], "--n 7"),
        # stop 40's audit: the 401 digits of the task dimension, three times
        (["--n", "7", "--task-dim", "1e400", "--dh-out", "x.csv"],
         "got --task-dim about 10^400"),
    ],
)
def test_errors_exit_2_one_line(run_cli, tmp_path, argv, words):
    out_file = tmp_path / "arm.csv"
    code, out, err = run_cli("design", *argv, "--dh-out", str(out_file)) if "--dh-out" not in \
        argv else run_cli("design", *argv)
    assert code == 2
    assert err.startswith("error:") and words in err
    assert len(err.strip().splitlines()) == 1
    assert not out_file.exists()


def test_a_huge_task_dimension_is_named_short(run_cli):
    assert expect_error(run_cli, "design", "--n", "7", "--task-dim", "1e400") == (
        "error: --n must be >= about 10^400: a redundant robot for a task of dimension about "
        "10^400 needs at least about 10^400 joints, got 7")


def test_missing_output_directory(run_cli, tmp_path):
    code, _, err = run_cli("design", "--n", "7", "--dh-out", str(tmp_path / "no" / "a.csv"))
    assert code == 2 and "does not exist" in err


def test_null_space_refuses_a_conflicting_task_dim(run_cli, tmp_path):
    # a 7 x 1 null space is a task of dimension 6: --task-dim 5 was silently overwritten
    ns = tmp_path / "ns7.csv"
    ns.write_text("0.3779644730092272\n" * 7)
    code, out, err = run_cli("design", "--null-space", str(ns), "--task-dim", "5")
    assert code == 2 and out == ""
    assert err.startswith("error: --task-dim 5 does not match --null-space")
    assert "task dimension n - r = 6); drop --task-dim" in err
    assert len(err.strip().splitlines()) == 1


def test_an_empty_null_space_name_is_refused(run_cli, tmp_path, monkeypatch):
    # stop 41: --null-space '' was read as "no --null-space", and --n 7 then designed one
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli("design", "--n", "7", "--null-space", "", "--json")
    assert code == 2 and out == "" and not list(tmp_path.iterdir())
    assert err == "error: --null-space '': expected the name of a CSV file, got ''\n"
