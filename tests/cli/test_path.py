"""``fault-tolerance path``: outputs (--json, --out, --plot, --html) and bad input.

Every bad input is one ``error:`` line and exit code 2: a station outside the workspace
(named), a task that is not redundant or redundant by more than one, malformed path files,
a joint step that disconnects the graph (the station named), malformed --line/--arc/--fail.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.io.tables import read_table
from tests.helpers import expect_error

#: A short planar line (21 stations, coarse nodes: about a second).
LINE = ["planar3r", "--task", "planar-position", "--line", "1.6,1.4", "-1.4,1.1",
        "--stations", "21", "--spacing", "0.1", "--seeds", "24", "--no-progress"]


@pytest.mark.slow
def test_json_document_and_tables(run_cli, tmp_path):
    out = tmp_path / "plan.csv"
    code, text, err = run_cli("path", *LINE, "--json", "--out", str(out), "--fail", "2@5")
    assert code == 0, err
    d = json.loads(text)
    assert d["schema"] == "fault-tolerance/path/1" and list(d)[:2] == ["schema", "version"]
    assert (d["n"], d["m"], d["r"]) == (3, 2, 1) and d["max_failures"] == 1
    assert [m["method"] for m in d["methods"]] == ["plan", "pseudoinverse", "gradient"]
    level = d["failures"][0]
    assert level["f"] == 1 and level["bound"] == pytest.approx(np.sqrt(1 / 3))
    assert level["gap"] == level["bound"] - level["worst"]
    plan = d["methods"][0]
    assert plan["tolerated_events"] == d["predicted_tolerated_events"]
    assert d["recovery"]["joint"] == "joint2" and d["recovery"]["station"] == 5
    cols, meta = read_table(out)
    assert meta["schema"] == "fault-tolerance/path/1"
    assert len(cols["station"]) == 3 * 21 and set(cols["method"]) == {
        "plan", "pseudoinverse", "gradient"}
    events, _ = read_table(tmp_path / "plan.events.csv")
    assert len(events["joint"]) == 3 * 21 * 3
    mine = (events["method"] == "plan")
    assert events["tolerated"][mine].sum() == plan["tolerated_events"]
    assert "wrote" in err


@pytest.mark.slow
def test_text_summary_plot_and_replay(run_cli, tmp_path):
    png, page = tmp_path / "p.png", tmp_path / "p.html"
    code, text, err = run_cli("path", *LINE, "--plot", str(png), "--html", str(page),
                              "--fail", "joint1@4", "--objective", "tradeoff")
    assert code == 0, err
    assert "pseudoinverse" in text and "gradient" in text and "tradeoff front" in text
    assert "recovery from joint1" in text
    assert png.stat().st_size > 10_000
    html = page.read_text()
    assert "set_animation" in html and "joint1 locks at station 4" in html


def test_library_rejects_tasks_that_are_not_redundant_by_one():
    with pytest.raises(ft.NotRedundantError):
        ft.plan_path(ft.load("planar3r", task="planar"), [[1, 1, 0], [1, 1.1, 0]])
    with pytest.raises(ft.InputError, match="one degree of redundancy"):
        ft.plan_path(ft.load("planar4r", task="planar-position"), [[1, 1], [1, 1.1]])


@pytest.mark.parametrize("argv, match", [
    (["planar3r", "--task", "planar", "--line", "1,1,0", "1,1.2,0"], "not redundant"),
    (["planar4r", "--task", "planar-position", "--line", "1,1", "1,1.2"],
     "one degree of redundancy"),
    (["planar3r", "--task", "planar-position", "--line", "1,1", "1,1.2", "--fail", "x@2"],
     "unknown joint"),
    (["planar3r", "--task", "planar-position", "--line", "1,1", "1,1.2", "--fail", "1@99",
      "--stations", "5"], "past the last station"),
    (["planar3r", "--task", "planar-position", "--line", "1,1", "1,1.2", "--fail", "joint1"],
     "JOINT@STATION"),
    (["planar3r", "--task", "planar-position", "--line", "1,1,3", "1,1.2"], "target takes"),
    (["planar3r", "--task", "planar-position", "--arc", "1,0", "2,0", "3,0"], "one line"),
    (["planar3r", "--task", "planar-position", "--line", "1,1", "1,1.2", "--stations", "1"],
     "stations must be"),
    (["planar3r", "--task", "planar-position", "--line", "1,1", "1,1.2", "--max-step", "0"],
     "--max-step must be a positive"),
])
def test_bad_arguments(run_cli, argv, match):
    expect_error(run_cli, "path", *argv, "--no-progress", match=match)


@pytest.mark.parametrize("text, match", [
    ("x,z\n1,2\n", "columns x,z name no planar-position target; expected x,y"),
    ("1,2\n3,4\n", "needs a header row"),
    ("x,y\n1,abc\n", "non-numeric value 'abc'"),
    ("x,y\n1,2\n", "at least two stations"),
    ("x,y\n1,2\n1,nan\n", "not finite"),
])
def test_malformed_path_files(run_cli, tmp_path, text, match):
    f = tmp_path / "path.csv"
    f.write_text(text)
    expect_error(run_cli, "path", "planar3r", "--task", "planar-position", "--path", str(f),
                 "--no-progress", match=match)


def test_a_limits_file_is_read(run_cli, tmp_path):
    f = tmp_path / "limits.csv"
    f.write_text("joint,lower,upper\njoint9,-1,1\n")
    expect_error(run_cli, "path", "planar3r", "--task", "planar-position", "--line", "1,1",
                 "1,1.2", "--limits", str(f), "--no-progress", match="unknown joint 'joint9'")


def test_stations_belong_to_generated_paths(run_cli, tmp_path):
    f = tmp_path / "path.csv"
    f.write_text("x,y\n1,1\n1,1.1\n")
    expect_error(run_cli, "path", "planar3r", "--task", "planar-position", "--path", str(f),
                 "--stations", "9", "--no-progress", match="--stations applies")


@pytest.mark.slow
def test_a_station_outside_the_workspace_is_named(run_cli):
    line = expect_error(run_cli, "path", "planar3r", "--task", "planar-position", "--line",
                        "2.5,0", "3.5,0", "--stations", "6", "--seeds", "8", "--no-progress",
                        match="station 3 of the path is unreachable")
    assert "3.1" in line


@pytest.mark.slow
def test_a_joint_step_that_disconnects_the_graph_is_named(run_cli):
    expect_error(run_cli, "path", "planar3r", "--task", "planar-position", "--line",
                 "1.6,1.4", "-1.4,1.1", "--stations", "6", "--seeds", "16", "--max-step",
                 "0.05", "--spacing", "0.05", "--no-progress",
                 match="no plan reaches station 1 from station 0 with joint steps <= 0.05")


@pytest.mark.slow
def test_start_and_failure_probabilities(run_cli):
    from fault_tolerance.robot.task import task_coordinates

    arm = ft.load("planar3r", task="planar-position")
    q0 = np.array([-0.3, 1.1, -1.6])
    x0 = task_coordinates(arm, q0[None])[0]
    code, text, err = run_cli(
        "path", "planar3r", "--task", "planar-position", "--line", ",".join(map(str, x0)),
        ",".join(map(str, x0 + [-1.0, 0.6])), "--stations", "21", "--spacing", "0.1",
        "--seeds", "24", "--start", ",".join(map(str, q0)), "--failure-probability",
        "0.2,0.05,0.05", "--json", "--no-progress")
    assert code == 0, err
    d = json.loads(text)
    for m in d["methods"]:
        assert np.allclose(m["q"][0], q0, atol=1e-9)
        per = m["tolerated_per_joint"]
        weighted = (0.2 * per["joint1"] + 0.05 * per["joint2"] + 0.05 * per["joint3"]) / 0.3
        assert m["tolerated_weighted"] == pytest.approx(weighted)
    assert d["failure_probability"] == [0.2, 0.05, 0.05]


def test_time_limit_stops_the_plan_with_a_clear_error(run_cli):
    line = expect_error(run_cli, "path", *LINE, "--time-limit", "1e-6", "--no-progress",
                        match="time limit of 1e-06 s")
    assert "manifolds stage" in line


def test_work_estimate_refuses_a_plan_over_max_work(run_cli):
    line = expect_error(run_cli, "path", *LINE, "--max-work", "1e-6", "--no-progress",
                        match="planning a path of")
    assert "--stations <=" in line or "even one" in line
    assert "--time-limit" in line and "--max-work" in line


@pytest.mark.slow
def test_a_start_outside_the_limits_names_the_limits_not_the_step(run_cli, tmp_path):
    """Station 0 with no configuration inside the limits: the error says so and points at
    the limits ("no plan reaches station 0 from station -1 ... --max-step" before)."""
    f = tmp_path / "lim4.csv"
    f.write_text("joint,lower,upper\njoint1,-1.5,1.5\njoint2,-1.8,1.8\njoint3,-1.8,1.8\n"
                 "joint4,-1.8,1.8\n")
    line = expect_error(run_cli, "path", "planar4r", "--task", "planar", "--line",
                        "2.5,0.5,0.5", "1.0,2.5,1.5", "--stations", "21", "--limits", str(f),
                        "--no-progress", match="the path starts where no configuration "
                        "reaching the target is inside the joint limits")
    assert "station -1" not in line and "--max-step" not in line and "--limits" in line
