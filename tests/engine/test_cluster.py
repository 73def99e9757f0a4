"""Cluster faults on real clusters, and bit-for-bit results (issue 27, class 1).

The promise: a lost worker's work is recomputed and the result is unchanged; anything else
(no worker, the scheduler gone, an address that is not a Dask scheduler) is an error with
a sentence within a bounded wait, never a wait without end. The clusters are real: a
``dask scheduler`` and ``dask worker`` started here as processes, the worker and the
scheduler killed with SIGKILL mid-run; the engine's timeouts are patched to a second or
less so that each fault is found in seconds.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import json
import operator
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.engine import chunks as engine
from fault_tolerance.engine import cluster

pytestmark = pytest.mark.slow

DASK = str(Path(sys.executable).with_name("dask"))
#: Probabilities of the failure-model map (the issue's attack: std differed in the last digit).
PANDA_P = (0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01)


def slow_square(c: int) -> int:
    """A task that takes a while (so that a run can be stopped mid-way; in process)."""
    time.sleep(0.1)
    return c * c


triple = functools.partial(operator.mul, 3)  # a task the workers can import


@pytest.fixture
def short_waits(monkeypatch):
    """Every bounded wait of the engine in fractions of a second."""
    monkeypatch.setattr(cluster, "NO_WORKER_TIMEOUT", 1.0)
    monkeypatch.setattr(cluster, "POLL", 0.1)
    monkeypatch.setattr(cluster, "PROBE_TIMEOUT", 0.5)
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 1.0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(port: int, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with contextlib.suppress(OSError):
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        time.sleep(0.05)
    raise AssertionError(f"nothing listens on {port} after {timeout} s")


@contextlib.contextmanager
def processes():
    """Started processes, killed (their whole group) at the end."""
    started: list[subprocess.Popen] = []

    def start(*argv: str, env: dict[str, str] | None = None) -> subprocess.Popen:
        p = subprocess.Popen([DASK, *argv], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True,
                             env=None if env is None else {**os.environ, **env})
        started.append(p)
        return p

    try:
        yield start
    finally:
        for p in started:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)


def start_scheduler(start, dashboard: int | None = None) -> tuple[str, subprocess.Popen]:
    """A ``dask scheduler`` process on a free loopback port: (its address, the process)."""
    port = free_port()
    board = ["--dashboard-address", f"127.0.0.1:{dashboard}"] if dashboard else [
        "--no-dashboard"]
    process = start("scheduler", "--host", "127.0.0.1", "--port", str(port), *board)
    wait_listening(port)
    return f"tcp://127.0.0.1:{port}", process


def start_workers(start, address: str, n: int, nanny: bool = True,
                  env: dict[str, str] | None = None) -> subprocess.Popen:
    extra = [] if nanny else ["--no-nanny"]
    return start("worker", address, "--nworkers", str(n), "--nthreads", "1", "--no-dashboard",
                 "--host", "127.0.0.1", *extra, env=env)


def wait_workers(address: str, n: int) -> dict:
    import distributed

    with distributed.Client(address, timeout=10) as client:
        client.wait_for_workers(n, timeout=60)
        return client.run(os.getpid)


def test_a_scheduler_without_workers_fails_within_the_timeout(short_waits):
    # Before: map --scheduler with no worker attached waited forever.
    with processes() as start:
        address, _ = start_scheduler(start)
        t0 = time.monotonic()
        with pytest.raises(engine.EngineError, match="no Dask worker has been attached") as e:
            engine.map_chunks(triple, range(3), scheduler=address)
        assert time.monotonic() - t0 < 10
        assert f"'dask worker {address}'" in str(e.value)


def test_a_worker_that_cannot_import_the_package_is_named_at_once(short_waits, run_cli,
                                                                 tmp_path):
    # Before: map failed with a 60-line traceback from the warm-up plugin's registration
    # (exit 1), and rank/ftw/path waited NO_WORKER_TIMEOUT for "no Dask worker ... (all
    # lost, or none started)": the worker had died reading its first task.
    shadow = tmp_path / "fault_tolerance"  # first on the worker's path: its import fails
    shadow.mkdir()
    (shadow / "__init__.py").write_text("raise ImportError('not installed on this host')\n")
    with processes() as start:
        address, _ = start_scheduler(start)
        start_workers(start, address, 1, nanny=False, env={"PYTHONPATH": str(tmp_path)})
        worker = next(iter(wait_workers(address, 1)))  # its address
        expected = (f"the Dask workers at {address} cannot import fault_tolerance: ImportError: "
                    f"not installed on this host (worker {worker}); install it in the workers' "
                    f"environment (fault-tolerance {ft.__version__}, the version of this "
                    "process, on every worker host)")
        code, out, err = run_cli("map", "panda", "--samples", "1000", "--scheduler", address,
                                 "--json", "--out", str(tmp_path / "m.parquet"))
        assert (code, out) == (2, "")
        assert err.startswith(f"error: {expected}") and err.count("\n") == 1
        t0 = time.monotonic()
        with pytest.raises(cluster.WorkerImportError) as e:
            ft.rank("eq26-jacobian", orders=3, samples=50, scheduler=address)
        assert str(e.value) == expected and time.monotonic() - t0 < 5
        assert not (tmp_path / "m.parquet").exists()


MAP = {"samples": 20 * 4096, "chunk_size": 4096, "voxel": 0.2}


def test_a_lost_worker_is_recomputed_and_all_lost_is_an_error(short_waits):
    expected = ft.map("panda", **MAP)
    with processes() as start:
        address, _ = start_scheduler(start)
        group = start_workers(start, address, 2)  # a nanny restarts a killed worker
        pids = list(wait_workers(address, 2).values())

        def kill_one(done: int, total: int, **info) -> None:
            if done == 3 * 4096:  # mid-run: one worker dies, its tasks run again
                os.kill(pids[0], signal.SIGKILL)

        res = ft.map("panda", **MAP, scheduler=address, progress=kill_one)
        assert json.dumps(res.to_dict()) == json.dumps(expected.to_dict())
        # every worker (and the nannies) killed mid-run: an error, not a wait without end
        # (before: map waited forever with no message)

        def kill_all(done: int, total: int, **info) -> None:
            if done == 3 * 4096:
                os.killpg(group.pid, signal.SIGKILL)

        t0 = time.monotonic()
        with pytest.raises(engine.EngineError, match="no Dask worker has been attached"):
            ft.map("panda", **{**MAP, "samples": 1000 * 4096}, scheduler=address,
                   progress=kill_all, max_work=1e9)
        assert time.monotonic() - t0 < 20


def test_a_killed_scheduler_is_an_error_not_a_traceback(short_waits):
    # Before: TypeError: 'FutureCancelledError' object is not subscriptable.
    with processes() as start:
        address, scheduler = start_scheduler(start)
        start_workers(start, address, 1, nanny=False)
        wait_workers(address, 1)

        def kill_scheduler(done: int, total: int, **info) -> None:
            if done == 4096:  # the first chunk is back: the run is under way
                scheduler.kill()

        t0 = time.monotonic()
        with pytest.raises(engine.EngineError) as e:
            ft.map("panda", **{**MAP, "samples": 1000 * 4096}, scheduler=address,
                   progress=kill_scheduler, max_work=1e9)
        assert time.monotonic() - t0 < 20
        assert str(e.value).startswith(
            f"lost the connection to the Dask scheduler at {address} before the run finished")


class _Http(http.server.BaseHTTPRequestHandler):
    def do_GET(self):
        self.send_response(200)
        self.end_headers()

    def log_message(self, *args):
        pass


@contextlib.contextmanager
def serving(handler) -> int:
    """A TCP service on a free loopback port in a thread; yields the port."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server.server_address[1]
    finally:
        server.shutdown()
        server.server_close()


class _Chatty(http.server.BaseHTTPRequestHandler):
    """Sends bytes at once on connect (read as a Dask frame length: 'out of memory')."""

    def setup(self):
        super().setup()
        self.wfile.write(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" + b"x" * 64)
        self.wfile.flush()

    def handle(self):
        pass


@pytest.mark.parametrize("kind", ["http", "chatty", "closed", "dashboard"])
def test_an_address_that_is_not_a_dask_scheduler_is_named_at_once(short_waits, run_cli, kind):
    # Before: an HTTP server, the dashboard's port or a closed port: no answer for 90 s and
    # more, or 'out of memory'.
    expected = {
        "http": "did not answer Dask's handshake within 0.5 s",
        "dashboard": "did not answer Dask's handshake within 0.5 s",
        "chatty": "its reply is not Dask's protocol",
        "closed": "nothing is listening there (connection refused)",
    }[kind]
    with contextlib.ExitStack() as stack:
        if kind == "http":
            port = stack.enter_context(serving(_Http))
        elif kind == "chatty":
            port = stack.enter_context(serving(_Chatty))
        elif kind == "closed":
            port = free_port()
        else:
            port = free_port()
            start_scheduler(stack.enter_context(processes()), dashboard=port)
            wait_listening(port)  # the scheduler's HTTP routes (and dashboard, if bokeh)
        address = f"tcp://127.0.0.1:{port}"
        t0 = time.monotonic()
        code, out, err = run_cli("map", "panda", "--samples", "1000", "--scheduler", address,
                                 "--no-progress")
        assert time.monotonic() - t0 < 5
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith(f"error: could not connect to the Dask scheduler at {address!r}: ")
    assert expected in err and "memory" not in err


@pytest.mark.parametrize(("address", "expected"), [
    ("tls://127.0.0.1:8786", "tls:// needs certificates and none are configured"),
    ("ucx://127.0.0.1:8786", "pip install distributed-ucxx"),
    ("inproc://x", "needs one of the schemes tcp://, tls://"),
    # the socket layer wrapped 99999 to 34463 and said nothing listened there
    ("tcp://127.0.0.1:99999", "port 99999 is not a TCP port (1-65535)"),
])
def test_schemes_this_installation_cannot_speak_say_what_is_missing(run_cli, address,
                                                                     expected):
    # Before: TypeError tracebacks (TLS expects a `ssl_context`; UCXConnector is abstract).
    code, out, err = run_cli("map", "panda", "--samples", "1000", "--scheduler", address,
                             "--no-progress")
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert expected in err and "Traceback" not in err


# ---------------------------------------------------------------- bit for bit
@contextlib.contextmanager
def blas_threads(count: int):
    """The BLAS libraries set to ``count`` threads inside the block (threadpoolctl)."""
    import scipy.linalg  # noqa: F401  (scipy's BLAS is loaded, and limited too)
    from threadpoolctl import threadpool_info, threadpool_limits

    if not [p for p in threadpool_info() if p["user_api"] == "blas"]:
        pytest.skip("no BLAS whose thread count can be set")
    with threadpool_limits(limits=count, user_api="blas"):
        yield


def map_series(**backend) -> tuple[dict, dict]:
    """Every series of a failure-model map: the JSON body and the voxel table."""
    res = ft.map("panda", samples=1500, chunk_size=256, voxel=0.2, max_failures=2,
                 failure_mode="both", probabilities=PANDA_P, **backend)
    return res.to_dict(), {k: np.asarray(v) for k, v in res.tables()["voxels"].items()}


def same(a: tuple[dict, dict], b: tuple[dict, dict]) -> bool:
    """Equal to the last bit (NaN equal to NaN), JSON body and every voxel column."""
    if json.dumps(a[0], sort_keys=True) != json.dumps(b[0], sort_keys=True):
        return False
    return a[1].keys() == b[1].keys() and all(
        np.array_equal(a[1][k], b[1][k], equal_nan=a[1][k].dtype.kind == "f") for k in a[1])


def test_in_process_results_do_not_depend_on_the_blas_threads():
    # Before: OPENBLAS_NUM_THREADS=1 vs 2 differed in the std of four failure-model series
    # (ddot splits its sum over the threads), which is why workers differed from in process.
    with blas_threads(1):
        one = map_series()
    with blas_threads(2):
        two = map_series()
    assert same(one, two)
    assert one[0]["failure_models"]["expected_locked"]["std"] > 0


@pytest.mark.xdist_group("dask")
def test_in_process_workers_and_scheduler_agree_bit_for_bit(reuse_dask_cluster):
    with blas_threads(2):  # the worker processes run one BLAS thread
        local = map_series()
    assert same(local, map_series(workers=2))
    assert same(local, map_series(scheduler=reuse_dask_cluster.scheduler_address))
    with blas_threads(2):
        r0 = ft.rank("eq11-jacobian", orders=6, samples=300, max_failures=1, sample_block=128)
    for backend in ({"workers": 2}, {"scheduler": reuse_dask_cluster.scheduler_address}):
        r = ft.rank("eq11-jacobian", orders=6, samples=300, max_failures=1, sample_block=128,
                    **backend)
        assert np.array_equal(r.measures, r0.measures, equal_nan=True)
        assert np.array_equal(r.design_rho, r0.design_rho)
        assert np.array_equal(r.ranking, r0.ranking)


def test_the_engine_stops_at_its_deadline_with_the_finished_prefix():
    from fault_tolerance.core.deadline import Deadline

    got = []
    out = engine.map_chunks(slow_square, range(100), deadline=Deadline.after(0.25),
                            consume=lambda p, v: got.append(p))
    assert out == [] and 1 <= len(got) < 100 and got == list(range(len(got)))
    prefix = engine.map_chunks(slow_square, range(100), deadline=Deadline.after(0.25))
    assert 1 <= len(prefix) < 100 and prefix == [c * c for c in range(len(prefix))]
