"""``fault-tolerance ftw``: outputs (text, --json, --out, --plot, --html) and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fault_tolerance.io.tables import read_table
from tests.helpers import DATA

ARM = str(DATA / "planar3r.csv")
LIM = "--artificial=-0.6:0.6,0.5:1.6,0.6:1.7"


def _error(run_cli, *argv, match):
    code, out, err = run_cli(*argv)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, (out, err)
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert match in lines[0], lines[0]
    assert "Traceback" not in err


def test_text_summary(run_cli):
    code, out, err = run_cli("ftw", ARM, "--task", "planar-position", LIM, "--no-progress")
    assert code == 0, err
    assert "FTW 0.283049" in out and "closed form" in out
    assert "pre-failure workspace W(A) 2.613" in out
    assert "bound by: pre-failure" in out and "joint1" in out
    assert "after a failure the joints stay within their physical limits" in out


def test_summary_names_what_bounds_the_joints_after_a_failure(run_cli):
    code, out, err = run_cli("ftw", ARM, "--task", "planar-position", LIM, "--no-progress",
                             "--physical-limits", "none")
    assert code == 0 and "the joints are unbounded (--physical-limits none)" in out, err


def test_json_document(run_cli):
    code, out, err = run_cli("ftw", ARM, "--task", "planar-position", LIM, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert list(d)[:2] == ["schema", "version"] and d["schema"] == "fault-tolerance/ftw/1"
    assert d["method"] == "closed form" and d["unit"] == "m^2"
    assert d["ftw"]["value"] == pytest.approx(0.28305, abs=1e-5)
    assert d["ftw"]["lower"] <= d["ftw"]["value"] <= d["ftw"]["upper"]
    assert [s["step"] for s in d["ftw"]["sequence"]] == sorted(
        s["step"] for s in d["ftw"]["sequence"])
    assert set(d["post_failure"]) == {"joint1", "joint2", "joint3"}
    assert sum(d["boundary"]["bound_by"].values()) == pytest.approx(1.0)


@pytest.mark.slow
def test_out_plot_and_html(run_cli, tmp_path):
    out, png, html = tmp_path / "c.csv", tmp_path / "f.png", tmp_path / "f.html"
    code, _, err = run_cli("ftw", ARM, "--task", "planar-position", LIM, "--out", str(out),
                           "--plot", str(png), "--html", str(html), "--no-progress")
    assert code == 0, err
    cols, meta = read_table(out)
    assert meta["schema"] == "fault-tolerance/ftw-cells/1"
    assert {"x", "y", "ftw", "pre_failure", "post_joint1", "reachable"} <= set(cols)
    assert np.all(cols["ftw"] <= cols["pre_failure"])
    assert png.stat().st_size > 10_000 and "meshcat" in html.read_text().lower()


@pytest.mark.slow
def test_tasks_and_probability(run_cli, tmp_path):
    pts = tmp_path / "pts.csv"
    pts.write_text("x,y\n1.5,0.3\n1.6,0.2\n")
    code, out, err = run_cli("ftw", ARM, "--task", "planar-position", LIM, "--tasks", str(pts),
                             "--failure-probability", "0.05", "--json")
    assert code == 0, err
    c = json.loads(out)["task_completion"]
    assert c["guaranteed"] == [True, True] and c["max_failures"] == 1
    # both points are guaranteed: no failure or any single one completes the task
    assert c["probability"] == pytest.approx(0.95**3 + 3 * 0.05 * 0.95**2, abs=1e-12)


def test_a_zero_completion_names_the_task_points_outside_w_of_a(run_cli, tmp_path):
    """The unit-link planar3r under LIM: (1.5, 0.5) and (-1.2, 1) are outside W(A) (no
    configuration in A reaches them: 300 inverse-kinematics starts in A each), so
    P(completion) = 0 whatever fails; the text said "0 (3 points, 0 guaranteed, ...)" and
    not why. It names the points and what to change."""
    pts = tmp_path / "pts.csv"
    pts.write_text("x,y\n1.5,0.5\n0.4,1.6\n-1.2,1.0\n")
    argv = ("ftw", "planar3r", "--task", "planar-position", LIM, "--tasks", str(pts),
            "--failure-probability", "0.05", "--no-progress")
    code, out, err = run_cli(*argv)
    assert code == 0, err
    assert "probability of task completion 0 (3 points, 0 guaranteed" in out
    assert ("task points 1 (1.5, 0.5), 3 (-1.2, 1) (rows of --tasks) are outside W(A): no "
            "configuration inside the artificial limits reaches them, so the task cannot be "
            "completed whatever fails (widen the artificial limits or use --optimize-limits)"
            in " ".join(out.split()))
    code, out, err = run_cli(*argv[:-1], "--json")
    assert json.loads(out)["task_completion"]["pre_failure"] == [False, True, False]


def test_limits_file(run_cli, tmp_path):
    f = tmp_path / "lim.csv"
    f.write_text("# artificial limits\njoint,lower,upper\njoint1,-0.6,0.6\njoint2,0.5,1.6\n"
                 "joint3,0.6,1.7\n")
    code, out, err = run_cli("ftw", ARM, "--task", "planar-position", "--limits", str(f),
                             "--json")
    assert code == 0, err
    assert json.loads(out)["artificial_limits"] == [[-0.6, 0.6], [0.5, 1.6], [0.6, 1.7]]


def test_a_one_sided_limits_row_is_refused_as_smm_and_path_refuse_it(run_cli, tmp_path):
    """Audit 39 U item 2: ftw --limits took 'joint1,-1,' as [-1, pi]; smm refused it."""
    f = tmp_path / "onesided.csv"
    f.write_text("joint,lower,upper\njoint1,-1,\n")
    code, out, ftw_err = run_cli("ftw", ARM, "--task", "planar-position", "--limits", str(f),
                                 "--json")
    assert (code, out) == (2, "")
    assert ftw_err.strip() == (
        "error: revolute joint joint1 has lower limit -1 rad but no limit on the other side: "
        "on the circle of a revolute joint one side alone bounds nothing; give both sides "
        "(e.g. -3.1416 and 2) or neither")
    code, _, smm_err = run_cli("smm", ARM, "--task", "planar-position", "--target", "1.5,0.5",
                               "--limits", str(f), "--seeds", "4")
    assert code == 2 and smm_err == ftw_err
    code, _, degrees_err = run_cli("ftw", ARM, "--task", "planar-position", "--limits",
                                   str(f), "--degrees")
    assert code == 2 and "joint1 has lower limit -0.0174533 rad but no limit" in degrees_err


def test_a_limits_file_error_names_the_limits_file_not_artificial(run_cli, tmp_path):
    """Audit 39 U item 8: a --limits FILE range wider than a turn read 'the --artificial
    range of joint1', an option the user did not give."""
    f = tmp_path / "wide.csv"
    f.write_text("joint,lower,upper\njoint1,-4,4\n")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", "--limits", str(f),
           match=f"error: the --limits {f} range of joint1, [-4, 4], is wider than a turn "
           "(2 pi)")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", "--artificial=-4:4,-,-",
           match="error: the --artificial range of joint1, [-4, 4], is wider than a turn")


@pytest.mark.parametrize("argv, match", [
    (["panda", "--task", "position", "--artificial", "0:3.5,-,-,-,-,-,-"],
     "outside its physical limits"),
    ([ARM, "--task", "planar-position", "--artificial", "0.5:0.1,-,-"], "is empty"),
    ([ARM, "--task", "planar-position", "--artificial", "0:1"], "3 ranges"),
    ([ARM, "--task", "planar"], "redundant"),
    ([ARM, "--task", "planar-position", "--resolution", "-1"], "--resolution"),
    ([ARM, "--task", "planar-position", "--orientation", "0.3"], "has no --orientation"),
    ([ARM, "--task", "planar-position", "--tasks", ARM], "name no planar-position target"),
    (["eq11-jacobian"], "constant Jacobian"),
])
def test_bad_input_is_one_error_line(run_cli, argv, match):
    _error(run_cli, "ftw", *argv, match=match)


def test_unreachable_task_points_and_bad_files(run_cli, tmp_path):
    far = tmp_path / "far.csv"
    far.write_text("x,y\n1.0,0.2\n5.0,0.0\n")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", LIM, "--tasks", str(far),
           match="task point 2 (5, 0) is unreachable")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,a\n")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", LIM, "--tasks", str(bad),
           match="bad.csv")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", "--limits",
           str(tmp_path / "missing.csv"), match="missing.csv")
    good = tmp_path / "good.csv"
    good.write_text("x,y\n1.5,0.3\n")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", LIM, "--tasks", str(good),
           "--failure-probability", "2", match="error: --failure-probability: failure "
           "probabilities must be in [0, 1]; got 2 for every joint")
    _error(run_cli, "ftw", ARM, "--task", "planar-position", LIM, "--out",
           str(tmp_path / "x.txt"), match=".parquet")


@pytest.mark.slow  # the CLI loads the arm (~0.4 s)
def test_a_failure_probability_without_tasks_is_refused(run_cli):
    # --failure-probability 2 (and any other value) was accepted and ignored without --tasks
    _error(run_cli, "ftw", ARM, "--task", "planar-position", LIM, "--failure-probability",
           "2", match="--failure-probability weighs the probability of task completion, "
           "which needs task points (--tasks POINTS)")


def test_optimize_needs_the_closed_forms(run_cli):
    _error(run_cli, "ftw", str(DATA / "planar4r.csv"), "--task", "planar-position",
           "--optimize-limits", match="closed forms")
