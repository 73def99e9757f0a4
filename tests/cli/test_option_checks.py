"""Options refused before any work, and outputs that cannot replace inputs (stop 36's audit).

Each refusal is one ``error:`` line and exit code 2, and leaves every file as it was.
"""

import json
import types
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import expect_error, write

PLANAR = ("planar3r", "--task", "planar-position")


def test_an_output_cannot_replace_an_input_file(run_cli, tmp_path):
    targets = write(tmp_path, "t.csv", "y,x\n0.5,1.5\n1.0,0.2\n")
    expect_error(run_cli, "smm", *PLANAR, "--targets", targets, "--out", targets,
                 match=f"--out {targets} is the file the command reads as --targets")
    assert Path(targets).read_text() == "y,x\n0.5,1.5\n1.0,0.2\n"
    limits = write(tmp_path, "l.csv", "joint,lower,upper\njoint1,-1,1\n")
    expect_error(run_cli, "path", *PLANAR, "--line", "1.0,0.5", "1.5,0.5", "--limits", limits,
                 "--out", limits, match="reads as --limits")
    assert Path(limits).read_text() == "joint,lower,upper\njoint1,-1,1\n"


def test_two_outputs_cannot_be_one_file(run_cli, tmp_path):
    out = str(tmp_path / "a.png")
    expect_error(run_cli, "smm", *PLANAR, "--target", "1.5,0.5", "--plot", out, "--html", out,
                 match="--plot and --html name the same file")


def test_a_one_sided_limit_of_a_revolute_joint_is_refused(run_cli, tmp_path):
    limits = write(tmp_path, "l.csv", "joint,lower,upper\njoint1,-1,1\njoint2,,2\n")
    expect_error(run_cli, "smm", *PLANAR, "--target", "1.5,0.5", "--limits", limits,
                 match="revolute joint joint2 has upper limit 2 rad but no limit on the other")


def test_ftw_checks_the_failure_count_on_every_path(run_cli):
    expect_error(run_cli, "ftw", *PLANAR, "--failures", "4",
                 match="--failures must be <= 3 (cannot fail 4 of 3 joints), got 4")


def test_ftw_refuses_a_quadrature_step_near_the_reach(run_cli):
    """At h = 5 m (reach 3 m) the areas at h, 2h, 4h agree and an error of 0 was stated."""
    expect_error(run_cli, "ftw", *PLANAR, "--resolution", "5",
                 match="--resolution must be at most the reach / 8 = 0.375 m")


def test_ftw_document_records_orientation_and_seeds(run_cli):
    code, out, _ = run_cli("ftw", *PLANAR, "--json", "--no-progress")
    assert code == 0
    doc = json.loads(out)
    assert doc["orientation"] is None and doc["seeds"] is None and doc["seed"] == 0


def test_map_refuses_a_zero_valued_optimize_option_without_optimize(run_cli):
    """--z 0 (the table plane) was taken for 'not given' (0 == False) and ignored."""
    for opt in (("--z", "0"), ("--refine", "0"), ("--adapt", "0")):
        expect_error(run_cli, "map", "table2-7r", "--samples", "100", *opt,
                     match=f"{opt[0]} is an option of the per-point optimal map")


def test_path_refuses_failure_probabilities_that_are_all_zero(run_cli):
    expect_error(run_cli, "path", *PLANAR, "--line", "1.0,0.5", "1.5,0.5", "--stations", "5",
                 "--failure-probability", "0,0,0",
                 match="--failure-probability is 0 for every joint")


def test_worst_events_leave_out_stations_never_reached():
    """A motion stopped at station 0: the events of stations 1..K are 'not reached'
    (reached -1) and were listed first as the events that 'fail soonest'."""
    from fault_tolerance.paths.result import Motion

    K1, n = 4, 3
    reached = np.full((K1, n), -1)
    reached[0] = [0, 0, 2]
    reason = np.full((K1, n), "not reached", dtype=object)
    reason[0] = ["limit", "boundary", ""]
    ev = types.SimpleNamespace(
        tolerated=np.zeros((K1, n), dtype=bool), reached=reached, reason=reason,
        limit_joint=np.full((K1, n), -1), s=np.zeros((K1, n)), tip_jump=np.zeros((K1, n)),
        tip_jump_angular=np.zeros((K1, n)), speed_jump=np.zeros((K1, n)))
    events = Motion.worst_events(types.SimpleNamespace(events=ev), ("a", "b", "c"))
    assert [(e["station"], e["joint"]) for e in events] == [(0, "a"), (0, "b"), (0, "c")]
    assert all(e["reason"] != "not reached" for e in events)


@pytest.mark.slow
def test_a_path_past_its_time_limit_names_the_option(run_cli):
    expect_error(run_cli, "path", *PLANAR, "--line", "-1.2,0.55", "1.75,0.55", "--stations",
                 "21", "--time-limit", "0.001", "--no-progress",
                 match="(no partial plan is kept); give a larger --time-limit")


def test_a_start_typed_to_four_decimals_is_accepted_and_polished():
    """path.md prints q0 = (-3.116, -2.522, 2.522) (rounded): it was refused at 5e-4."""
    import fault_tolerance as ft
    from fault_tolerance.paths.plan import Limits, check_start

    mech = ft.load("planar3r", task="planar-position")
    path = ft.line_path(mech, [-1.2, 0.55], [1.75, 0.55], 5)
    inf = np.full(3, np.inf)
    lim = Limits(-inf, inf, np.ones(3, dtype=bool))
    q = check_start(mech, path, [-3.116, -2.522, 2.522], lim)
    assert np.abs(q - [-3.116, -2.522, 2.522]).max() < 1e-3
    x = ft.robot.task.task_coordinates(mech, q[None])[0]
    np.testing.assert_allclose(x, [-1.2, 0.55], atol=1e-10)
    with pytest.raises(ft.InputError, match="accepted within 0.001 and polished"):
        check_start(mech, path, [-3.0, -2.522, 2.522], lim)


@pytest.mark.parametrize("source,what", [
    ("panda", "panda is an example-robot-data robot"), ("table2-7r", "is a DH table"),
    ("table1-gsp7", "is a strut table"),
])
def test_transpose_is_refused_where_it_would_be_ignored(run_cli, source, what):
    # stop 37's audit: --transpose on a robot, a DH or a strut table was silently ignored
    line = expect_error(run_cli, "analyze", source, "--transpose",
                        match="--transpose applies to Jacobian CSV tables only")
    assert what in line


def test_analyze_top_must_not_be_negative(run_cli):
    expect_error(run_cli, "analyze", "table2-7r", "--top", "-1", match="--top must be >= 0")


@pytest.mark.parametrize("extra,named", [(("--html", "x.html"), "--html"),
                                         (("--view",), "--view")])
def test_tradeoff_refuses_the_single_configuration_outputs(run_cli, tmp_path, extra, named):
    # stop 37's audit: --tradeoff wrote no --html page and said nothing
    extra = tuple(str(tmp_path / e) if e.endswith(".html") else e for e in extra)
    expect_error(run_cli, "search", "table2-7r", "--tradeoff", *extra,
                 match=f"--tradeoff finds a curve of configurations, not one to show: drop "
                 f"{named}")
    assert not (tmp_path / "x.html").exists()


@pytest.mark.slow
def test_search_pose_angles_are_degrees_with_degrees(run_cli):
    # stop 37's audit: --degrees converted --q but held roll 180 rad
    code, out, err = run_cli("search", "panda", "--pose", "0.4 0.1 0.5 180 0 0", "--degrees",
                             "--starts", "2", "--screen", "32", "--quiet", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["pose"][3:] == pytest.approx([np.pi, 0.0, 0.0], abs=1e-12)
    assert doc["pose_error"] < 1e-9


@pytest.mark.slow
def test_tradeoff_passes_the_search_options_on(run_cli):
    base = ("search", "table2-7r", "--starts", "2", "--screen", "64", "--tradeoff", "--json",
            "--quiet")
    a = json.loads(run_cli(*base)[1])
    b = json.loads(run_cli(*base, "--no-nominal", "--explore", "20")[1])
    assert [p["q"] for p in a["points"]] != [p["q"] for p in b["points"]]


@pytest.mark.slow
def test_map_optimize_refuses_cells_larger_than_the_workspace(run_cli, tmp_path):
    # stop 37's audit: --refine 12 made 102.4 m cells, none reachable, and printed NaN
    out = tmp_path / "m.npz"
    line = expect_error(run_cli, "map", *PLANAR, "--optimize", "--refine", "12", "--samples",
                        "2000", "--out", str(out),
                        match="--refine 12 makes the coarsest cells 102.4 m, larger than")
    assert "give --refine at most 7 for cells of 0.05 m" in line and not out.exists()


@pytest.mark.slow
def test_compare_time_limit_error_names_the_given_limit(run_cli):
    # stop 37's audit: it quoted the time left (0.00998 s) and a chunk_size compare lacks
    line = expect_error(run_cli, "compare", "panda", "xarm7", "--time-limit", "0.001",
                        match="the time limit (--time-limit 0.001 s) ran out in panda's maps")
    assert "chunk" not in line


def _ftw_value(run_cli, *argv):
    code, out, err = run_cli("ftw", *PLANAR, "--json", "--no-progress", *argv)
    assert code == 0, err
    doc = json.loads(out)
    return doc["ftw"]["value"], doc


@pytest.mark.slow
def test_ftw_takes_degrees_for_every_angle(run_cli, tmp_path):
    # stop 37's audit: ftw, map and compare had no --degrees (radians only)
    rad = "-0.6:0.6,0.5:1.6,0.6:1.7"
    deg = ",".join(":".join(f"{np.rad2deg(float(v)):.12f}" for v in part.split(":"))
                   for part in rad.split(","))
    want, doc = _ftw_value(run_cli, f"--artificial={rad}", "--locked", "joint2=1.0")
    got, doc_deg = _ftw_value(run_cli, f"--artificial={deg}", "--degrees", "--locked",
                              f"joint2={np.rad2deg(1.0):.12f}")
    assert got == pytest.approx(want, rel=1e-9)
    assert np.allclose(doc_deg["artificial_limits"], doc["artificial_limits"], atol=1e-10)
    assert doc_deg["locked"]["values"] == pytest.approx([1.0], abs=1e-12)
    assert doc_deg["locked"]["measure"]["value"] == pytest.approx(
        doc["locked"]["measure"]["value"], rel=1e-9)
    limits = write(tmp_path, "l.csv", f"joint,lower,upper\njoint2,{np.rad2deg(0.5):.12f},"
                   f"{np.rad2deg(1.6):.12f}\n")
    got, _ = _ftw_value(run_cli, "--limits", limits, "--degrees")
    want, _ = _ftw_value(run_cli, "--artificial=-,0.5:1.6,-")
    assert got == pytest.approx(want, rel=1e-9)


def test_map_and_compare_orientation_in_degrees(run_cli):
    from fault_tolerance.cli.compare import _orientation

    ns = types.SimpleNamespace(orientation="180,0,90", degrees=True)
    assert np.allclose(_orientation(ns), [np.pi, 0.0, np.pi / 2])
    # the default points down, with --degrees too (stop 37's review: it became 3.14 deg)
    for degrees in (False, True):
        ns = types.SimpleNamespace(orientation=None, degrees=degrees)
        assert np.allclose(_orientation(ns), [np.pi, 0.0, 0.0])
    expect_error(run_cli, "map", *PLANAR, "--degrees", match="--degrees is an option of the "
                 "per-point optimal map")
    expect_error(run_cli, "map", *PLANAR, "--optimize", "--degrees",
                 match="--degrees applies to --orientation")


def test_design_progress_can_be_turned_off(run_cli):
    # stop 37's audit: design had no --no-progress (every other long command has one)
    code, out, err = run_cli("design", "--n", "5", "--task-dim", "3", "--json",
                             "--no-progress")
    assert code == 0 and err == "", err
    assert json.loads(out)["n"] == 5


@pytest.mark.slow
def test_a_pose_reachable_only_below_the_default_floor_says_so(run_cli):
    # stop 37's audit: a reachable xArm7 pose (forward kinematics of an in-limits q) was
    # called unreachable, the floor unnamed; without a floor the same search succeeds
    pose = "0.031143 -0.191674 0.282928 -0.241464 -0.656159 1.422892"
    line = expect_error(run_cli, "search", "xarm7", "--pose", pose, "--quiet", "--starts", "10",
                        match="the pose may be reachable only below it: --min-manipulability 0")
    assert "dexterity floor" in line
    code, out, err = run_cli("search", "xarm7", "--pose", pose, "--quiet", "--starts", "10",
                             "--min-manipulability", "0", "--json")
    assert code == 0, err
    assert json.loads(out)["pose_error"] < 1e-6


@pytest.mark.parametrize("argv, dest, value", [
    (["map", "planar4r", "--failures", "1e0", "--seed", "1e30"], "seed", 10**30),
    (["map", "planar4r", "--failures", "1e0"], "max_failures", 1),
    (["map", "planar4r", "--workers", "1e0", "--chunk-size", "2e3"], "chunk_size", 2000),
    (["map", "planar4r", "--optimize", "--seeds", "1e1", "--rolls", "2e0"], "seeds", 10),
    (["map", "planar4r", "--optimize", "--refine", "3e0", "--adapt", "1e0"], "refine", 3),
    (["rank", "--n", "7e0", "--seed", "1e30", "--top", "5e0"], "seed", 10**30),
    (["rank", "--n", "7", "--failures", "2e0", "--view-index", "1e0"], "max_failures", 2),
    (["compare", "a", "b", "--seed", "1e3"], "seed", 1000),
    (["view", "planar4r", "--worst", "1e0", "--port", "7e3"], "port", 7000),
])
def test_every_count_option_reads_exponent_notation(argv, dest, value):
    """Audit 39 U item 5: map, rank, compare, map --optimize, view and the engine options
    parsed their counts with int(), refusing the 1e3 that search and ftw take."""
    from fault_tolerance.cli import build_parser

    assert getattr(build_parser().parse_args(argv), dest) == value


@pytest.mark.parametrize("command", [("map", "planar4r"), ("rank", "--n", "7"),
                                     ("compare", "a", "b"), ("view", "planar4r")])
def test_a_fractional_count_has_the_one_whole_number_message(run_cli, command):
    flag = "--seed" if command[0] != "view" else "--worst"
    err = expect_error(run_cli, *command, flag, "1.5")
    assert f"argument {flag}: expected a whole number, got '1.5'" in err, err


def test_every_real_option_has_the_one_number_message(run_cli):
    """Stop 40's audit: map --voxel/--threshold/--z, compare --cell/--level and --rho-min
    parsed with float() ("invalid float value: 'abc'"), the others with common.number."""
    import argparse

    from fault_tolerance.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    floats = [(name, action.option_strings[0]) for name, command in sub.choices.items()
              for action in command._actions if action.type is float]
    assert floats == []
    for argv in (("map", "planar4r", "--voxel", "abc"), ("compare", "a", "b", "--level", "x"),
                 ("analyze", "planar4r", "--rho-min", "")):
        err = expect_error(run_cli, *argv)
        assert err.startswith(f"error: argument {argv[-2]}: expected a number, got "
                              f"{argv[-1]!r}"), err


@pytest.mark.parametrize("command", ["map", "ftw", "path", "compare", "rank", "design",
                                     "smm", "search"])
def test_every_command_reporting_progress_takes_quiet_and_no_progress(command):
    """Audit 39 U item 9: smm and search took only --quiet, the others only --no-progress."""
    from fault_tolerance.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if hasattr(a, "choices") and a.choices
               and command in a.choices).choices[command]
    option = next(a for a in sub._actions if a.dest == "no_progress")
    assert set(option.option_strings) == {"--no-progress", "--quiet"}
    assert "--quiet is the same" in option.help


@pytest.mark.slow
def test_quiet_and_no_progress_both_silence_the_progress(run_cli):
    for flag in ("--quiet", "--no-progress"):
        code, out, err = run_cli("smm", "planar4r", "--task", "planar-position", "--target",
                                 "1.5,0.5", "--seeds", "4", flag)
        assert code == 0 and out and err == "", err
        code, out, err = run_cli("map", "planar4r", "--task", "planar-position", "--samples",
                                 "4", flag)
        assert code == 0 and out and "map:" not in err, err


def test_compare_refuses_degrees_without_an_orientation_as_map_optimize_does(run_cli):
    """Audit 39 U item 12: compare dropped --degrees without a word and started the work."""
    message = ("error: --degrees applies to --orientation; give --orientation R,P,Y or drop "
               "--degrees")
    assert expect_error(run_cli, "compare", "table2-7r", "table4-8r", "--degrees",
                        "--samples", "100") == message
    assert expect_error(run_cli, "map", *PLANAR[:1], "--task", "planar-position",
                        "--optimize", "--degrees") == message


@pytest.mark.parametrize("argv, line", [
    (("analyze", "planar3r", "--task", "planar-position", "--degrees"),
     "error: --degrees applies to --q; give --q Q1,...,Qn or drop --degrees"),
    (("view", "planar4r", "--no-open", "--degrees"),
     "error: --degrees applies to --q; give --q Q1,...,Qn or drop --degrees"),
    (("ftw", "planar3r", "--task", "planar-position", "--degrees"),
     "error: --degrees applies to --artificial, --limits, --locked or --orientation; give one "
     "of them or drop --degrees"),
])
def test_degrees_with_nothing_to_convert_is_refused_by_every_command(run_cli, argv, line):
    """Stop 40's audit: analyze, view and ftw dropped a lone --degrees without a word (the
    defaults are radians), where map --optimize and compare refused it."""
    assert expect_error(run_cli, *argv) == line


@pytest.mark.slow
def test_every_joint_option_takes_a_number_1_to_n(run_cli, monkeypatch, tmp_path):
    """Audit 39 U item 6: ftw --locked/--standby and path --fail took joint numbers 1..n,
    analyze --exclude-failures and view --failed refused them ("unknown joint '1'")."""
    code, out, err = run_cli("analyze", *PLANAR, "--exclude-failures", "1", "--json")
    assert code == 0 and json.loads(out)["excluded_joints"] == ["joint1"]
    assert expect_error(run_cli, "analyze", *PLANAR, "--exclude-failures", "4") == (
        "error: --exclude-failures: joint number '4' is not in 1..3 (joints are numbered from "
        "1); joints: joint1, joint2, joint3")
    expect_error(run_cli, "ftw", *PLANAR, "--locked", "4=0.5",
                 match="--locked: joint number '4' is not in 1..3")
    expect_error(run_cli, "path", *PLANAR, "--line", "1.5,0.5", "1.4,0.6", "--fail", "4@1",
                 match="--fail: joint number '4' is not in 1..3")
    seen = {}
    import fault_tolerance.viewer as viewer

    monkeypatch.setattr(viewer, "view",
                        lambda mech, q, failed, **kw: seen.setdefault("f", failed))
    assert run_cli("view", "planar3r", "--failed", "2,joint3", "--html",
                   str(tmp_path / "x.html"))[0] == 0
    assert seen["f"] == ("joint2", "joint3")


def test_ftw_turns_its_joint_numbers_into_names_for_the_library():
    from fault_tolerance.cli import build_parser
    from fault_tolerance.cli.ftw import _angles, _named

    args = build_parser().parse_args(["ftw", *PLANAR, "--locked", "1=0.5,joint3=1",
                                      "--standby", "2"])
    assert _named(args, args.standby, "--standby") == "joint2"
    assert _angles(args)[1] == "joint1=0.5,joint3=1"
    args = build_parser().parse_args(["ftw", *PLANAR, "--locked", "1=90", "--degrees"])
    assert _angles(args)[1] == {"joint1": pytest.approx(np.pi / 2)}
