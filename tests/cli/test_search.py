"""``fault-tolerance search`` on the command line: output, options, bad input."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest


def test_json_output_is_one_object_with_the_contract_fields(run_cli):
    code, out, err = run_cli("search", "table2-7r", "--starts", "3", "--seed", "1", "--json")
    assert code == 0
    d = json.loads(out)
    for key in ("robot", "joints", "q", "failures", "evaluations", "starts", "seconds", "seed"):
        assert key in d
    assert d["robot"] == "table2-7r" and d["seed"] == 1 and d["starts"] == 3
    assert d["failures"][0]["f"] == 1
    assert d["failures"][0]["worst"] > 0.3
    assert len(d["q"]) == 7 and len(d["joints"]) == 7
    assert d["failures"][0]["bound"] == pytest.approx(1 / np.sqrt(7))


@pytest.mark.slow
def test_human_output_and_plot(run_cli, tmp_path):
    png = tmp_path / "search.png"
    code, out, err = run_cli("search", "table4-8r", "--failures", "2", "--starts", "4",
                             "--explore", "20", "--plot", str(png), "--quiet")
    assert code == 0
    assert "worst case per number of failures" in out
    assert "verdict" in out and "bound" in out
    assert "half circle" in out  # r = 2: the eq. (23) comparison
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_progress_bar_on_stderr(run_cli):
    code, out, err = run_cli("search", "table2-7r", "--starts", "2", "--json")
    assert code == 0
    assert "starts" in err and "best" in err
    json.loads(out)  # stdout stays one JSON object


@pytest.mark.slow
def test_pose_with_negative_first_value(run_cli):
    import pinocchio as pin

    import fault_tolerance as ft

    mech = ft.load("panda", geometry=False)
    T = mech.tip_pose(np.array([2.5, -0.3, 0.1, -2.0, 0.2, 1.9, 0.5]))
    assert T.translation[0] < 0  # the pose string starts with a minus sign
    values = np.concatenate([T.translation, pin.rpy.matrixToRpy(T.rotation)])
    text = " ".join(f"{v:.12f}" for v in values)
    code, out, err = run_cli("search", "panda", "--pose", text, "--starts", "3", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["pose_error"] <= 1e-6
    assert d["pose"] == pytest.approx(values.tolist())
    np.testing.assert_allclose(mech.tip_pose(np.array(d["q"])).translation, T.translation,
                               atol=1e-6)


def test_position_task_pose_of_six_numbers_is_refused_as_smm_refuses_the_target(run_cli):
    """Audit 39 U item 1: the roll, pitch and yaw were dropped (orientation error 0)."""
    six = "0.4,0.1,0.5,3.1416,0,0"
    code, out, err = run_cli("search", "panda", "--task", "position", "--pose", six,
                             "--starts", "1", "--json")
    assert (code, out) == (2, "")
    assert err.strip() == "error: a position --pose takes 3 numbers: x,y,z (m); got 6 numbers"
    code, _, smm = run_cli("smm", "panda", "--task", "position", "--target", six,
                           "--seeds", "4", "--json")
    assert code == 2 and smm.strip() == err.strip().replace("--pose", "--target")


@pytest.mark.slow
def test_pose_as_a_quaternion_like_smm_target(run_cli):
    """The 7-number form of smm --target (x,y,z,qx,qy,qz,qw) holds the pose; the JSON pose
    is its x, y, z, roll, pitch, yaw."""
    import pinocchio as pin

    import fault_tolerance as ft

    mech = ft.load("panda", geometry=False)
    T = mech.tip_pose(np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.6]))
    quaternion = np.r_[T.translation, pin.Quaternion(T.rotation).coeffs()]
    code, out, err = run_cli("search", "panda", "--pose", ",".join(f"{v:.15f}" for v in
                                                                   quaternion),
                             "--starts", "2", "--screen", "32", "--quiet", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["pose"] == pytest.approx(np.r_[T.translation, pin.rpy.matrixToRpy(T.rotation)])
    assert d["pose_error"] <= 1e-6
    np.testing.assert_allclose(mech.tip_pose(np.array(d["q"])).homogeneous, T.homogeneous,
                               atol=1e-6)


def test_html_export_of_the_found_configuration(run_cli, tmp_path):
    page = tmp_path / "found.html"
    code, out, err = run_cli("search", "table2-7r", "--starts", "2", "--html", str(page),
                             "--quiet")
    assert code == 0, err
    assert page.exists() and page.stat().st_size > 1000


@pytest.mark.parametrize(
    "argv,match",
    [
        (["--starts", "0"], "--starts must be a whole number >= 1"),
        (["--time-limit", "0"], "--time-limit must be a finite positive"),
        (["--time-limit", "-2"], "--time-limit must be a finite positive"),
        (["--failures", "0"], "--failures must be >= 1"),
        (["--pose", "1 2 x 0 0 0"], "--pose must be"),
        (["--pose", "0.1 0.2 0.3"], "a spatial --pose takes 6 numbers: x,y,z,roll,pitch,yaw"),
        (["--pose", "0.4,0.1,0.5,1,1,0,0"], "a quaternion --pose must have unit norm"),
        (["--pose", "3 0 0.5 0 0 0", "--starts", "2"], "unreachable"),
        (["--joints", "panda_joint1,nope"], "nope"),
        (["--plot", "/no/such/dir/x.png"], "does not exist"),
        (["--html", "out.txt"], ".html"),
    ],
)
def test_bad_input_is_one_error_line_and_exit_2(run_cli, argv, match):
    code, out, err = run_cli("search", "panda", *argv)
    assert code == 2
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and match in lines[0], err
    assert "Traceback" not in err
    assert out == ""


def test_constant_jacobian_source_is_an_error(run_cli):
    code, out, err = run_cli("search", "table1-gsp7")
    assert code == 2 and "constant Jacobian" in err


def test_help_has_examples(run_cli):
    code, out, _ = run_cli("search", "--help")
    assert code == 0
    assert "examples:" in out and "fault-tolerance search panda" in out


def test_json_reports_dexterity_floor_and_robustness(run_cli):
    code, out, err = run_cli("search", "panda", "--starts", "3", "--screen", "512", "--json",
                             "--robust-samples", "50", "--quiet")
    assert code == 0, err
    d = json.loads(out)
    assert d["floor"]["min_manipulability"] > 0 and "largest" in d["floor"]["source"]
    u = d["unconstrained"]  # the default floor comes with the optimum without one
    assert u["worst"][0] >= d["failures"][0]["worst"] and u["condition"] >= 1
    assert u["lower_bound"] is True and 0 <= u["starts"] <= 3  # a short search's best
    assert d["manipulability"] >= d["floor"]["min_manipulability"] * (1 - 1e-6)
    assert d["sigma_min"] > 0 and d["condition"] >= 1 and d["singular"] is False
    assert d["robust"]["radius"] == 0.01 and d["robust"]["samples"] == 50
    assert d["objective"] == "rho" and d["screened"] > 0


def test_value_without_a_floor_says_it_is_a_short_searchs_lower_bound(run_cli):
    code, out, err = run_cli("search", "panda", "--starts", "2", "--screen", "512",
                             "--robust-radius", "0", "--quiet")
    assert code == 0, err
    line = next(x for x in out.splitlines() if x.startswith("without a floor"))
    assert "a lower bound on its optimum" in line
    assert "-start search" in line or "the floored result" in line


def test_human_output_prints_dexterity_and_the_floor(run_cli):
    code, out, err = run_cli("search", "panda", "--starts", "2", "--screen", "512",
                             "--min-manipulability", "0", "--robust-radius", "0", "--quiet")
    assert code == 0, err
    assert "sigma_min(J)" in out and "condition number" in out
    assert "unconstrained" in out  # --min-manipulability 0: the paper's problem
    assert "robust:" not in out  # radius 0 skips the robustness samples


@pytest.mark.slow
def test_tradeoff_json_and_plot(run_cli, tmp_path):
    png = tmp_path / "tradeoff.png"
    code, out, err = run_cli("search", "panda", "--tradeoff", "--starts", "2", "--screen",
                             "512", "--json", "--plot", str(png), "--quiet")
    assert code == 0, err
    d = json.loads(out)
    worst = [p["worst"][0] for p in d["points"]]
    assert len(worst) == 8 and all(a >= b - 1e-12 for a, b in itertools.pairwise(worst))
    assert all(p["manipulability"] >= p["min_manipulability"] * (1 - 1e-6) for p in d["points"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mixed_chain_warns_and_takes_a_length_scale(run_cli):
    q = "0.2,0.7,-0.7,-2.5,1.1,1.2,0.6,0.3"
    code, out, err = run_cli("analyze", "tiago_no_hand", "--q", q, "--json")
    assert code == 0 and "warning:" in err and "--length-scale" in err
    base = json.loads(out)
    assert base["failures"][0]["worst"] > 0.01
    code, out, err = run_cli("analyze", "tiago_no_hand", "--q", q, "--json",
                             "--length-scale", "0.001")
    assert code == 0
    scaled = json.loads(out)
    assert scaled["failures"][0]["worst"] != pytest.approx(base["failures"][0]["worst"])
    code, out, err = run_cli("analyze", "panda", "--json")
    assert "warning:" not in err  # a revolute-only chain does not depend on the unit


@pytest.mark.parametrize(
    "argv,match",
    [
        (["--min-manipulability", "-1"], "--min-manipulability must be a number >= 0"),
        (["--min-sigma", "-0.1"], "--min-sigma must be a number >= 0"),
        (["--robust-radius", "-1"], "--robust-radius must be >= 0"),
        (["--screen", "-5"], "--screen must be a whole number >= 0"),
        (["--length-scale", "0"], "--length-scale must be a finite number of metres > 0"),
        (["--objective", "fast"], "invalid choice"),
        (["--tradeoff", "--min-manipulability", "0.1"], "--tradeoff chooses the floors"),
        # stop 40's audit: 2e9 screened configurations or 1e9 robust samples were drawn as
        # one array (the process was killed), 1e400 ended in a ValueError traceback
        (["--screen", "2e9"], "--screen = 2,000,000,000 is more than the 10,000,000 supported "
         "(the screened configurations are held in memory); use --screen <= 10,000,000"),
        (["--screen", "1e400"], "--screen = about 10^400 is more than the 10,000,000"),
        (["--robust-samples", "1e9", "--objective", "robust"], "--robust-samples = "
         "1,000,000,000 is more than the 1,000,000 supported (the perturbed configurations "
         "are held in memory); use --robust-samples <= 1,000,000"),
    ],
)
def test_bad_new_options_are_one_error_line(run_cli, argv, match):
    code, out, err = run_cli("search", "panda", *argv)
    assert code == 2
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("error:")]
    assert len(lines) == 1 and match in lines[0], err
    assert out == ""
