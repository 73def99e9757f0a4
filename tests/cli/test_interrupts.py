"""QA round 2, class 10: signals and the local cluster's life cycle; quiet plots (issue 27).

Before: SIGINT during the local cluster's start-up ended in ``AssertionError: Status.init``;
SIGTERM or SIGHUP to ``map``/``rank --workers 2`` left ``multiprocessing.resource_tracker``
warnings about leaked semaphores and exited with the raw signal status (-15); SIGINT to
``theory --plot`` of 100,000 levels seemed ignored (the figure took minutes); non-Latin
joint names printed eight glyph warnings per plot.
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


def test_non_latin_joint_names_plot_without_glyph_warnings(run_cli, tmp_path):
    rows = ["alpha,a,theta,d,name", "1.5708,0,0,0.3,関節1", "-1.5708,0,0,0,関節2",
            "1.5708,0,0,0.4,关节3", "-1.5708,0,0,0,сустав4", "1.5708,0,0,0.3,σ5",
            "-1.5708,0,0,0,ἄρθρον6", "0,0,0,0.1,ข้อต่อ7"]
    path = tmp_path / "names.csv"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    code, out, err = run_cli("analyze", str(path), "--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7",
                             "--plot", str(tmp_path / "a.png"))
    assert code == 0, err
    assert "Glyph" not in err and "warning" not in err
    assert (tmp_path / "a.png").stat().st_size > 0
