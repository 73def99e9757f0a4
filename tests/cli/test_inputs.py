"""Odd values on the command line: huge seeds, counts and sizes, e-notation, design files of
any shape; each refused one is one error line that speaks flags (issue 8; issue 27, classes 4
and 7: each case was a traceback or a misleading message before; the comment says which).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from tests.helpers import expect_error, write

RANK = ("--orders", "2", "--samples", "20", "--no-progress")


@pytest.mark.parametrize(("text", "expected"), [
    ('"a design"', "is not a design result (a JSON object, got a str)"),
    ('[["a", "b"]]', "is not a design result (a JSON object, got a list)"),
    ('{"jacobian": "abc"}', "the jacobian must be a list of 6 rows of numbers, got str"),
    ('{"jacobian": {"a": 1}}', "the jacobian must be a list of 6 rows of numbers, got dict"),
    ('{"jacobian": [[1, 2], [3]]}', "the jacobian's rows have different lengths (2, 1)"),
    ('{"jacobian": [["a", "b"]]}', "the jacobian holds 'a', which is not a number"),
    ('{"jacobian": [[[[1]]]]}', "the jacobian holds [[1]], which is not a number"),
    ('{"m": "6", "jacobian": []}', "the design's 'm' must be the integer 6, got '6' (str)"),
    ("[" * 100_000 + "]" * 100_000, "it is nested too deeply to be a design result"),
])
def test_design_json_files_of_any_shape(run_cli, tmp_path, text, expected):
    # Before: ValueError / TypeError / RecursionError tracebacks; "m": "6" said
    # "needs m = 6, got m = 6".
    path = tmp_path / "design.json"
    path.write_text(text)
    assert expected in expect_error(run_cli, "rank", str(path), *RANK)


def test_rank_seed_and_tip_length(run_cli):
    # Before: --seed -1 was a numpy ValueError traceback, --tip-length 1e308 a LinAlgError
    assert expect_error(run_cli, "rank", "eq11-jacobian", *RANK, "--seed", "-1") == \
        "error: --seed must be a whole number >= 0, got -1"
    assert "--tip-length must be within +-1e+06" in expect_error(
        run_cli, "rank", "eq11-jacobian", *RANK, "--tip-length", "1e308")


@pytest.mark.slow
def test_search_robust_radius_at_the_edge_of_the_float_range(run_cli):
    # Before: OverflowError: high - low range exceeds valid bounds
    assert "--robust-radius must be at most 1e+06" in expect_error(
        run_cli, "search", "panda", "--robust-radius", "1e308", "--starts", "2")


@pytest.mark.parametrize(("n", "expected"), [
    ("1e300", "n and m must be at most 2^53 = 9,007,199,254,740,992"),
    ("9" * 4300, "has more than 4,000 digits"),
])
def test_theory_of_astronomical_joint_counts(run_cli, n, expected):
    # Before: OverflowError tracebacks (1e300 --json, and the 4,300-digit N)
    line = expect_error(run_cli, "theory", n, "--json")
    assert expected in line and len(line) < 300  # the 4,300 digits are not echoed


@pytest.mark.parametrize("argv, line", [
    (("theory", "7", "--task-dim", "1e400"), "error: N = 7 joints are not redundant for a task "
     "of dimension about 10^400; give N >= about 10^400"),
    (("view", "planar4r", "--no-open", "--worst", "1e400"),
     "error: --worst must be a number of failures in 1..4, got about 10^400"),
])
def test_huge_counts_are_named_by_their_magnitude(run_cli, tmp_path, argv, line):
    """Stop 40's audit: these echoed the 401 digits of 1e400 (twice for theory)."""
    extra = ("--html", str(tmp_path / "v.html")) if argv[0] == "view" else ()
    assert expect_error(run_cli, *argv, *extra) == line
    assert not (tmp_path / "v.html").exists()


def test_counts_in_e_notation_are_exact(run_cli):
    # Before: 1e30 was parsed through a float: 1000000000000000019884624838656
    from fault_tolerance.cli.common import count

    assert count("1e30") == 10**30 and count("2.5e3") == 2500 and count("1_000") == 1000
    code, out, err = run_cli("theory", "1e15", "--json")
    assert code == 0 and json.loads(out)["n"] == 10**15


def test_failure_probability_files_that_are_binary_or_name_a_joint_twice(run_cli, tmp_path):
    # Before: UnicodeDecodeError traceback; a joint named twice took the last value silently.
    binary = tmp_path / "p.bin"
    binary.write_bytes(bytes(range(256)) * 8)
    line = expect_error(run_cli, "analyze", "panda", "--failure-probability", str(binary))
    assert "is not UTF-8 text (byte 128 is 0x80: binary data or another encoding)" in line
    twice = tmp_path / "p.csv"
    twice.write_text("panda_joint1,0.1\npanda_joint1,0.2\n")
    assert "joint 'panda_joint1' is named twice (0.1 and 0.2)" in expect_error(
        run_cli, "map", "panda", "--failure-probability", str(twice), "--no-progress")


def test_failure_probability_files_with_a_header_or_a_byte_order_mark(run_cli, tmp_path):
    """Stop 40's audit: a header line ``joint,p`` was read as a joint called 'joint' (every
    such file failed with "unknown joint 'joint'", whatever was wrong in it), a spreadsheet's
    byte-order mark made the first joint '\\ufeffjoint1', and a directory was "neither an
    existing file nor comma-separated numbers"."""
    argv = ("analyze", "planar3r", "--task", "planar-position", "--json")
    for name, text in [("header.csv", "joint,p\njoint1,0.1\njoint2,0.2\njoint3,0.3\n"),
                       ("bom.csv", "\ufeffjoint1,0.1\njoint2,0.2\njoint3,0.3\n"),
                       ("bom-header.csv", "\ufeffJoint,Probability\r\njoint1,0.1\r\n"
                        "joint2,0.2\r\njoint3,0.3\r\n"),
                       ("numbers.csv", "p\n0.1\n0.2\n0.3\n")]:
        code, out, err = run_cli(*argv, "--failure-probability", write(tmp_path, name, text))
        assert code == 0, err
        assert json.loads(out)["probabilities"]["p"] == [0.1, 0.2, 0.3], name
    only = write(tmp_path, "only.csv", "joint,p\n")
    assert expect_error(run_cli, *argv, "--failure-probability", only) == (
        f"error: --failure-probability file {only} has no values; give one number per "
        "joint, or 'joint,p' lines")
    high = write(tmp_path, "high.csv", "joint,p\njoint1,1.5\njoint2,0.1\njoint3,0.1\n")
    expect_error(run_cli, *argv, "--failure-probability", high,
                 match="failure probabilities must be in [0, 1]; got 1.5 for joint1")
    typo = write(tmp_path, "typo.csv", "joint,p\njoint1,0.1\nelbow,0.1\njoint3,0.1\n")
    expect_error(run_cli, *argv, "--failure-probability", typo,
                 match="unknown joint 'elbow'; valid joints: joint1, joint2, joint3")
    assert expect_error(run_cli, *argv, "--failure-probability", str(tmp_path)) == (
        f"error: --failure-probability {str(tmp_path)!r} is a directory; give a file of "
        "numbers or 'joint,p' lines, or comma-separated numbers")


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["free", "both"])
def test_inertias_that_break_the_eigen_solver(run_cli, tmp_path, mode):
    # Before: LinAlgError: Eigenvalues did not converge (huge masses in a DH table)
    rows = ["alpha,a,theta,d,mass,com_x,com_y,com_z,inertia_xx,inertia_yy,inertia_zz"]
    rows += [f"{1.5708 if k % 2 else -1.5708},0.1,0,0.2,1e300,0,0,0,1e300,1e300,1e300"
             for k in range(7)]
    path = tmp_path / "heavy.csv"
    path.write_text("\n".join(rows) + "\n")
    line = expect_error(run_cli, "analyze", str(path), "--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
                     "--failure-mode", mode)
    assert "the joint-space inertia matrix of the analyzed joints is not finite" in line


def test_huge_but_finite_inertias_are_scaled_not_refused(load_robot):
    # the positive-definiteness test divides by the largest entry: 1e200 kg m^2 is fine
    panda = load_robot("panda")
    M = panda.mass_matrix(panda.q0)
    J = panda.jacobian(panda.q0)
    rho = ft.free_swinging_rho(J, M * 1e200, 1)
    assert np.allclose(rho, ft.free_swinging_rho(J, M, 1), rtol=1e-9)


def test_negative_values_in_e_notation_for_every_option(run_cli):
    # Before: "--tip-length: expected one argument"
    code, out, err = run_cli("rank", "eq11-jacobian", *RANK, "--tip-length", "-1e3", "--json")
    assert code == 0, err
    assert json.loads(out)["top"]
    assert "--tip-length must be" in expect_error(run_cli, "rank", "eq11-jacobian", *RANK,
                                               "--tip-length", "-2E7")
    assert expect_error(run_cli, "map", "table2-7r", "--seed", "-1e0", "--no-progress") == \
        "error: --seed must be >= 0, got -1"  # a count as every count option reads one


def test_orders_in_e_notation_like_samples(run_cli):
    # Before: "--orders must be 'all' or a number >= 1, got '1e3'"
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "5e0", "--samples", "2e1",
                             "--no-progress", "--json")
    assert code == 0, err
    assert json.loads(out)["candidates"] == 5


def test_a_file_name_starting_with_a_dash_gets_a_hint(run_cli, tmp_path, monkeypatch):
    # Before: "the following arguments are required: SOURCE"
    monkeypatch.chdir(tmp_path)
    line = expect_error(run_cli, "analyze", "-arm.csv")
    assert "'-arm.csv' starts with '-' and is read as an option" in line
    assert "./-arm.csv" in line and "'fault-tolerance analyze -- -arm.csv'" in line


@pytest.mark.parametrize("argv", [
    ("smm", "planar3r", "--task", "planar-position", "--target", "-0.5,0.3", "--seeds", "abc"),
    ("path", "planar3r", "--task", "planar-position", "--line", "-1.2,0.55", "1.75,0.55",
     "--objective", "foo"),
    ("ftw", "planar3r", "--task", "planar-position", "--artificial=-0.6:0.6,-:-,-1e-1:1",
     "--resolution", "x"),
])
def test_negative_number_lists_get_no_file_name_hint(run_cli, argv):
    # stop 37's audit: every usage error on a line with '-0.5,0.3' also said "give the file
    # as ./-0.5,0.3", a value that was parsed fine and is no file
    line = expect_error(run_cli, *argv)
    assert "starts with '-'" not in line, line


def test_library_messages_keep_python_names():
    with pytest.raises(InputError, match="seed must be a whole number >= 0") as e:
        ft.rank("eq11-jacobian", orders=2, samples=20, seed=-1)
    assert "--" not in str(e.value)


# ------------------------------------------------------------------ sizes and seeds
@pytest.mark.slow
@pytest.mark.parametrize("seed", ["0", str(2**32 + 5), "123456789012345678901234567890"])
def test_huge_seeds_work(run_cli, seed):
    code, out, err = run_cli("search", "table4-8r", "--seed", seed, "--starts", "2",
                             "--explore", "2", "--quiet", "--json")
    assert code == 0, err
    assert json.loads(out)["seed"] == int(seed)


@pytest.mark.parametrize("command", [["search", "table2-7r"], ["design", "--n", "7"]])
def test_negative_seed(run_cli, command):
    expect_error(run_cli, *command, "--seed", "-1", match="--seed must be a whole number >= 0")


@pytest.mark.slow
@pytest.mark.parametrize("starts", ["1e9", "1e20"])
def test_astronomical_starts_are_drawn_lazily(run_cli, starts):
    code, out, err = run_cli("search", "table2-7r", "--starts", starts, "--time-limit", "0.5",
                             "--quiet", "--json", "--failures", "1")
    assert code == 0, err
    d = json.loads(out)
    assert d["requested_starts"] == int(float(starts)) and d["timed_out"]
    assert 1 <= d["starts"] < 10_000


def test_huge_subset_count_is_refused_with_a_way_out(run_cli, tmp_path):
    J = np.random.default_rng(0).standard_normal((6, 40))
    path = tmp_path / "j640.csv"
    np.savetxt(path, J, delimiter=",")
    line = expect_error(run_cli, "analyze", str(path), "--failures", "6", "--json",
                        match="4,598,478 failure subsets")
    assert "C(40, 6) = 3,838,380" in line and "use --failures <= 5" in line
    with pytest.raises(ft.ProblemTooLarge, match="use max_failures <= 5") as e:
        ft.analyze(J, max_failures=6)
    assert e.value.count == sum(int(ft.subsets(40, f).shape[0]) for f in range(1, 6)) + 3838380


def test_huge_jacobian_width_is_refused_before_the_svd():
    J = np.zeros((6, 1_200_000))
    with pytest.raises(ft.ProblemTooLarge, match=r"\(1200000, 1199994\) null-space matrix"):
        ft.analyze(J)
    with pytest.raises(ft.ProblemTooLarge):
        ft.worst_case_batch(J[None], 1)


def test_a_joint_count_past_a_float_is_refused_in_one_short_line(run_cli):
    """Stop 40's audit: design --n 1e400 ended in OverflowError (the GiB of the null space)."""
    assert expect_error(run_cli, "design", "--n", "1e400") == (
        "error: a (6, about 10^400) Jacobian has an (about 10^400, about 10^399) null-space "
        "matrix (about 10^791 GiB); at most 50,000,000 entries are supported: analyze fewer "
        "joints")
