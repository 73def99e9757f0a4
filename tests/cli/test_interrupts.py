"""Ctrl-C, SIGTERM and SIGHUP: exit 130 or 128 + N with one line, nothing left running (issue
27, class 10).

Before: SIGINT during the local cluster's start-up ended in ``AssertionError: Status.init``;
SIGTERM or SIGHUP to ``map``/``rank --workers 2`` left ``multiprocessing.resource_tracker``
warnings about leaked semaphores and exited with the raw signal status (-15); SIGINT to
``theory --plot`` of 100,000 levels seemed ignored (the figure took minutes).
"""

from __future__ import annotations

import _thread
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from tests.helpers import ROOT


def start(*argv: str) -> subprocess.Popen:
    """The command as a process of its own group (the point of these tests: real signals)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "fault_tolerance", *argv],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True)


def group_left(pid: int) -> list[str]:
    """Processes still alive in the process group ``pid`` (the command's workers)."""
    out = subprocess.run(["ps", "-o", "pid=,stat=", "-g", str(pid)], capture_output=True,
                         text=True).stdout
    return [line for line in out.splitlines() if line.split()[1:2] != ["Z"]]


def wait_for_line(proc: subprocess.Popen, text: str, timeout: float = 60.0) -> list[str]:
    """stderr lines up to the first containing ``text`` (the command is then mid-run)."""
    lines: list[str] = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    raise AssertionError(f"no {text!r} on stderr: {lines}")


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "argv", "code"), [
    (signal.SIGTERM, ("map", "table2-7r", "--samples", "1e9", "--chunk-size", "4096",
                      "--workers", "2", "--max-work", "1e9"), 143),
    (signal.SIGHUP, ("rank", "eq11-jacobian", "--orders", "all", "--samples", "4000",
                     "--workers", "2", "--max-work", "1e9"), 129),
])
def test_sigterm_and_sighup_stop_a_cluster_run_cleanly(sig, argv, code):
    proc = start(*argv, "--time-limit", "120")  # bounded even if the signal were lost
    try:
        wait_for_line(proc, "%")  # a progress line: the cluster is up and computing
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        time.sleep(0.5)
        left = group_left(proc.pid)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == code, err
    last = err.strip().splitlines()[-1]
    assert last == f"error: terminated by {signal.Signals(sig).name}", err
    assert "leaked" not in err and "Traceback" not in err
    assert left == [], left  # no worker process outlives the command


@pytest.mark.slow
def test_an_interrupt_while_the_local_cluster_starts_leaves_nothing(monkeypatch):
    distributed = pytest.importorskip("distributed")
    from fault_tolerance.engine import chunks as engine

    instances = distributed.deploy.spec.SpecCluster._instances
    before = set(instances)
    children_before = set(_children())
    # a Ctrl-C during the start; a start faster than the timer (a warm machine) is retried
    # with a shorter one, so that the interrupt lands inside the constructor
    for delay in (0.4, 0.1, 0.03):
        timer = threading.Timer(delay, _thread.interrupt_main)
        timer.start()
        cluster = None
        try:
            cluster = engine.local_cluster(1)
            time.sleep(5)  # the interrupt lands here when the start beat the timer
        except KeyboardInterrupt:
            pass
        timer.join()
        if cluster is None:
            break
        cluster.close()
        instances.discard(cluster)
    else:
        pytest.fail("the local cluster always started before the interrupt landed")
    assert set(instances) == before  # nothing left for the exit hook to close
    distributed.deploy.spec.close_clusters()  # the exit hook: AssertionError: Status.init before
    end = time.monotonic() + 10
    while set(_children()) - children_before and time.monotonic() < end:
        time.sleep(0.1)
    assert set(_children()) - children_before == set()


def _children() -> list[str]:
    """This process's children but ps itself and multiprocessing's resource tracker (one
    per process, by design: it outlives every cluster)."""
    out = subprocess.run(["ps", "-o", "pid=,args=", "--ppid", str(os.getpid())],
                         capture_output=True, text=True).stdout
    return [line for line in out.splitlines()
            if "resource_tracker" not in line and " ps -o " not in f" {line}"]


@pytest.mark.slow
def test_a_theory_plot_of_100000_levels_is_drawn_in_seconds(tmp_path):
    from fault_tolerance.core.theory import theory
    from fault_tolerance.plots.theory import theory_figure

    report = theory(100_000, 6, 100_000)
    t0 = time.process_time()
    theory_figure(report)
    assert time.process_time() - t0 < 3  # before: 92 s (100,000 bars and tick labels)
    proc = start("theory", "100000", "--failures", "100000", "--plot", str(tmp_path / "t.png"))
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode in (0, 130), err
    assert "Traceback" not in err


# ------------------------------------------------------------------ Ctrl-C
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


def test_an_interrupt_in_a_finalizer_still_stops_the_command(monkeypatch, run_cli):
    """A Ctrl-C whose handler runs inside a __del__, where Python drops exceptions
    ("Exception ignored in ..."), still stops the command: exit 130, one line, no traceback
    (seen in CI: the SIGINT landed in numpy's NpzFile.__del__ and search --starts 1e9 ran on)."""
    import fault_tolerance.cli.robots as robots_cli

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
    code, _, err = run_cli("robots")
    assert code == 130 and not ran
    assert err.strip() == "error: interrupted"
    # outside a command the previous hook is back (an unrelated finalizer error is reported)
    assert sys.unraisablehook is not None and "keep_interrupts" not in repr(sys.unraisablehook)

    # a command that ends before the interrupt comes back is still interrupted, and no
    # interrupt arrives later (the re-delivery is cancelled)
    def quick(args):
        Finalized()
        return 0

    monkeypatch.setattr(robots_cli, "run", quick)
    code, _, err = run_cli("robots")
    assert code == 130 and err.strip() == "error: interrupted"
    time.sleep(0.2)  # past REDELIVER_AFTER: a stray interrupt would be raised here
