"""Shared fixtures: the paper's robots, a CLI runner, the shared Dask cluster.

Also the fast-lane rule (``make check`` = ``pytest -m "not slow"``): a test is ``slow`` when it
costs more than ``FAST_LANE_CPU_SECONDS`` of CPU (the process's and its waited-for children's,
setup and teardown included) or starts a notebook kernel, a browser, a Dask cluster or a pip
install. The last four are marked here by construction (``pytest_collection_modifyitems``);
the CPU rule is checked by ``--cpu-durations``, and every run that deselects ``slow`` lists the
unmarked tests that went over it. A child's CPU counts when the child is reaped: a notebook
kernel reaped later by a background thread lands on whatever test runs then (full runs only;
the fast lane starts no kernels).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

# Figures render headless, here and in subprocesses; matplotlib itself loads only in the tests
# that plot (importing it here cost every pytest process ~0.25 s).
os.environ["MPLBACKEND"] = "Agg"
# One OpenBLAS thread per test process (set before numpy loads; subprocesses inherit it): the
# suite runs one process per core, and the tests' small matrices gain nothing from threads
# while idle OpenBLAS threads spin. On a loaded machine the searches and syntheses of
# test_search/test_design cost 3-4x the CPU (and wall) time with threads. An explicit
# OPENBLAS_NUM_THREADS in the environment wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

FAST_LANE_CPU_SECONDS = 0.3
#: Files (relative to tests/) whose every test is slow: notebooks, the browser, the wheel install,
#: and the fresh interpreters of test_import.py and design/test_reproducible.py.
_SLOW_FILES = frozenset({"test_notebooks.py", "viewer/test_browser.py", "test_install.py",
                         "test_import.py", "design/test_reproducible.py"})
_TESTS = Path(__file__).resolve().parent
_SLOW_FIXTURES = frozenset({"dask_cluster", "reuse_dask_cluster"})


def pytest_addoption(parser):
    parser.addoption(
        "--cpu-durations",
        type=int,
        default=None,
        metavar="N",
        help="show the N tests that cost the most CPU seconds (0: all), not wall seconds: "
        "on a shared machine CPU time is what a test costs",
    )


def pytest_sessionstart(session):
    """Load (on a cold cache: compile, once) the numba kernels before any test runs.

    In the controlling process only: the xdist workers then load the cached machine code
    instead of compiling it side by side, and no test's output carries the one-off
    "compiling ..." notice.
    """
    if hasattr(session.config, "workerinput"):
        return
    from fault_tolerance.batch import compiled

    if compiled.available() and compiled.kernel_setting() != "numpy":
        compiled.prepare()
        compiled.trace_kernels()


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Mark slow what starts a notebook kernel, a browser, a Dask cluster or a pip install."""
    for item in items:
        if (
            _test_file(item) in _SLOW_FILES
            or item.get_closest_marker("browser") is not None
            or _SLOW_FIXTURES.intersection(getattr(item, "fixturenames", ()))
        ):
            item.add_marker(pytest.mark.slow)
    # the tests on the shared Dask cluster run one after the other (also without xdist), where
    # the first of them is: the cluster then starts once (see dask_cluster)
    dask = [item for item in items if _uses_dask_cluster(item)]
    if dask:
        first = items.index(dask[0])
        rest = [item for item in items if not _uses_dask_cluster(item)]
        items[:] = rest[:first] + dask + rest[first:]


def _test_file(item) -> str:
    """The item's file relative to tests/ ("" for a file elsewhere)."""
    path = item.path.resolve()
    return path.relative_to(_TESTS).as_posix() if path.is_relative_to(_TESTS) else ""


def _cpu_now() -> float:
    t = os.times()
    return time.process_time() + t.children_user + t.children_system


def _cpu_phase(item):
    """Hook wrapper body: the CPU seconds of one phase (setup, call, teardown) on the item."""
    start = _cpu_now()
    yield
    item._cpu_phase = _cpu_now() - start


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    yield from _cpu_phase(item)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    yield from _cpu_phase(item)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    start = _cpu_now()
    yield
    if not _uses_dask_cluster(nextitem):
        _close_dask_cluster()  # charged to the last test that used it
    item._cpu_phase = _cpu_now() - start


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    # A report attribute travels from pytest-xdist workers to the controller.
    outcome.get_result().cpu_seconds = item.__dict__.pop("_cpu_phase", 0.0)


_cpu_by_test: dict[str, list] = {}


def pytest_runtest_logreport(report):
    entry = _cpu_by_test.setdefault(report.nodeid, [0.0, "slow" in report.keywords])
    entry[0] += getattr(report, "cpu_seconds", 0.0)


def pytest_terminal_summary(terminalreporter, config):
    n = config.getoption("--cpu-durations")
    ranked = sorted(_cpu_by_test.items(), key=lambda kv: -kv[1][0])
    write = terminalreporter.write_line
    if n is not None and ranked:
        total = sum(v[0] for _, v in ranked)
        terminalreporter.write_sep("=", f"CPU seconds per test (total {total:.1f})")
        for nodeid, (cpu, slow) in ranked[: n or None]:
            write(f"{cpu:7.2f}s {'slow ' if slow else '     '}{nodeid}")
    if "not slow" in (config.getoption("markexpr") or ""):
        over = [(k, v[0]) for k, v in ranked if not v[1] and v[0] > FAST_LANE_CPU_SECONDS]
        if over:
            title = f"fast lane: {len(over)} unmarked tests over {FAST_LANE_CPU_SECONDS} CPU s"
            terminalreporter.write_sep("=", title)
            for nodeid, cpu in over:
                write(f"{cpu:7.2f}s {nodeid}")


@pytest.fixture
def run_cli(capsys):
    """Run the CLI in process; returns (exit code, stdout, stderr).

    The one way the tests run a command (a subprocess only where the real process is the
    point). ``--help`` and ``--version`` end in argparse's ``SystemExit``: its code is the exit
    code, as the process would exit with. A test that replaces ``sys.stdout`` (a full device,
    an ASCII stream) reads what the command wrote from its own stream.
    """
    from fault_tolerance.cli import main

    def _run(*argv: str):
        try:
            code = main(list(argv))
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 2
        out, err = capsys.readouterr()
        return code, out, err

    return _run


# Robots loaded once per test session. Mechanisms are frozen; tests must not change them.
# ``panda`` carries its meshes (the viewer's scenes draw them; ~0.9 s once per process); a
# test that needs only kinematics or inertias can use ``load_robot("panda")`` (milliseconds).


@pytest.fixture(scope="session")
def load_robot():
    """``ft.load(name, **options)`` once per session and (name, options), without meshes.

    ``geometry=False`` unless the options say otherwise: without the meshes a URDF robot loads
    in milliseconds (the Panda's take ~0.9 s, Baxter's ~2.5 s); kinematics and inertias are the
    same. Option values must be hashable (a tuple of joint names, not a list). Mechanisms are
    frozen; tests must not change them.
    """
    import fault_tolerance as ft

    cache: dict = {}

    def load(name: str, **options):
        options.setdefault("geometry", False)
        key = (name, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = ft.load(name, **options)
        return cache[key]

    return load


@pytest.fixture(scope="session")
def panda(load_robot):
    """example-robot-data's Panda, 7 arm joints, tip panda_hand_tcp, kinematics only."""
    return load_robot("panda")


@pytest.fixture(scope="session")
def panda_meshes(load_robot):
    """The Panda with its meshes (``geometry=True``: ~0.6 CPU-s more), for viewer scenes."""
    return load_robot("panda", geometry=True)


@pytest.fixture(scope="session")
def table2(load_robot):
    """The paper's Table II 7R arm (DH)."""
    return load_robot("table2-7r")


@pytest.fixture(scope="session")
def table4(load_robot):
    """The paper's Table IV 8R arm (DH)."""
    return load_robot("table4-8r")


# One local Dask cluster per pytest process for the tests that need a running cluster (each
# LocalCluster start spawns two nannies and two workers: seconds of CPU). Tests using it are
# marked xdist_group("dask") so that under --dist loadgroup one worker runs them all, one after
# the other, and the cluster starts once. It is closed as soon as the next test to run does not
# use it (an idle cluster's heartbeats cost CPU for the rest of the run), and started again if
# a later test needs it. The engine's own start/close path keeps its own test (test_engine.py).
_dask = {"cluster": None}


def _uses_dask_cluster(item) -> bool:
    return item is not None and bool(_SLOW_FIXTURES.intersection(item.fixturenames))


def _close_dask_cluster() -> None:
    cluster, _dask["cluster"] = _dask["cluster"], None
    if cluster is not None:
        cluster.close()


def pytest_sessionfinish(session, exitstatus):
    _close_dask_cluster()


@pytest.fixture
def dask_cluster():
    """A ``fault_tolerance.engine.chunks.local_cluster(2)`` shared by consecutive Dask tests."""
    pytest.importorskip("distributed")
    from fault_tolerance.engine import chunks as engine

    if _dask["cluster"] is None:
        _dask["cluster"] = engine.local_cluster(2)
    return _dask["cluster"]


class _SessionClusterAddress(str):
    """The shared cluster's address standing in for a new LocalCluster; close() keeps it."""

    def close(self) -> None:
        pass


@pytest.fixture
def reuse_dask_cluster(dask_cluster, monkeypatch):
    """``workers=2`` (map_chunks and what calls it) runs on the shared cluster, not a new one."""
    from fault_tolerance.engine import chunks as engine

    def local_cluster(workers: int):
        if workers != len(dask_cluster.scheduler_info["workers"]):
            raise AssertionError(f"the shared cluster has 2 workers, not {workers}")
        return _SessionClusterAddress(dask_cluster.scheduler_address)

    monkeypatch.setattr(engine, "local_cluster", local_cluster)
    return dask_cluster
