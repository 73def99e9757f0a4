"""Bad input: one 'error:' line on stderr, exit code 2, no traceback, no half-written file."""

import subprocess
import sys

import numpy as np
import pytest

import fault_tolerance as ft
from tests.helpers import DATA

DH_OK = "alpha,a,theta,d\n1.5,0.3,0,0.1\n-1.5,0.2,0,0\n1.5,0.1,0,0.2\n0,0.1,0,0\n"


def expect_error(run_cli, *argv, match=None):
    code, out, err = run_cli(*argv)
    assert code == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and out == ""
    if match:
        assert match in lines[0], lines[0]
    return lines[0]


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_missing_file_and_unknown_robot(run_cli):
    expect_error(run_cli, "analyze", "no/such/arm.urdf", match="file not found")
    line = expect_error(run_cli, "analyze", "pandaa", match="unknown robot")
    assert "table2-7r" in line and "panda" in line  # lists the choices


def test_malformed_and_truncated_urdf(run_cli, tmp_path):
    expect_error(run_cli, "analyze", str(DATA / "truncated.urdf"), match="not a valid URDF")
    bad = write(tmp_path, "bad.urdf", "<robot name='x'><link name='a'/><joint name='j' "
                "type='revolute'><parent link='a'/><child link='missing'/></joint></robot>")
    expect_error(run_cli, "analyze", bad, match="not a valid URDF")


def test_unknown_tip_and_joint(run_cli):
    line = expect_error(run_cli, "analyze", "panda", "--tip", "nope", match="unknown frame 'nope'")
    assert "panda_hand_tcp" in line
    line = expect_error(run_cli, "analyze", "panda", "--joints", "panda_joint1,elbow",
                        match="unknown joint 'elbow'")
    assert "panda_joint4" in line


@pytest.mark.parametrize(
    "text, match",
    [
        ("alpha,a,d\n1,2,3\n", "missing column theta"),
        ("alpha,a,theta,d\n1,x,0,0\n", "non-numeric value 'x' in column 'a'"),
        ("alpha,a,theta,d\n1,nan,0,0\n", "not finite"),
        ("alpha,a,theta,d\n1,inf,0,0\n", "not finite"),
        ("# convention: standard\nalpha,a,theta,d\n", "no data rows"),
        ("", "no data rows"),
        ("alpha,a,theta,d\n1,2,3,4\n1,2,3\n", "ragged row"),
        ("alpha,a,theta,d,type\n1,2,3,4,Q\n", "joint type"),
        ("# convention: weird\nalpha,a,theta,d\n1,2,3,4\n", "unknown convention"),
        ("nx,ny,nz,rx,ry\n0,0,1,0,0\n", "missing column rz"),
        ("nx,ny,nz,rx,ry,rz\n0,0,1,0,0,abc\n", "non-numeric"),
        ("nx,ny,nz,rx,ry,rz\n0,0,1,0,0,nan\n", "not finite"),
        ("nx,ny,nz,rx,ry,rz\n0,0,2,0,0,0\n", "unit vector"),
        ("nx,ny,nz,rx,ry,rz\n0,0,1,0,0,0\n1,0,0\n", "ragged row"),
        ("foo,bar\n1,2\n", "unrecognized columns"),
        ("1,2,3\n4,x,6\n", "non-numeric"),
    ],
)
def test_bad_tables(run_cli, tmp_path, text, match):
    path = write(tmp_path, "table.csv", text)
    expect_error(run_cli, "analyze", path, match=match)


def test_bad_q(run_cli):
    line = expect_error(run_cli, "analyze", "panda", "--q", "0,0,0", match="3 values")
    assert "7 joints" in line and "panda_joint7" in line
    expect_error(run_cli, "analyze", "panda", "--q", "0,a,0,0,0,0,0", match="numbers")
    expect_error(run_cli, "analyze", "panda", "--q", "0,nan,0,0,0,0,0", match="finite")


def test_failures_below_one(run_cli):
    expect_error(run_cli, "analyze", "table2-7r", "--failures", "0", match="--failures")


def test_singular_configuration(run_cli):
    line = expect_error(run_cli, "analyze", "xarm7", "--q", "0,0,0,0,0,0,0",
                        match="singular configuration")
    assert "rank 5 < 6" in line and "smallest singular values" in line


def test_planar_arm_analyzed_spatially_suggests_planar(run_cli, tmp_path):
    rows = "\n".join("0,0.5,0,0" for _ in range(7))
    path = write(tmp_path, "planar7.csv", "alpha,a,theta,d\n" + rows + "\n")
    line = expect_error(run_cli, "analyze", path, "--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
                        match="singular configuration")
    assert "--task planar" in line
    code, out, _ = run_cli("analyze", path, "--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
                           "--task", "planar")
    assert code == 0


def test_not_redundant(run_cli):
    expect_error(run_cli, "analyze", "ur5", match="not redundant: 6 joints")
    path = DATA / "planar4_continuous.urdf"
    expect_error(run_cli, "analyze", str(path), match="try --task planar")


def test_bad_usage(run_cli):
    expect_error(run_cli, "analyze", "table2-7r", "--task", "diagonal", match="invalid choice")
    expect_error(run_cli, "nosuchcommand", match="invalid choice")
    expect_error(run_cli, "analyze", "table1-gsp7", "--task", "position", match="kinematic")


def test_plot_in_missing_directory_leaves_nothing(run_cli, tmp_path):
    target = tmp_path / "nope" / "x.png"
    expect_error(run_cli, "analyze", "table2-7r", "--plot", str(target), match="does not exist")
    assert not target.parent.exists()
    expect_error(run_cli, "analyze", "table2-7r", "--plot", str(tmp_path / "x.txt"),
                 match=".png")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_no_traceback_from_real_process(tmp_path):
    res = subprocess.run([sys.executable, "-m", "fault_tolerance", "analyze", "pandaa"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and res.stderr.startswith("error: ")
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_library_errors_derive_from_root():
    for exc in (ft.InputError, ft.SourceNotFound, ft.FrameNotFound, ft.JointNotFound,
                ft.TableFormatError, ft.ModelError, ft.ConfigurationError,
                ft.SingularConfigurationError, ft.NotRedundantError, ft.SearchError,
                ft.DesignError, ft.ViewerError):
        assert issubclass(exc, ft.FaultToleranceError)
    with pytest.raises(ft.ConfigurationError) as e:
        ft.load("table2-7r").jacobian([0.0] * 6)
    assert e.value.expected == tuple(f"joint{i}" for i in range(1, 8))
    with pytest.raises(ft.FaultToleranceError):
        ft.load("table2-7r").jacobian(np.full(7, np.inf))


def test_internal_invariants_raise_under_python_O_too():
    from fault_tolerance.core.invariant import InternalError, present

    assert present(3, "x") == 3
    with pytest.raises(InternalError, match="internal invariant broken: x"):
        present(None, "x")
    assert issubclass(InternalError, ft.FaultToleranceError)
    code = ("from fault_tolerance.core.invariant import present\n"
            "try:\n    present(None, 'w')\nexcept Exception as e:\n    print(type(e).__name__)")
    out = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "InternalError"
