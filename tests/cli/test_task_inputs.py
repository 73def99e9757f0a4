"""Bad inputs of the task commands (path, ftw, smm) found by an audit: one error line each.

- path: --seeds, --seed and --spacing are checked (by ``ft.plan_path``, whose messages the
  CLI turns into its flags); a zero spacing is an error, not the default.
- ftw: --seeds and --seed are checked for every method; a literal ``nan`` in --artificial is
  refused ('-' is the physical range); --standby and --artificial are refused where nothing
  would use them; the document names the standby joint.
- smm --targets: a target of the file that is unreachable is named by the file and line.
- ftw --help: its examples use the built-in planar3r and run.
"""

from __future__ import annotations

import json
import shlex

import pytest

import fault_tolerance as ft
from fault_tolerance.errors import FaultToleranceError, InputError
from fault_tolerance.manifolds.inputs import check_seeds
from fault_tolerance.paths.plan import check_spacing
from fault_tolerance.workspaces.limits import artificial_limits
from tests.helpers import expect_error, write

PATH = ("path", "planar3r", "--task", "planar-position", "--line", "-1.2,0.55", "1.75,0.55",
        "--stations", "21", "--no-progress")
FTW = ("ftw", "planar3r", "--task", "planar-position", "--no-progress")
LIM = "--artificial=-0.6:0.6,0.5:1.6,0.6:1.7"


@pytest.mark.parametrize("extra, match", [
    (["--seeds", "0"], "error: --seeds must be >= 1, got 0"),
    (["--seeds", "-3"], "error: --seeds must be >= 1, got -3"),
    (["--seed", "-1"], "error: --seed must be a whole number >= 0, got -1"),
    (["--spacing", "nan"], "error: --spacing must be a positive arc length (rad)"),
    (["--spacing", "inf"], "got inf"),
    (["--spacing", "0"], "(default a quarter of the largest joint step: 0.05), got 0"),
    (["--spacing", "-1"], "error: --spacing must be a positive arc length"),
    (["--spacing", "0.04", "--max-step", "0.4"], None),  # a valid spacing passes the checks
])
def test_path_seeds_and_spacing_are_checked_before_any_work(run_cli, extra, match):
    if match is None:  # the next check (--stations 1) shows the spacing was accepted
        expect_error(run_cli, *PATH, *extra, "--stations", "1", match="stations must be")
        return
    expect_error(run_cli, *PATH, *extra, match=match)


@pytest.mark.parametrize("command", [
    ("smm", "planar3r", "--task", "planar-position", "--target", "1.2,0.8", "--no-progress"),
    PATH,
])
def test_more_seeds_than_the_engine_draws_are_refused(run_cli, command):
    """Stop 40's audit: --seeds 1e400 (or 2e9) ended in the Sobol sampler's ValueError."""
    expect_error(run_cli, *command, "--seeds", "1e400", match=(
        "error: --seeds = about 10^400 is more than the 1,048,576 supported (per target; "
        "the engine draws up to 16 times as many)"))
    assert expect_error(run_cli, *command, "--seeds", "2000000").endswith(
        "use --seeds <= 1,048,576")


@pytest.mark.slow
def test_path_spacing_of_too_many_samples_is_refused(run_cli):
    line = expect_error(run_cli, *PATH, "--seeds", "8", "--spacing", "1e-300",
                        match="error: --spacing 1e-300 gives about")
    assert "the most is 5,000,000: give a --spacing of at least" in line


def test_plan_path_checks_its_arguments_in_the_library():
    arm = ft.load("planar3r", task="planar-position")
    path = ft.line_path(arm, [-1.2, 0.55], [1.75, 0.55], 5)
    for kwargs, match in [({"seeds": 0}, "seeds must be >= 1, got 0"),
                          ({"seeds": 2.5}, "seeds must be a whole number"),
                          ({"seed": -1}, "seed must be a whole number >= 0, got -1"),
                          ({"spacing": 0.0}, "spacing must be a positive arc length"),
                          ({"spacing": float("nan")}, "got nan"),
                          ({"spacing": "x"}, "got 'x'")]:
        with pytest.raises(InputError, match=match) as e:
            ft.plan_path(arm, path, **kwargs)
        assert isinstance(e.value, FaultToleranceError)
        assert e.value.parameter == next(iter(kwargs))
    assert check_spacing(None, 0.2) == 0.05  # None is the default: max_step / 4
    assert check_spacing(0.1, 0.2) == 0.1
    assert check_seeds(64, 0) == (64, 0)


@pytest.mark.parametrize("extra, match", [
    (["--seeds", "0"], "error: --seeds must be >= 1, got 0"),
    (["--seeds", "-2"], "error: --seeds must be >= 1, got -2"),
    (["--seed", "-1"], "error: --seed must be a whole number >= 0, got -1"),
])
def test_ftw_seeds_are_checked_for_every_method(run_cli, extra, match):
    for method in ("engine", "auto"):
        expect_error(run_cli, *FTW, LIM, "--method", method, "--resolution", "0.3", *extra,
                     match=match)


@pytest.mark.parametrize("extra", [(), ("--optimize-limits",)])
def test_ftw_starts_are_checked_whether_or_not_anything_is_optimized(run_cli, extra):
    """Stop 40's audit: --starts -1 passed without a word when nothing was optimized."""
    args = (*FTW, LIM) if not extra else (*FTW, *extra)
    assert expect_error(run_cli, *args, "--starts", "-1") == (
        "error: --starts must be a whole number >= 1, got -1")
    with pytest.raises(InputError, match="starts must be a whole number >= 1, got 0"):
        ft.ftw("planar3r", task="planar-position", starts=0)


def test_ftw_library_checks_seeds():
    with pytest.raises(InputError, match="seeds must be >= 1, got 0"):
        ft.ftw("planar3r", "-0.6:0.6,0.5:1.6,0.6:1.7", task="planar-position",
               method="engine", resolution=0.3, seeds=0)
    with pytest.raises(InputError, match="seed must be a whole number >= 0, got -1"):
        ft.ftw("planar3r", task="planar-position", seed=-1)


@pytest.mark.parametrize("locked, line", [
    ("nope=1", "error: --locked joint 'nope' is not a joint; joints: joint1, joint2, joint3"),
    ("jiont2=1", "error: --locked joint 'jiont2' is not a joint; did you mean 'joint2'?; "
     "joints: joint1, joint2, joint3"),
    ("joint1=1,1=0.5", "error: --locked joint joint1 is given twice; lock each joint once"),
    ("joint1=nan", "error: the lock value of joint1 must be a finite number, got 'nan'"),
    ("2=-inf", "error: the lock value of joint2 must be a finite number, got '-inf'"),
])
def test_ftw_locked_names_the_joints_and_refuses_non_finite_values(run_cli, locked, line):
    """Stop 40's audit: an unknown or repeated --locked joint was "not a joint (joint1,
    joint2, joint3, or a column index 0..2) or is given twice" (the command line numbers
    joints 1..n), and a NaN lock value "is outside its physical limits"."""
    assert expect_error(run_cli, *FTW, LIM, f"--locked={locked}") == line


@pytest.mark.parametrize("text", ["-1:nan,-1:1,-1:1", "nan:1,-1:1,-1:1", "-1:inf,-1:1,-1:1",
                                  "nan,-1:1,-1:1"])
def test_ftw_artificial_text_refuses_non_finite_values(run_cli, text):
    expect_error(run_cli, *FTW, f"--artificial={text}",
                 match="error: --artificial range 1 (joint1) must be a:b (finite numbers; "
                       "'-' keeps the joint's physical range)")


def test_ftw_artificial_dash_keeps_the_physical_range():
    arm = ft.load("planar3r", task="planar-position")
    lim = artificial_limits(arm, "-,-1:1,0.5:0.5")
    assert lim.tolist() == [[-3.141592653589793, 3.141592653589793], [-1.0, 1.0], [0.5, 0.5]]
    with pytest.raises(InputError, match="finite numbers"):
        artificial_limits(arm, "-1:nan,-1:1,-1:1")


@pytest.mark.parametrize("extra, match", [
    (["--standby", "7"], "got --standby 7"),
    (["--standby", "3", LIM], "with --design, or with --optimize-limits without --tasks"),
    (["--standby", "3", "--optimize-limits", "--tasks", "t.csv"], "got --standby 3"),
    ([LIM, "--optimize-limits"], "--artificial gives the artificial limits to evaluate, "
                                 "which --optimize-limits finds"),
    (["--limits", "l.csv", "--design"], "--limits gives the artificial limits to evaluate, "
                                        "which --design finds"),
])
def test_ftw_options_that_would_be_ignored_are_refused(run_cli, extra, match):
    line = expect_error(run_cli, *FTW, *extra, match=match)
    if "--standby" in extra:
        assert "applies when the FTW area is optimized" in line


def test_ftw_library_refuses_a_standby_joint_nothing_uses():
    with pytest.raises(InputError, match="standby .* applies when the FTW area is optimized"
                       ) as e:
        ft.ftw("planar3r", task="planar-position", standby=7)
    assert e.value.parameter == "standby"
    with pytest.raises(InputError, match="with tasks"):
        ft.ftw("planar3r", task="planar-position", optimize_limits=True, standby=3,
               tasks=[[1.5, 0.5]])
    with pytest.raises(InputError, match="not both"):
        ft.ftw("planar3r", "-1:1,-1:1,-1:1", task="planar-position", optimize_limits=True)


def test_standby_is_named_in_the_document():
    from fault_tolerance.workspaces.result import LimitOptimum, Optimization

    opt = Optimization(objective="area", optima=(), starts=1, evaluations=2, seconds=0.5,
                       reach=3.0, standby=2)
    d = opt.to_dict(("a", "b", "c"))
    assert d["standby"] == "c" and d["reach"] == 3.0 and d["objective"] == "area"
    assert Optimization("area", (), 1, 2, 0.5).to_dict(("a", "b", "c"))["standby"] is None
    assert LimitOptimum  # the optima's own dicts are unchanged


@pytest.mark.slow
def test_ftw_design_json_names_the_standby_joint(run_cli):
    code, out, err = run_cli(*FTW, "--design", "--standby", "3", "--starts", "1", "--json")
    assert code == 0, err
    opt = json.loads(out)["optimization"]
    assert opt["standby"] == "joint3" and opt["reach"] == pytest.approx(3.0)
    assert opt["optima"][0]["limits"][2][0] == opt["optima"][0]["limits"][2][1]


def test_smm_targets_file_names_the_unreachable_row(run_cli, tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("x,y\n1.5,0.7\n5,5\n")
    line = expect_error(run_cli, "smm", "planar3r", "--task", "planar-position", "--targets",
                        str(f), "--seeds", "8", "--quiet")
    assert line.startswith(f"error: {f}:3: target 2 (5,5) is unreachable: the closest the "
                           "tip came from 8 seeds is 4.07 away"), line
    assert "--target " not in line


def test_smm_targets_file_names_the_line_past_blank_and_comment_lines(run_cli, tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("x,y\n\n1.5,0.7\n# a comment\n3,0\n")
    line = expect_error(run_cli, "smm", "planar3r", "--task", "planar-position", "--targets",
                        str(f), "--seeds", "8", "--quiet")
    assert line.startswith(f"error: {f}:5: target 2 (3,0) is at a singular point"), line


def test_smm_single_target_keeps_its_flag(run_cli):
    expect_error(run_cli, "smm", "planar3r", "--task", "planar-position", "--target", "5,5",
                 "--seeds", "8", match="error: --target (5,5) is unreachable")


def _help_examples(run_cli) -> list[list[str]]:
    code, out, _ = run_cli("ftw", "--help")
    assert code == 0
    text = out.split("examples:")[1].split("\n\n")[0].replace("\\\n", " ")
    return [shlex.split(ln) for ln in text.splitlines() if ln.strip()]


def test_ftw_help_examples_use_shipped_robots(run_cli):
    examples = _help_examples(run_cli)
    commands = [e for e in examples if e[0] == "fault-tolerance"]
    assert len(commands) == 5
    assert [e[2] for e in commands] == ["planar3r"] * 4 + ["panda"]
    assert not any("tests/data" in w or w == "arm3.csv" for e in examples for w in e)
    # the task points file is written by the example before it
    assert examples[3][0] == "printf" and examples[3][-1] == "points.csv"


@pytest.mark.slow
def test_ftw_help_examples_run(run_cli, tmp_path, monkeypatch):
    """Every planar example, with 1 optimization start (the Panda one takes minutes)."""
    monkeypatch.chdir(tmp_path)
    examples = _help_examples(run_cli)
    (tmp_path / "points.csv").write_text(
        examples[3][1].encode().decode("unicode_escape"))  # what printf writes
    for argv in examples:
        if argv[0] != "fault-tolerance" or argv[2] == "panda":
            continue
        argv = argv[1:]
        if "--starts" in argv:
            del argv[argv.index("--starts"):argv.index("--starts") + 2]
        if "--optimize-limits" in argv or "--design" in argv:
            argv += ["--starts", "1"]
        code, out, err = run_cli(*argv, "--no-progress")
        assert code == 0, (argv, err)
        assert out.strip(), argv
    assert (tmp_path / "ftw.png").stat().st_size > 10_000


#: A planar arm R, R, P, R (a DH table): the planar task has r = 1.
MIXED_DH = ("alpha,a,theta,d,type,lower,upper\n0,1,0,0,R,,\n1.5707963267948966,1,0,0,R,,\n"
            "-1.5707963267948966,0,0,0.5,P,0,1\n0,1,0,0,R,,\n")

MIXED_RUNS = {
    "smm": ("smm", "{}", "--task", "planar", "--target", "1.6,0.66,0.3", "--seeds", "16",
            "--json"),
    "path": ("path", "{}", "--task", "planar", "--line", "1.6,0.66,0.3", "1.6,0.7,0.3",
             "--stations", "3", "--json", "--no-progress"),
    "map --optimize": ("map", "{}", "--task", "planar", "--optimize", "--orientation", "0.3",
                       "--voxel", "1", "--seeds", "4", "--samples", "300", "--json",
                       "--no-progress"),
}


@pytest.mark.slow
@pytest.mark.parametrize("command", list(MIXED_RUNS))
def test_mixed_units_warn_in_every_task_command(command, tmp_path, run_cli):
    """smm, path and map --optimize reported rho of a revolute/prismatic arm without the
    warning that analyze and map print, and smm and path took no --length-scale."""
    source = write(tmp_path, "rrpr.csv", MIXED_DH)
    argv = [a.format(source) for a in MIXED_RUNS[command]]
    unit = ft.load(source, task="planar").unit_warning()
    assert unit is not None
    code, out, err = run_cli(*argv)
    assert code == 0, err
    warning = f"warning: {unit}; choose it with --length-scale L\n"
    assert err.count("warning:") == 1 and warning in err
    code, analyzed, analyze_err = run_cli("analyze", source, "--task", "planar")
    assert warning in analyze_err  # the same line as analyze's
    code, scaled, err = run_cli(*argv, "--length-scale", "0.1")
    assert code == 0, err
    assert "warning:" not in err and "the given --length-scale: 0.1 m per radian" in err
    assert scaled != out  # rho in units of 0.1 m per radian
    # the JSON of smm and path said nothing of the length scale its rho depends on
    assert json.loads(out)["length_scale"] == 1.0
    assert json.loads(scaled)["length_scale"] == 0.1


#: What a constant Jacobian can do instead, in the messages of the task commands.
INSTEAD = ("a serial arm (a URDF, a DH table or a robot name); the rho of a strut table or a "
           "Jacobian is the same at every pose: analyze gives it")


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (("smm", "table1-gsp7", "--target", "0,0,1,0,0,0"),
         "table1-gsp7 (struts) has a constant Jacobian: it has no task coordinates to reach; "
         "targets, paths and self-motions need "),
        (("path", "table1-gsp7", "--line", "0,0,1,0,0,0", "0,0,1.1,0,0,0"),
         "table1-gsp7 (struts) has a constant Jacobian: it has no task coordinates to reach; "
         "targets, paths and self-motions need "),
        (("map", "table1-gsp7", "--optimize", "--voxel", "0.5"),
         "table1-gsp7 (struts) has a constant Jacobian and no tip position: no cells to map; "
         "the per-point optimal map needs "),
    ],
)
def test_strut_tables_in_task_commands_say_what_would_work(argv, start, run_cli):
    """smm and path said only "no task coordinates"; map --optimize blamed --task position,
    a flag the user had not given."""
    line = expect_error(run_cli, *argv)
    assert line.startswith(f"error: {start}") and line.endswith(INSTEAD)
    assert "--task" not in line


def test_optimal_map_of_a_strut_table_says_what_would_work():
    with pytest.raises(InputError) as info:
        ft.optimal_map("table1-gsp7", cell=0.5)
    assert str(info.value).endswith(f"the per-point optimal map needs {INSTEAD}")


def test_compare_says_how_to_compare_planar_arms(run_cli):
    line = expect_error(run_cli, "compare", "planar4r", "table2-7r", "--samples", "300")
    assert line == (
        "error: not redundant: 4 joints for a 6-dimensional task (need n > m); rho is 0 for "
        "any failure; planar4r: compare needs robots redundant in the spatial task (4 joints, "
        "m = 6); to compare planar arms, map each in its task: map planar4r --task planar "
        "--optimize --orientation THETA (or --task planar-position; "
        "ft.optimal_map(..., task='planar'))")
