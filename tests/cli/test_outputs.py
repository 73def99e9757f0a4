"""Never a traceback, never a lost file (issue 8, section 2).

Each case: one ``error:`` line on stderr, exit code 2 (130 for Ctrl-C), no traceback, and
every existing output file left as it was.
"""

import errno
import io
import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.io import files as outputs
from tests.helpers import ROOT, expect_error

CLI = [sys.executable, "-m", "fault_tolerance"]
ARM7 = ("alpha,a,theta,d\n1.5708,0,0,0.3\n-1.5708,0,0,0\n1.5708,0,0,0.4\n-1.5708,0,0,0\n"
        "1.5708,0,0,0.3\n-1.5708,0,0,0\n0,0,0,0.1\n")
ONE_JOINT_URDF = (
    "<robot name='one'><link name='base'/><link name='l1'/><joint name='j1' type='revolute'>"
    "<parent link='base'/><child link='l1'/><axis xyz='0 0 1'/>"
    "<limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
)


def chain_urdf(axis2="0 0 1", limits3=("-1", "1"), name="arm", joint="j"):
    """A 4-joint planar chain; joint 2's axis and joint 3's limits can be set."""
    joints = []
    for k in range(1, 5):
        axis = axis2 if k == 2 else "0 0 1"
        lo, hi = limits3 if k == 3 else ("-1", "1")
        joints.append(
            f"<joint name='{joint}{k}' type='revolute'><parent link='l{k - 1}'/>"
            f"<child link='l{k}'/><origin xyz='{0 if k == 1 else 1} 0 0'/><axis xyz='{axis}'/>"
            f"<limit lower='{lo}' upper='{hi}' effort='1' velocity='1'/></joint>")
    links = "".join(f"<link name='l{k}'/>" for k in range(5))
    return f"<robot name='{name}'>{links}{''.join(joints)}</robot>"


def write(tmp_path, name, text, mode="w"):
    p = tmp_path / name
    if mode == "wb":
        p.write_bytes(text)
    else:
        p.write_text(text)
    return str(p)


def run(*argv, env=None, **kw):
    full_env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([*CLI, *argv], capture_output=True, env=full_env, timeout=180,
                          cwd=kw.pop("cwd", None), **kw)


# ------------------------------------------------------------------ one degree of freedom
def test_one_dof_models_are_not_redundant_not_an_index_error(run_cli, tmp_path):
    dh = write(tmp_path, "one.csv", "alpha,a,theta,d\n0,1,0,0\n")
    urdf = write(tmp_path, "one.urdf", ONE_JOINT_URDF)
    for src in (dh, urdf):
        line = expect_error(run_cli, "analyze", src, match="not redundant: 1 joint for a")
        assert "planar" not in line  # a 1-joint arm is not helped by the planar task
        J = ft.load(src).jacobian()
        assert J.shape == (6, 1) and abs(J[5, 0]) == pytest.approx(1.0)


# ------------------------------------------------------------------ unwritable outputs
@pytest.mark.parametrize(
    "target, match",
    [
        ("/proc/x.png", "does not accept new files"),
        ("/proc/self/x.png", "does not accept new files"),
        ("/dev/full", "it is not a regular file (a device)"),
        ("{tmp}/full.png", "it is a symlink to '/dev/full', which is not a regular file (a "
                           "device)"),
        ("{tmp}/x.txt", "the name must end with .png or .pdf or .svg"),
        ("{tmp}/nodir/x.png", "does not exist"),
        ("{tmp}", "it is a directory"),
        ("{tmp}/dir.png", "it is a directory"),
        ("{tmp}/loop.png", "symlink loop"),
    ],
)
def test_unwritable_plot_fails_before_work(run_cli, tmp_path, target, match):
    (tmp_path / "dir.png").mkdir()
    os.symlink(tmp_path / "loop.png", tmp_path / "loop.png")
    os.symlink("/dev/full", tmp_path / "full.png")
    expect_error(run_cli, "analyze", "table2-7r", "--plot", target.format(tmp=tmp_path),
                 match=match)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_read_only_directory(run_cli, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    expect_error(run_cli, "analyze", "table2-7r", "--plot", str(ro / "x.png"),
                 match="does not accept new files")


def test_read_only_file_system_is_checked_by_a_probe(monkeypatch, tmp_path):
    def refuse(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(outputs.tempfile, "mkstemp", refuse)
    with pytest.raises(ft.InputError, match="does not accept new files.*Read-only"):
        outputs.check_output_path(tmp_path / "x.png", outputs.FIGURE_SUFFIXES)


def test_search_checks_html_before_searching(run_cli, tmp_path):
    expect_error(run_cli, "search", "panda", "--html", str(tmp_path / "no" / "x.html"),
                 match="does not exist")
    expect_error(run_cli, "search", "panda", "--html", "/proc/x.html",
                 match="does not accept new files")
    assert not (tmp_path / "no").exists()


@pytest.mark.slow
def test_full_device_leaves_every_output_as_it_was(run_cli, tmp_path, monkeypatch):
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.png"
    for p in (a, b, c):
        p.write_text("old")
    real = outputs._stage

    def stage(target, write):
        if target.suffix == ".png":
            raise outputs.OutputError(target, os.strerror(errno.ENOSPC))
        return real(target, write)

    monkeypatch.setattr(outputs, "_stage", stage)
    expect_error(run_cli, "design", "--n", "7", "--synthesis-starts", "1", "--dh-out", str(a),
                 "--struts-out", str(b), "--plot", str(c), match="No space left on device")
    assert [p.read_text() for p in (a, b, c)] == ["old"] * 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv", "c.png"]


def test_disk_full_while_writing_removes_the_temporary_file(tmp_path):
    def write(tmp):
        raise OSError(errno.ENOSPC, "No space left on device")

    target = tmp_path / "x.csv"
    target.write_text("old")
    batch = outputs.OutputBatch([("table", target, (".csv",))])
    with pytest.raises(outputs.OutputError, match="No space left"):
        batch.stage("table", write)
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


def test_two_options_naming_the_same_file(run_cli, tmp_path):
    same = tmp_path / "a.csv"
    expect_error(run_cli, "design", "--n", "7", "--dh-out", str(same), "--struts-out",
                 str(tmp_path / "." / "a.csv"), match="--dh-out and --struts-out name the same")
    assert not same.exists()


def test_a_symlink_to_a_device_is_named_a_device(run_cli, tmp_path):
    os.symlink("/dev/full", tmp_path / "full.csv")
    expect_error(run_cli, "design", "--n", "7", "--dh-out", str(tmp_path / "full.csv"),
                 match="it is a symlink to '/dev/full', which is not a regular file (a device)")
    assert os.readlink(tmp_path / "full.csv") == "/dev/full"


class FullDevice(io.StringIO):
    """stdout on /dev/full (writes are buffered, the flush fails) or a pipe closed by the
    reader (``| head -c0``)."""

    def __init__(self, error):
        super().__init__()
        self.error = error

    def flush(self):
        raise self.error


FULL = OSError(errno.ENOSPC, "No space left on device")
CLOSED = BrokenPipeError(errno.EPIPE, "Broken pipe")


@pytest.mark.parametrize(
    "argv, name, error, match",
    [
        (("design", "--n", "7", "--synthesis-starts", "1", "--dh-out"), "d.csv", FULL,
         "error: cannot write the output to stdout: No space left on device; not written "
         "(left as it was): "),
        (("design", "--n", "7", "--synthesis-starts", "1", "--json", "--dh-out"), "d.csv",
         CLOSED, "error: stdout was closed before the output was complete (broken pipe); not "
         "written (left as it was): "),
        pytest.param(
            ("search", "table2-7r", "--starts", "2", "--failures", "1", "--quiet", "--explore",
             "0", "--screen", "0", "--robust-radius", "0", "--html"), "s.html", FULL,
            "error: cannot write the output to stdout: No space left on device; not written",
            marks=pytest.mark.slow),
    ],
    ids=["design-full", "design-json-head-c0", "search-html-full"],
)
def test_stdout_that_fails_leaves_every_output_file_as_it_was(
        run_cli, tmp_path, monkeypatch, argv, name, error, match):
    target = tmp_path / name
    target.write_text("old")
    monkeypatch.setattr(sys, "stdout", FullDevice(error))
    line = expect_error(run_cli, *argv, str(target), match=match)
    assert line.endswith(repr(str(target)))
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


@pytest.mark.parametrize("error, match", [
    (FULL, "error: cannot write the output to stdout: No space left on device"),
    (CLOSED, "error: stdout was closed before the output was complete (broken pipe)")])
def test_help_that_stdout_cannot_take_is_an_error(run_cli, monkeypatch, error, match):
    # argparse drops a failed write and exits 0; `--help > /dev/full` must not look fine
    monkeypatch.setattr(sys, "stdout", FullDevice(error))
    assert expect_error(run_cli, "analyze", "--help") == match


@pytest.mark.slow
def test_stdout_that_fails_leaves_the_plot_as_it_was(run_cli, tmp_path, monkeypatch):
    plot = tmp_path / "a.png"
    plot.write_text("old")
    monkeypatch.setattr(sys, "stdout", FullDevice(FULL))
    expect_error(run_cli, "analyze", "table2-7r", "--plot", str(plot),
                 match="cannot write the output to stdout: No space left on device; not written")
    assert plot.read_text() == "old" and list(tmp_path.iterdir()) == [plot]


@pytest.mark.parametrize(
    "argv",
    [("robots",), ("robots", "--json"), ("analyze", "table2-7r"),
     ("analyze", "table2-7r", "--json"), ("search", "table2-7r", "--json", "--quiet"),
     ("design", "--n", "7", "--json", "--dh-out", "{d}"), ("design", "--n", "7", "--dh-out", "{d}"),
     ("theory", "7"), ("map", "table2-7r", "--samples", "64"), ("rank", "table2-7r"),
     ("view", "table2-7r")],
)
def test_closed_stdout_is_refused_before_any_work(run_cli, tmp_path, monkeypatch, argv):
    # `>&-`: Python starts with sys.stdout None (a real closed descriptor is tested below)
    target = tmp_path / "d.csv"
    target.write_text("old")
    monkeypatch.setattr(sys, "stdout", None)
    argv = [a.format(d=target) for a in argv]
    expect_error(run_cli, *argv, match=f"error: stdout is not writable (it is closed), so the "
                 f"output of '{argv[0]}' has nowhere to go; redirect it instead (> FILE, or "
                 "> /dev/null to discard it)")
    assert sys.stdout is None  # restored
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


def test_closed_stdout_is_fine_for_a_command_that_does_not_use_it(monkeypatch):
    from fault_tolerance.cli import build_parser, check_stdout
    from fault_tolerance.cli.terminal import ClosedStdout

    parse = build_parser().parse_args
    monkeypatch.setattr(sys, "stdout", ClosedStdout())
    check_stdout(parse(["view", "table2-7r", "--html", "v.html"]))  # nothing on stdout
    with pytest.raises(ft.InputError, match="stdout is not writable"):
        check_stdout(parse(["view", "table2-7r"]))  # prints the URL
    with pytest.raises(OSError, match="stdout is closed"):
        print("x", file=sys.stdout)


def test_closed_stderr_keeps_the_error_off_stdout(run_cli, monkeypatch):
    # `2>&-`: sys.stderr is None, and print(file=None) would write to stdout
    monkeypatch.setattr(sys, "stderr", None)
    code, out, err = run_cli("analyze", "pandaa")
    assert code == 2 and out == "" and err == ""
    assert sys.stderr is None  # restored


def test_staged_files_wait_for_the_commit(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    a.write_text("old")
    with outputs.deferred_outputs() as pending:
        outputs.write_text(a, "new")
        batch = outputs.OutputBatch([("--plot", b, outputs.FIGURE_SUFFIXES)])
        batch.stage("--plot", lambda tmp: Path(tmp).write_text("png"))
        assert batch.commit() == [str(b)]
        outputs.write_text(a, "newer")  # a second write to the same file replaces the first
        assert a.read_text() == "old" and not b.exists()
        assert sorted(pending.commit()) == [str(a), str(b)]
    assert a.read_text() == "newer" and b.read_text() == "png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.png"]
    with pytest.raises(RuntimeError), outputs.deferred_outputs() as pending:
        outputs.write_text(a, "lost")
        raise RuntimeError  # e.g. stdout failed: nothing is renamed, the staged file removed
    assert a.read_text() == "newer" and pending.not_written == [str(a)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.png"]


def test_overwriting_keeps_the_file_mode(run_cli, tmp_path):
    out = tmp_path / "arm7.csv"
    out.write_text("old")
    out.chmod(0o640)
    code, _, err = run_cli("design", "--n", "7", "--synthesis-starts", "1", "--dh-out", str(out))
    assert code == 0, err
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert ft.load(str(out)).n == 7


def test_a_write_protected_file_is_not_replaced(run_cli, tmp_path, monkeypatch):
    """A mode-0444 file is refused, as cp or savefig would be (a rename would replace it)."""
    from fault_tolerance.io import files as outputs

    out = tmp_path / "arm7.png"
    out.write_text("old")
    out.chmod(0o444)
    if os.geteuid() == 0:  # root may write any file: answer os.access as for its owner
        real = os.access
        monkeypatch.setattr(outputs.os, "access", lambda path, mode: False if (
            Path(path) == out and mode == os.W_OK) else real(path, mode))
    line = expect_error(run_cli, "analyze", "table2-7r", "--plot", str(out),
                        match="is a write-protected file (mode 0444)")
    assert "chmod u+w" in line and out.read_text() == "old"


def test_overwriting_through_a_symlink_keeps_the_link(run_cli, tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    code, _, err = run_cli("design", "--n", "7", "--synthesis-starts", "1", "--dh-out", str(link))
    assert code == 0, err
    assert link.is_symlink() and ft.load(str(real)).n == 7


@pytest.mark.slow
def test_stdout_on_a_full_device():
    with open("/dev/full", "w") as full:
        res = subprocess.run([*CLI, "analyze", "table2-7r", "--json"], stdout=full,
                             stderr=subprocess.PIPE, text=True, timeout=180,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert res.returncode == 2
    assert res.stderr.strip() == ("error: cannot write the output to stdout: No space left on "
                                  "device")


@pytest.mark.slow
def test_real_closed_stdout_and_full_device_keep_the_files(tmp_path):
    # the real descriptors: fd 1 closed (`>&-`), and stdout on /dev/full after the plot
    plot = tmp_path / "a.png"
    plot.write_text("old")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run([*CLI, "analyze", "table2-7r", "--json", "--plot", str(plot)],
                         preexec_fn=lambda: os.close(1), stderr=subprocess.PIPE, text=True,
                         env=env, timeout=180)
    assert res.returncode == 2
    assert res.stderr.startswith("error: stdout is not writable (it is closed)"), res.stderr
    with open("/dev/full", "w") as full:
        res = subprocess.run([*CLI, "analyze", "table2-7r", "--plot", str(plot)], stdout=full,
                             stderr=subprocess.PIPE, text=True, env=env, timeout=180)
    assert res.returncode == 2 and plot.read_text() == "old"
    assert res.stderr.strip() == ("error: cannot write the output to stdout: No space left on "
                                  f"device; not written (left as it was): {str(plot)!r}")
    assert list(tmp_path.iterdir()) == [plot]


@pytest.mark.slow
def test_stdout_on_a_closed_pipe(tmp_path):
    # The pipe holds 4 KiB (F_SETPIPE_SZ, set before the child starts) and the report is
    # 10 KiB, so the child cannot finish writing before this end is closed: with the default
    # 64 KiB pipe a short report fitted whole and the child sometimes exited 0 (a race).
    import fcntl

    path = tmp_path / "j616.csv"
    np.savetxt(path, np.random.default_rng(0).standard_normal((6, 16)), delimiter=",")
    read_end, write_end = os.pipe()
    fcntl.fcntl(write_end, fcntl.F_SETPIPE_SZ, 4096)
    proc = subprocess.Popen([*CLI, "analyze", str(path), "--failures", "2", "--top", "0"],
                            stdout=write_end, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    os.close(write_end)
    try:
        assert len(os.read(read_end, 10)) == 10  # unbuffered: at most 10 bytes leave the pipe
    finally:
        os.close(read_end)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=180) == 2
    assert err.strip() == "error: stdout was closed before the output was complete (broken pipe)"


# ------------------------------------------------------------------ names shown literally
EVIL = "evil[/red][link=http://x]\x1b[31mRED{x}"


@pytest.mark.parametrize("command", ["analyze", "search", "view", "map"])
def test_names_with_markup_and_escapes_print_literally(run_cli, tmp_path, command):
    rows = ARM7.splitlines()[1:]
    names = ["[bold]j1", "j2\x1b]0;title\x07", "[/red]", "j4", "j5", "j6", "j7"]
    text = f"# name: {EVIL}\nalpha,a,theta,d,name\n" + "".join(
        f"{r},{n}\n" for r, n in zip(rows, names))
    path = write(tmp_path, "evil.csv", text)
    argv = {"analyze": ["--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7"],
            "search": ["--starts", "2", "--quiet", "--time-limit", "30"],
            "view": ["--html", str(tmp_path / "v.html")],
            "map": ["--samples", "64", "--no-progress"]}[command]
    code, out, err = run_cli(command, path, *argv)
    assert code == 0, err
    both = out + err
    assert "\x1b" not in both and "\x07" not in both
    assert "evil[/red][link=http://x]\\x1b[31mRED{x}" in both
    if command != "view":
        assert "[/red]" in out and "[bold]j1" in out and "j2\\x1b]0;title\\x07" in out


def test_urdf_robot_and_joint_names_with_markup(run_cli, tmp_path):
    path = write(tmp_path, "m.urdf", chain_urdf(name="r[/red]", joint="[b]j"))
    code, out, err = run_cli("analyze", path, "--task", "planar", "--q", "0.1,0.2,0.3,0.4")
    assert code == 0, err
    assert "r[/red]" in out and "[b]j1" in out


def test_progress_bar_shows_the_name_literally(run_cli):
    code, out, err = run_cli("search", "table2-7r", "--starts", "1", "--explore", "0",
                             "--failures", "1")
    assert code == 0 and "Traceback" not in err, err
    assert "search table2-7r" in err and "1/1 starts" in err, err  # the bar, drawn on stderr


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


# ------------------------------------------------------------------ time limits
@pytest.mark.slow
def test_time_limit_bounds_a_100_joint_search(run_cli, tmp_path):
    rng = np.random.default_rng(0)
    rows = "".join(f"{rng.uniform(-1.6, 1.6):.4f},{rng.uniform(0, 0.2):.4f},0,"
                   f"{rng.uniform(0, 0.2):.4f}\n" for _ in range(100))
    path = write(tmp_path, "arm100.csv", "alpha,a,theta,d\n" + rows)
    code, out, err = run_cli("search", path, "--time-limit", "1", "--quiet", "--json")
    assert code == 0, err
    d = json.loads(out)
    # stopped by the limit with a regular configuration (before: 54 s, or a singular one)
    assert d["timed_out"] and d["starts"] < d["requested_starts"]
    assert d["failures"][0]["worst"] > 0 and len(d["q"]) == 100


@pytest.mark.slow
def test_design_time_limit_and_progress(run_cli):
    from fault_tolerance.design import design_robot

    calls = []
    d = design_robot(30, 6, 2, time_limit=0.5, starts=2,
                     progress=lambda done, total, **info: calls.append(
                         (info["stage"], done, total)))
    assert d.null_space.timed_out and "time limit reached" in d.null_space.message
    assert ("null space", 1, 2) in calls
    assert ("null space", 2, 2) not in calls  # the start the deadline skipped is not "done"
    assert d.to_dict()["timed_out"] is True
    with pytest.raises(ft.DesignError, match="time_limit must be a finite positive"):
        design_robot(8, time_limit=0)


# ------------------------------------------------------------------ encodings
@pytest.mark.slow
@pytest.mark.parametrize("env", [{"PYTHONIOENCODING": "ascii"},
                                 {"PYTHONIOENCODING": "latin-1"},
                                 {"LANG": "C", "LC_ALL": "C", "PYTHONUTF8": "0"}])
def test_non_utf8_stdout_degrades_to_ascii(env):
    res = run("analyze", "table4-8r", "--failures", "2", env=env)
    assert res.returncode == 0, res.stderr
    assert b"UnicodeEncodeError" not in res.stderr and res.stderr == b""
    if env.get("PYTHONIOENCODING") == "ascii":
        text = res.stdout.decode("ascii")
        assert "worst rho = 0.4998" in text and "sum rho^2 = 2.000000" in text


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


#: The child restores SIGINT as a shell gives it (default handler, not blocked) in Python
#: after exec, then runs the CLI. A pytest-xdist worker can hand its children SIGINT ignored
#: or blocked (both survive exec), and a preexec_fn cannot do this safely: the worker has
#: threads (the shared Dask cluster), and Python code between fork and exec can deadlock
#: on a lock another thread held at the fork (the child then never starts).
_SIGINT_AS_FROM_A_TERMINAL = (
    "import runpy, signal, sys; "
    "signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT}); "
    "signal.signal(signal.SIGINT, signal.default_int_handler); "
    "sys.argv = ['fault-tolerance', *sys.argv[1:]]; "
    "runpy.run_module('fault_tolerance', run_name='__main__')"
)


def _signal_state(pid: int) -> str:
    with open(f"/proc/{pid}/status") as fh:
        return " ".join(ln.strip() for ln in fh if ln.startswith(("SigBlk", "SigIgn", "SigCgt")))


def _wait_until_running(proc, timeout: float = 120.0) -> None:
    """Wait until the child is inside the command (Pinocchio mapped: the robot is loading).

    A SIGINT that lands while Python is still importing the CLI module cannot be caught by
    the CLI, so a fixed sleep made this test depend on the machine's load.
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        with open(f"/proc/{proc.pid}/maps") as fh:
            if "pinocchio" in fh.read():
                break
        time.sleep(0.1)
    time.sleep(1.0)  # past the robot load, into the search


@pytest.mark.slow
def test_ctrl_c_exits_130_with_one_line():
    proc = subprocess.Popen([sys.executable, "-c", _SIGINT_AS_FROM_A_TERMINAL,
                             "search", "table2-7r", "--starts", "1e9", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    state = ""
    try:
        _wait_until_running(proc)
        state = _signal_state(proc.pid)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:  # never leave a 1e9-start search running after a failure (it runs for hours)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, (err, state)
    assert err.decode().strip() == "error: interrupted" and out == b""


def test_an_interrupt_in_a_finalizer_still_stops_the_command(monkeypatch, capsys):
    """A Ctrl-C whose handler runs inside a __del__, where Python drops exceptions
    ("Exception ignored in ..."), still stops the command: exit 130, one line, no traceback
    (seen in CI: the SIGINT landed in numpy's NpzFile.__del__ and search --starts 1e9 ran on)."""
    import fault_tolerance.cli.robots as robots_cli
    from fault_tolerance.cli import main

    class Finalized:
        def __del__(self):
            raise KeyboardInterrupt  # what the SIGINT handler does when it runs here

    ran = []

    def run(args):
        Finalized()  # dropped at once: the interrupt is raised inside its finalizer
        end = time.monotonic() + 10.0
        while time.monotonic() < end:  # the command's work, which the interrupt must stop
            time.sleep(0.005)
        ran.append(True)
        return 0

    monkeypatch.setattr(robots_cli, "run", run)
    assert main(["robots"]) == 130
    assert not ran
    assert capsys.readouterr().err.strip() == "error: interrupted"
    # outside a command the previous hook is back (an unrelated finalizer error is reported)
    assert sys.unraisablehook is not None and "keep_interrupts" not in repr(sys.unraisablehook)

    # a command that ends before the interrupt comes back is still interrupted, and no
    # interrupt arrives later (the re-delivery is cancelled)
    def quick(args):
        Finalized()
        return 0

    monkeypatch.setattr(robots_cli, "run", quick)
    assert main(["robots"]) == 130
    assert capsys.readouterr().err.strip() == "error: interrupted"
    time.sleep(0.2)  # past REDELIVER_AFTER: a stray interrupt would be raised here


# ------------------------------------------------------------------ smm: bad targets
P3 = str(ROOT / "tests" / "data" / "planar3r.csv")
P3_ARGS = ("smm", P3, "--task", "planar-position")


def _smm_files(tmp_path):
    return ["--out", str(tmp_path / "s.csv"), "--plot", str(tmp_path / "s.png"),
            "--html", str(tmp_path / "s.html")]


@pytest.mark.parametrize(
    "argv, match",
    [
        (P3_ARGS + ("--target", "5,0"),
         "--target (5,0) is unreachable: the closest the tip came from 64 seeds is 2.7 away"),
        (P3_ARGS + ("--target", "2.3,0"),
         "--target (2.3,0) is at a singular point: every configuration found that reaches it "
         "(64 of 64 seeds) is singular"),
        (("smm", P3, "--task", "planar", "--target", "1,0.5,0.2"),
         "not redundant: 3 joints for a 3-dimensional task (need n > m); rho is 0 for any "
         "failure; target (1,0.5,0.2) is reached by a finite set of configurations, not a "
         "self-motion manifold: 2 distinct configurations found from 64 seeds"),
        (P3_ARGS + ("--target", "1,2,3"),
         "a planar-position --target takes 2 numbers: x,y (m); got 3 numbers"),
        (P3_ARGS + ("--target", "1,x"), "--target must be comma-separated numbers"),
        (P3_ARGS + ("--target", "1,,2"), "--target has an empty value (position 2 of 3)"),
        (("smm", "table2-7r", "--target", "0.3,0,0.5,0,0,0,2"),
         "a quaternion --target must have unit norm"),
        (("smm", "eq26-jacobian", "--target", "0,0,0,0,0,0"),
         "eq26-jacobian (jacobian) has a constant Jacobian: it has no task coordinates"),
        (("smm", "table1-gsp7", "--target", "0,0,0,0,0,0"),
         "table1-gsp7 (struts) has a constant Jacobian: it has no task coordinates"),
        (P3_ARGS, "one of the arguments --target --targets is required"),
        (P3_ARGS + ("--target", "1,0.3", "--step", "0"), "--step must be a positive step"),
        (P3_ARGS + ("--target", "1,0.3", "--seeds", "0"), "--seeds must be >= 1, got 0"),
    ],
)
def test_smm_bad_targets_are_one_line_and_write_nothing(run_cli, tmp_path, argv, match):
    expect_error(run_cli, *argv, *_smm_files(tmp_path), match=match)
    assert list(tmp_path.iterdir()) == []  # no partial file, no staged file


@pytest.mark.parametrize(
    "name, text, match",
    [
        ("targets", "1.0,0.3\n", "a targets file needs a header row naming its columns; for "
                                 "the planar-position task: x,y"),
        ("targets", "x,z\n1.0,0.3\n", "columns x,z name no planar-position target; expected "
                                      "x,y (in any order)"),
        ("targets", "x,y\n1.0,abc\n", ":2: non-numeric value 'abc' in column 'y'"),
        ("targets", "x,y\n1.0,0.3,2\n", ":2: ragged row: 3 values where 2 are expected"),
        ("targets", "x,y\n", "the table has no data rows"),
        ("limits", "joint,lower,upper\nelbow,0,1\n",
         ":2: unknown joint 'elbow'; valid joints: joint1, joint2, joint3"),
        ("limits", "joint,lower,upper\njoint2,1,-1\n",
         ":2: lower limit 1 of joint2 is above its upper limit -1"),
        ("limits", "joint,lower,upper\njoint2,0,1\njoint2,0,2\n", "joint joint2 is listed twice"),
        ("limits", "name,min,max\njoint2,0,1\n",
         "a limits file needs the header joint,lower,upper (found: name,min,max)"),
        ("limits", "joint,lower,upper\njoint2,0,inf\n", "value 'inf' in column 'upper' is not "
                                                        "finite"),
    ],
)
def test_smm_malformed_files_are_one_line(run_cli, tmp_path, name, text, match):
    path = write(tmp_path, f"{name}.csv", text)
    chosen = ["--targets", path] if name == "targets" else ["--target", "1.0,0.3", "--limits",
                                                            path]
    line = expect_error(run_cli, *P3_ARGS, *chosen, "--out", str(tmp_path / "s.npz"),
                        match=match)
    assert path in line
    assert not (tmp_path / "s.npz").exists()


def test_smm_missing_limits_file(run_cli, tmp_path):
    expect_error(run_cli, *P3_ARGS, "--target", "1,0.3", "--limits", str(tmp_path / "no.csv"),
                 match="cannot read")
