"""Output files and stdout: never a lost file (issue 8, section 2; issue 27, class 6).

Each case: one ``error:`` line on stderr, exit code 2, no traceback, and every existing output
file left as it was; every output written or none (nothing, not even a directory, when the
command fails), one file per output, the JSON ``written`` list complete, and names from files
escaped in every written header.
"""

import errno
import io
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.io import files as outputs
from tests.helpers import CLI, ROOT, expect_error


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
    # a subprocess: the point is a real stdout descriptor on /dev/full
    with open("/dev/full", "w") as full:
        res = subprocess.run([*CLI, "analyze", "table2-7r", "--json"], stdout=full,
                             stderr=subprocess.PIPE, text=True, timeout=180,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert res.returncode == 2
    assert res.stderr.strip() == ("error: cannot write the output to stdout: No space left on "
                                  "device")


@pytest.mark.slow
def test_real_closed_stdout_and_full_device_keep_the_files(tmp_path):
    # a subprocess: the point is the real descriptors (fd 1 closed, /dev/full)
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
    # a subprocess: the point is a real pipe whose reader goes away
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


# ------------------------------------------------------------------ rank's written tables
RANK = ("rank", "eq11-jacobian", "--orders", "3", "--samples", "20", "--no-progress")


def test_out_inside_dh_out_dir_under_a_table_name_is_refused_before_work(run_cli, tmp_path):
    # Before: --out best/rank01-cand0000.csv and --dh-out-dir best/ wrote one file; the other
    # output was dropped without a word.
    d = tmp_path / "best"
    d.mkdir()
    code, out, err = run_cli(*RANK, "--dh-out-dir", str(d), "--out", str(d / "rank01-cand0000.csv"))
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "is in --dh-out-dir" in err and "give --out another name" in err
    assert list(d.iterdir()) == []
    code, out, err = run_cli(*RANK, "--dh-out-dir", str(d), "--out", str(d / "all.csv"), "--json")
    assert code == 0, err
    assert sorted(p.name for p in d.iterdir())[0] == "all.csv"


def test_a_failed_command_leaves_no_dh_out_dir(run_cli, tmp_path, monkeypatch):
    # Before: --dh-out-dir was created although stdout then failed.
    import sys

    class Full:
        encoding = "utf-8"

        def write(self, text):
            raise OSError(28, "No space left on device")

        def flush(self):
            raise OSError(28, "No space left on device")

    d = tmp_path / "best"
    monkeypatch.setattr(sys, "stdout", Full())
    code, _, err = run_cli(*RANK, "--dh-out-dir", str(d), "--json")
    assert code == 2 and "No space left on device" in err
    assert not d.exists()


def test_every_written_file_is_in_the_json(run_cli, tmp_path):
    # Before: the --html page was written but missing from 'written'.
    html, table = tmp_path / "c.html", tmp_path / "all.csv"
    code, out, err = run_cli(*RANK, "--view-index", "0", "--html", str(html), "--out",
                             str(table), "--json")
    assert code == 0, err
    written = json.loads(out)["written"]
    assert sorted(written) == sorted([str(html), str(table)])
    assert html.exists() and table.exists()


def test_a_newline_in_a_file_name_stays_in_one_header_line(run_cli, tmp_path):
    # Before: 'evil\n0,0,0,0\nx.csv' wrote three lines into the DH table's header, one of
    # them a forged data row.
    import fault_tolerance

    data = Path(fault_tolerance.__file__).parent / "robot" / "data" / "eq11-jacobian.csv"
    body = [line for line in data.read_text().splitlines() if not line.startswith("# name")]
    source = tmp_path / "evil\n0,0,0,0\nx.csv"
    source.write_text("\n".join(body) + "\n")
    d = tmp_path / "best"
    code, out, err = run_cli("rank", str(source), "--orders", "2", "--samples", "20", "--top",
                             "1", "--dh-out-dir", str(d), "--no-progress")
    assert code == 0, err
    (table,) = d.iterdir()
    header = [line for line in table.read_text().splitlines() if line.startswith("#")]
    assert "# name: evil\\n0,0,0,0\\nx-cand" in "\n".join(header)
    assert all(line.startswith(("#", "alpha,", "-", "0", "1", "2", "3"))
               for line in table.read_text().splitlines())
    rows = [line for line in table.read_text().splitlines() if not line.startswith("#")]
    assert len(rows) == 1 + 7  # the column names and the seven joints, no forged row
    from fault_tolerance.core.printable import comment_lines

    assert comment_lines(["a\nb"], name="x\r\ny", convention="standard") == [
        "# a\\nb", "# name: x\\r\\ny", "# convention: standard"]
