"""Bad input found by the audit: one ``error:`` line naming the flag, or a ``warning:``."""

from __future__ import annotations

import json
import re
import shlex

import pytest

import fault_tolerance as ft
from fault_tolerance.cli.rank import EPILOG


def _one_error(code: int, out: str, err: str) -> str:
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def test_pareto_of_one_measure_twice_is_refused(run_cli):
    line = _one_error(*run_cli("rank", "eq11-jacobian", "--orders", "3", "--samples", "8",
                               "--pareto", "rho1_mean,rho1_mean", "--no-progress"))
    assert line == ("error: --pareto needs two different measures, got 'rho1_mean' twice; "
                    "e.g. pre_smin_mean,post_smin_mean")
    with pytest.raises(ft.FaultToleranceError, match="two different measures"):
        ft.rank("eq11-jacobian", orders=2, samples=8, pareto=("pre_w_mean", "pre_w_mean"))


@pytest.mark.parametrize("cell", ["0", "nan", "-0.1"])
def test_compare_cell_errors_name_the_flag(run_cli, cell):
    line = _one_error(*run_cli("compare", "table2-7r", "table4-8r", f"--cell={cell}",
                               "--samples", "16", "--no-progress"))
    assert line.startswith("error: --cell must be a positive size in metres, got ")
    assert "voxel" not in line


@pytest.mark.parametrize("joints", ["joint1,joint1", "joint1,nosuch", "joint2"])
def test_joints_on_a_table_is_one_clear_error(run_cli, joints):
    line = _one_error(*run_cli("analyze", "table2-7r", "--joints", joints))
    assert line == ("error: --joints applies to URDF robots only; table2-7r.csv is a table, "
                    "analyzed with every joint it lists (joint1, joint2, joint3, joint4, "
                    "joint5, joint6, joint7): leave --joints out")


def test_joints_on_a_table_in_python():
    with pytest.raises(ft.FaultToleranceError, match=r"^joints applies to URDF robots only"):
        ft.load("table2-7r", joints=["joint1", "nosuch"])
    assert ft.load("table2-7r", joints=[f"joint{k}" for k in range(1, 8)]).n == 7


@pytest.mark.parametrize("command", [("analyze", "table2-7r"), ("robots",),
                                     ("robots", "--json")])
def test_missing_robots_directory_is_an_error(run_cli, monkeypatch, tmp_path, command):
    missing = tmp_path / "nonexist"
    monkeypatch.setenv("FAULT_TOLERANCE_ROBOTS", str(missing))
    line = _one_error(*run_cli(*command))
    assert line.startswith(f"error: $FAULT_TOLERANCE_ROBOTS names the directory "
                           f"{str(missing)!r}, which does not exist; point it at a directory")


def test_robots_directory_that_is_a_file_is_an_error(run_cli, monkeypatch, tmp_path):
    f = tmp_path / "robots.csv"
    f.write_text("x\n")
    monkeypatch.setenv("FAULT_TOLERANCE_ROBOTS", str(f))
    line = _one_error(*run_cli("robots"))
    assert "which is not a directory" in line


def test_robots_directory_of_the_variable_is_used(run_cli, monkeypatch, tmp_path):
    from fault_tolerance.robot.loaders.builtin import PACKAGE_ROBOTS

    (tmp_path / "mine.csv").write_text((PACKAGE_ROBOTS / "table2-7r.csv").read_text())
    monkeypatch.setenv("FAULT_TOLERANCE_ROBOTS", str(tmp_path))
    code, out, err = run_cli("robots", "--json")
    assert code == 0, err
    assert list(json.loads(out)["builtin"]) == ["mine"]
    assert ft.load("mine").joint_names == ft.load(str(PACKAGE_ROBOTS / "table2-7r.csv")).joint_names


def test_view_worst_beyond_redundancy_warns(run_cli, tmp_path):
    html = tmp_path / "w.html"
    code, out, err = run_cli("view", "table2-7r", "--worst", "2", "--html", str(html))
    assert code == 0 and html.read_text().lstrip().startswith("<!DOCTYPE html")
    warnings = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert warnings == ["warning: every set of 2 joints has rho = 0 (f = 2 > r = n - m = 1): "
                        "the red set is only one of them, not a worst case; give --worst <= 1"]


def test_view_worst_within_redundancy_does_not_warn(run_cli, tmp_path):
    html = tmp_path / "w.html"
    code, out, err = run_cli("view", "table2-7r", "--worst", "1", "--html", str(html))
    assert code == 0 and "warning:" not in err
    assert "worst case of 1 failure: joint6, rho = 0.3775" in err


def test_view_joint_failed_twice_is_refused(run_cli, tmp_path):
    html = tmp_path / "w.html"
    line = _one_error(*run_cli("view", "table2-7r", "--failed", "joint1,joint3,joint1",
                               "--html", str(html)))
    assert line == "error: --failed names joint1 more than once; give each failed joint once"
    assert not html.exists()


def _help_commands() -> list[list[str]]:
    lines = [ln.split("#")[0].strip() for ln in EPILOG.splitlines()]
    return [shlex.split(ln)[1:] for ln in lines if ln.startswith("fault-tolerance ")]


def test_rank_help_views_a_table_its_dh_out_dir_example_writes():
    cmds = _help_commands()
    (writer,) = [c for c in cmds if "--dh-out-dir" in c]
    (viewer,) = [c for c in cmds if c[0] == "view"]
    d = writer[writer.index("--dh-out-dir") + 1].rstrip("/")
    assert re.fullmatch(rf"{re.escape(d)}/rank01-cand\d{{4}}\.csv", viewer[1])


@pytest.mark.slow
def test_rank_help_dh_out_dir_example_writes_the_viewed_table(run_cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cmds = _help_commands()
    (writer,) = [c for c in cmds if "--dh-out-dir" in c]
    (viewer,) = [c for c in cmds if c[0] == "view"]
    code, _, err = run_cli(*writer, "--no-progress")
    assert code == 0, err
    html = viewer[viewer.index("--html") + 1]
    code, _, err = run_cli(*viewer)
    assert code == 0, err
    assert (tmp_path / html).read_text().lstrip().startswith("<!DOCTYPE html")
