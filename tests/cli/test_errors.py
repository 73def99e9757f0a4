"""Bad input: one 'error:' line on stderr, exit code 2, no traceback, no half-written file."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from tests.cli.robot_files import ARM7, chain_urdf
from tests.helpers import DATA, expect_error, write

DH_OK = "alpha,a,theta,d\n1.5,0.3,0,0.1\n-1.5,0.2,0,0\n1.5,0.1,0,0.2\n0,0.1,0,0\n"


def test_missing_file_and_unknown_robot(run_cli):
    expect_error(run_cli, "analyze", "no/such/arm.urdf", match="file not found")
    line = expect_error(run_cli, "analyze", "pandaa", match="unknown robot")
    assert "table2-7r" in line and "panda" in line  # lists the choices


def test_malformed_and_truncated_urdf(run_cli, tmp_path):
    expect_error(run_cli, "analyze", str(DATA / "truncated.urdf"), match="not a valid URDF")
    bad = write(tmp_path, "bad.urdf", "<robot name='x'><link name='a'/><joint name='j' "
                "type='revolute'><parent link='a'/><child link='missing'/></joint></robot>")
    expect_error(run_cli, "analyze", bad, match="not a valid URDF")


def test_empty_and_binary_robot_files_say_so(run_cli, tmp_path):
    """urdfdom's codes and the codec's message were the whole explanation."""
    noise = bytes([0x00, 0x13, 0x7f, 0xb1, 0xfe, 0x41])
    empty = write(tmp_path, "empty.urdf", "")
    assert expect_error(run_cli, "analyze", empty) == (
        f"error: {empty!r} is empty; a URDF is XML text in UTF-8 with a <robot> root element")
    line = expect_error(run_cli, "analyze", write(tmp_path, "bin.urdf", noise, "wb"),
                        match="bin.urdf' is not a UTF-8 XML text file (byte 3 is 0xb1")
    assert "model.cpp" not in line and "XML_ERROR" not in line
    table = write(tmp_path, "bin.csv", noise, "wb")
    assert expect_error(run_cli, "analyze", table) == (
        f"error: cannot read {table!r}: it is not a UTF-8 text table (byte 3 is 0xb1: binary "
        "data or another encoding); save it as comma-separated text in UTF-8")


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
        # stop 40's audit: the repeated name was not named (the struts' check names it)
        ("name,alpha,a,theta,d\nj,1,0,0,0\nk,1,0,0,0\nj,1,0,0,0\n",
         "table.csv:4: joint names in column 'name' must be distinct: 'j' is on lines 2 and 4"),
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


def test_a_tall_jacobian_table_suggests_transpose_and_a_dh_header(run_cli, tmp_path):
    """Stop 40's audit: a J^T file read without --transpose, and a DH table without its
    header (a plain matrix), were "not redundant" and nothing more."""
    rows = "\n".join(",".join("1" if c == r or r == 6 else "0" for c in range(6))
                     for r in range(7))
    path = write(tmp_path, "jt.csv", rows + "\n")
    assert expect_error(run_cli, "analyze", path).endswith(
        "rho is 0 for any failure; the matrix has 7 rows and 6 columns (one per joint); if the "
        "file stores J^T (one row per joint), read it with --transpose; a table without a "
        "header row is a Jacobian (a DH table needs the header alpha,a,theta,d, a strut table "
        "nx,ny,nz,rx,ry,rz)")
    code, out, err = run_cli("analyze", path, "--transpose", "--json")
    assert code == 0, err
    assert json.loads(out)["n"] == 7
    with pytest.raises(ft.NotRedundantError, match="read it with transpose;") as e:
        ft.analyze_mechanism(ft.load(path))
    assert e.value.parameter == "transpose"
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
    # a subprocess: the point is the process's own stderr and exit status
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
    # a subprocess: the point is an interpreter started with -O (asserts stripped)
    out = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "InternalError"


# ------------------------------------------------------------------ one degree of freedom
ONE_JOINT_URDF = (
    "<robot name='one'><link name='base'/><link name='l1'/><joint name='j1' type='revolute'>"
    "<parent link='base'/><child link='l1'/><axis xyz='0 0 1'/>"
    "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
)


def test_one_dof_models_are_not_redundant_not_an_index_error(run_cli, tmp_path):
    dh = write(tmp_path, "one.csv", "alpha,a,theta,d\n0,1,0,0\n")
    urdf = write(tmp_path, "one.urdf", ONE_JOINT_URDF)
    for src in (dh, urdf):
        line = expect_error(run_cli, "analyze", src, match="not redundant: 1 joint for a")
        assert "planar" not in line  # a 1-joint arm is not helped by the planar task
        J = ft.load(src).jacobian()
        assert J.shape == (6, 1) and abs(J[5, 0]) == pytest.approx(1.0)


# ------------------------------------------------------------------ clear errors
def test_complex_matrix_fractional_index_and_nonfinite_tolerance(run_cli):
    J = np.random.default_rng(2).standard_normal((6, 7))
    with pytest.raises(ft.InputError, match="must be real"):
        ft.analyze(J + 1j)
    with pytest.raises(ft.InputError, match="whole-number column indices"):
        ft.relative_manipulability(J, 1.5)
    with pytest.raises(ft.InputError, match="whole-number column indices"):
        ft.relative_manipulability(J, [0, 2.5])
    with pytest.raises(ft.InputError, match="max_failures must be a whole number"):
        ft.analyze(J, max_failures=1.5)
    for tol in (np.inf, np.nan, -1.0):
        with pytest.raises(ft.InputError, match="tolerance must be a finite number"):
            ft.analyze(J, tolerance=tol)
    expect_error(run_cli, "analyze", "table2-7r", "--tolerance", "inf",
                 match="--tolerance must be a finite number >= 0, got inf")
    expect_error(run_cli, "analyze", "table2-7r", "--failures", "1.5",
                 match="expected a whole number")
    expect_error(run_cli, "search", "table2-7r", "--level-tolerance", "inf",
                 match="--level-tolerance must be a positive number")


def test_urdf_lower_limit_above_upper(run_cli, tmp_path):
    path = write(tmp_path, "lim.urdf", chain_urdf(limits3=("1", "-1")))
    expect_error(run_cli, "analyze", path, "--task", "planar",
                 match="joint 'j3' has lower limit 1 >= upper limit -1")
    same = write(tmp_path, "same.urdf", chain_urdf(limits3=("0.5", "0.5")))
    expect_error(run_cli, "analyze", same, "--task", "planar", match="lower limit 0.5 >=")


@pytest.mark.parametrize("lower, upper", [("1", "-1"), ("0.5", "0.5")])
def test_dh_lower_limit_not_below_upper(run_cli, tmp_path, lower, upper):
    """A DH table, like a URDF, needs lower < upper (equal limits are not "no limit")."""
    rows = ARM7.splitlines()
    body = [rows[0] + ",lower,upper"] + [r + ",-3,3" for r in rows[1:]]
    body[3] = rows[3] + f",{lower},{upper}"
    path = write(tmp_path, "lim.csv", "\n".join(body) + "\n")
    expect_error(run_cli, "analyze", path, match=f"lim.csv:4: lower limit {lower} is not below")


def test_zero_joint_axis_is_a_model_error(run_cli, tmp_path):
    path = write(tmp_path, "zero.urdf", chain_urdf(axis2="0 0 0"))
    expect_error(run_cli, "analyze", path, "--task", "planar",
                 match="joint 'j2' has a zero axis")
    with pytest.raises(ft.ModelError):
        ft.load(path, task="planar")


def test_nan_member_gives_nan_for_that_member_only():
    Js = np.random.default_rng(3).standard_normal((4, 6, 8))
    ref = ft.worst_case_batch(Js, 2)
    bad = Js.copy()
    bad[1, 2, 3] = np.nan
    bad[3, 0, 0] = np.inf
    got = ft.worst_case_batch(bad, 2)
    assert np.isnan(got[1]) and np.isnan(got[3])
    np.testing.assert_array_equal(got[[0, 2]], ref[[0, 2]])


# ------------------------------------------------------------------ misleading messages
@pytest.mark.parametrize(
    "make, match",
    [
        (lambda d: (d / "adir.csv").mkdir() or d / "adir.csv", "it is a directory"),
        (lambda d: Path("/dev/null"), "not a regular file (a device"),
        (lambda d: os.symlink(d / "l.csv", d / "l.csv") or d / "l.csv", "symlink loop"),
        (lambda d: os.symlink(d / "gone", d / "b.csv") or d / "b.csv", "broken symlink"),
    ],
)
def test_what_is_not_a_file_is_not_called_missing(run_cli, tmp_path, make, match):
    line = expect_error(run_cli, "analyze", str(make(tmp_path)), match=match)
    assert "not found" not in line


def test_unreadable_urdf_is_not_missing(run_cli, tmp_path, monkeypatch):
    path = write(tmp_path, "arm.urdf", chain_urdf())
    monkeypatch.setattr(os, "access", lambda p, mode: False)
    line = expect_error(run_cli, "analyze", path, match="permission denied")
    assert "not found" not in line and "does not exist" not in line


def test_csv_with_byte_order_mark_loads(tmp_path):
    plain = ft.load(write(tmp_path, "plain.csv", ARM7))
    bom = ft.load(write(tmp_path, "bom.csv", b"\xef\xbb\xbf" + ARM7.encode(), mode="wb"))
    q = np.linspace(0.1, 0.7, 7)
    np.testing.assert_array_equal(bom.jacobian(q), plain.jacobian(q))


@pytest.mark.parametrize("sep, name", [(";", "semicolons"), ("\t", "tabs")])
def test_other_separators_are_named(run_cli, tmp_path, sep, name):
    path = write(tmp_path, "t.csv", ARM7.replace(",", sep))
    expect_error(run_cli, "analyze", path, match=f"separated by {name}")
    mat = write(tmp_path, "m.csv", "1;2;3\n4;5;6\n".replace(";", sep))
    expect_error(run_cli, "analyze", mat, match=f"separated by {name}")


@pytest.mark.parametrize("text, cell, where", [
    ("1+1j,0,0,0,0,0,0\n0,1,0,0,0,0,0\n", "1+1j", "m.csv:1:"),      # first row: not a header
    ("1,0,0,0,0,0,0\n0,(1+2j),0,0,0,0,0\n", "(1+2j)", "m.csv:2:"),
    ("alpha,a,theta,d\n0,0.1,2j,0\n", "2j", "m.csv:2:"),
])
def test_complex_entries_are_named_as_complex(run_cli, tmp_path, text, cell, where):
    path = write(tmp_path, "m.csv", text)
    line = expect_error(run_cli, "analyze", path, match=f"complex value {cell!r}")
    assert where in line and "must be real" in line
    with pytest.raises(ft.TableFormatError, match="must be real numbers"):
        ft.load(path)


def test_a_column_named_j_is_a_name_not_the_complex_unit(tmp_path):
    from fault_tolerance.robot.loaders.table import is_complex, read_csv

    assert read_csv(write(tmp_path, "t.csv", "j,k\n1,2\n")).header == ("j", "k")
    assert not is_complex("j") and is_complex("3j") and not is_complex("3")


def test_file_named_like_a_robot_says_which_was_used(tmp_path, monkeypatch, run_cli):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "table2-7r").write_text("not a robot")
    code, out, err = run_cli("analyze", "table2-7r", "--json")
    assert code == 0
    assert err.strip() == (f"warning: 'table2-7r' is a robot name and also a file in "
                           f"{str(tmp_path)!r}; using the robot (give ./table2-7r or a full "
                           "path for the file)")
    assert json.loads(out)["n"] == 7
    expect_error(run_cli, "analyze", "./table2-7r", match="unknown file type")


def test_negative_infinity_in_q_parses_as_a_value(run_cli):
    expect_error(run_cli, "analyze", "table2-7r", "--q", "-inf",
                 match="--q must be finite numbers, got '-inf'")
    expect_error(run_cli, "analyze", "table2-7r", "--q", "-inf,0,0,0,0,0,0",
                 match="--q must be finite")


def test_search_q_is_the_first_start_not_quiet(run_cli):
    code, out, err = run_cli("search", "table2-7r", "--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
                             "--starts", "1", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["starts"] == 1
    expect_error(run_cli, "search", "table2-7r", "--q", "0,0", match="2 values")
    expect_error(run_cli, "search", "table2-7r", "--qu", match="unrecognized arguments: --qu")


def test_runtime_warnings_never_reach_stderr(run_cli, tmp_path):
    # a Jacobian with huge and tiny entries: numpy would warn about overflow/invalid values
    J = np.array([[1e300, 1e300, 0, 0], [0, 1e-300, 1e300, 1e300]])
    path = tmp_path / "j.csv"
    np.savetxt(path, J, delimiter=",")
    code, out, err = run_cli("analyze", str(path))
    assert "RuntimeWarning" not in err and "warn" not in err.lower()
