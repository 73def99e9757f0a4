"""The execution engine: in process, a local Dask cluster and an existing scheduler agree;
chunk indices are streamed (a huge map allocates nothing per chunk up front)."""

from __future__ import annotations

import functools
import operator

import pytest

from fault_tolerance.engine import chunks as engine
from fault_tolerance.errors import FaultToleranceError, InputError

triple = functools.partial(operator.mul, 3)


def test_in_process_order_progress_and_consume():
    seen = []
    progress = lambda done, total, **info: seen.append((done, total, info))  # noqa: E731
    assert engine.map_chunks(triple, [4, 1, 7], progress=progress) == [12, 3, 21]
    assert seen == [(1, 3, {"unit": "chunks", "chunk": 4}), (2, 3, {"unit": "chunks", "chunk": 1}),
                    (3, 3, {"unit": "chunks", "chunk": 7})]
    got = []
    assert engine.map_chunks(triple, [4, 1], consume=lambda p, r: got.append((p, r))) == []
    assert got == [(0, 12), (1, 3)]


def test_ordered_consume_reorders_completion_order():
    got = []
    order = engine._Ordered(4, lambda p, r: got.append((p, r)))
    for pos in (2, 0, 3, 1):
        order.add(pos, pos * 10)
    assert got == [(0, 0), (1, 10), (2, 20), (3, 30)]


def test_bad_arguments():
    with pytest.raises(InputError, match="not both"):
        engine.map_chunks(triple, [1], workers=2, scheduler="tcp://127.0.0.1:8786")
    with pytest.raises(InputError, match="workers must be an integer >= 1"):
        engine.map_chunks(triple, [1], workers=0)


def test_cached_builds_once():
    calls = []
    key = ("test_cached_builds_once", 1)
    for _ in range(3):
        assert engine.cached(key, lambda: calls.append(1) or "value") == "value"
    assert calls == [1]


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_local_cluster_matches_in_process_and_propagates_errors(dask_cluster):
    seen = []
    # workers=1 starts and closes its own LocalCluster (the shared one is not used here; one
    # worker process is enough for the start/close path, the shared cluster has two)
    out = engine.map_chunks(triple, range(30), workers=1,
                            progress=lambda done, total, **info: seen.append((done, info["chunk"])))
    assert out == [3 * c for c in range(30)]
    assert [d for d, _ in seen] == list(range(1, 31))  # done counts up in completion order
    assert sorted(c for _, c in seen) == list(range(30))
    with pytest.raises(ZeroDivisionError):
        engine.map_chunks(functools.partial(operator.truediv, 1), [1, 0],
                          scheduler=dask_cluster.scheduler_address)


@pytest.mark.slow
def test_scheduler_unreachable_is_an_engine_error(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 0.2)
    with pytest.raises(engine.EngineError, match="could not connect") as info:
        engine.map_chunks(triple, [1], scheduler="tcp://127.0.0.1:9")
    assert isinstance(info.value, FaultToleranceError)


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_local_cluster_listens_on_loopback_only(dask_cluster):
    distributed = pytest.importorskip("distributed")
    import os

    cluster = dask_cluster  # engine.local_cluster(2), shared by the session's Dask tests
    with distributed.Client(cluster) as client:
        env = client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                  os.environ.get("OPENBLAS_NUM_THREADS")))
    # no forced malloc trimming; one BLAS thread, in both workers
    assert list(env.values()) == [(None, "1")] * 2
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    assert cluster.scheduler.http_server.address == "127.0.0.1"
    assert cluster.scheduler.http_server.port != 8787
    workers = cluster.scheduler_info["workers"]
    assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)


# ------------------------------------------------------------------ chunk indices streamed
class _Stop(Exception):
    pass


def _stop_at_three(c: int) -> int:
    if c == 3:
        raise _Stop
    return c


def test_in_process_range_of_a_trillion_chunks_is_not_materialized():
    # Before: list(range(10**12)) and [None] * 10**12 raised MemoryError (map --samples
    # 100000000000000 was killed by the OOM killer at 23 GB).
    got = []
    with pytest.raises(_Stop):
        engine.map_chunks(_stop_at_three, range(10**12), consume=lambda p, r: got.append(r))
    assert got == [0, 1, 2]


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_dask_submits_a_bounded_window_in_chunk_order(monkeypatch, reuse_dask_cluster):
    # workers=2 runs on the session's two-worker cluster (conftest.reuse_dask_cluster):
    # chunks complete in any order there, and consume still sees them in chunk order
    monkeypatch.setattr(engine, "WINDOW", 2)
    triple = functools.partial(operator.mul, 3)
    got = []
    assert engine.map_chunks(triple, range(9), workers=2,
                             consume=lambda p, r: got.append((p, r))) == []
    assert got == [(p, 3 * p) for p in range(9)]
    assert engine.map_chunks(triple, [5, 2, 8], workers=2) == [15, 6, 24]


# ------------------------------------------------------------------ the local cluster's size
@pytest.mark.slow  # the CLI's imports
def test_workers_above_four_per_cpu_are_refused_before_any_cluster_starts(run_cli):
    # Before: --workers 100000 built 100,000 nannies in this process, silently, for minutes.
    import os

    from fault_tolerance.engine.options import EngineOptions

    most = engine.max_local_workers()
    assert most == 4 * (os.cpu_count() or 1)
    for call in (lambda: engine.map_chunks(triple, [1], workers=most + 1),
                 lambda: EngineOptions(workers=100_000)):
        with pytest.raises(InputError, match=rf"workers must be at most {most} \(4 per CPU") as e:
            call()
        assert "'dask worker ADDRESS'" in str(e.value) and e.value.parameter == "workers"
    code, out, err = run_cli("map", "planar3r", "--samples", "1000", "--workers", "100000")
    assert (code, out) == (2, "")
    assert err == (f"error: --workers must be at most {most} (4 per CPU of this machine: a "
                   "local cluster starts one process per worker), got 100000; for a larger "
                   "cluster start 'dask scheduler' and 'dask worker ADDRESS' on each host, "
                   "and give --scheduler ADDRESS\n")


# ------------------------------------------------------------------ the workers' imports
class _FakeClient:
    """A client whose scheduler reports ``workers`` and whose workers answer ``answers``."""

    status = "running"

    def __init__(self):
        self.answers: dict[str, object] = {}
        self.runs = 0

    def scheduler_info(self, n_workers: int = 0) -> dict:
        return {"n_workers": len(self.answers), "total_threads": len(self.answers)}

    def run(self, fn, on_error: str = "raise") -> dict:
        self.runs += 1
        return dict(self.answers)


def test_the_watch_checks_the_imports_of_every_new_set_of_workers():
    # Before: a worker that cannot import fault_tolerance died on its first task and the run
    # reported "no Dask worker ... (all lost, or none started)" after 60 s.
    from fault_tolerance import __version__
    from fault_tolerance.engine import cluster

    client = _FakeClient()
    watch = cluster.Watch(client, "tcp://10.0.0.5:8786")
    client.answers = {"tcp://10.0.0.6:1": (True, __version__)}
    watch.check()
    watch.check()
    assert client.runs == 1  # once per change of the workers, not per poll
    client.answers["tcp://10.0.0.7:1"] = (False, "ModuleNotFoundError: No module named "
                                                 "'fault_tolerance'")
    with pytest.raises(cluster.WorkerImportError) as e:
        watch.check()
    assert str(e.value) == (
        "the Dask workers at tcp://10.0.0.5:8786 cannot import fault_tolerance: "
        "ModuleNotFoundError: No module named 'fault_tolerance' (worker tcp://10.0.0.7:1); "
        f"install it in the workers' environment (fault-tolerance {__version__}, the version "
        "of this process, on every worker host)")
    assert isinstance(e.value, engine.EngineError) and isinstance(e.value, FaultToleranceError)
    client.answers = {"tcp://10.0.0.8:1": (True, "0.0.1")}
    with pytest.raises(cluster.WorkerImportError, match=(
            f"worker tcp://10.0.0.8:1 has version 0.0.1, this process {__version__}")):
        cluster.Watch(client, "tcp://10.0.0.5:8786").check()


def test_a_worker_lost_during_the_import_check_is_not_an_import_failure():
    # stop 41's CI: a worker killed as the check ran answered CommClosedError, reported as
    # "the Dask workers ... cannot import fault_tolerance: CommClosedError(...)"
    from distributed.comm.core import CommClosedError

    from fault_tolerance import __version__
    from fault_tolerance.engine import cluster

    client = _FakeClient()
    client.answers = {"tcp://10.0.0.6:1": (True, __version__),
                      "tcp://10.0.0.7:1": CommClosedError("in <TCP (closed)>: reset by peer")}
    assert cluster.check_imports(client, "tcp://10.0.0.5:8786") == 1  # the lost one uncounted
    client.answers = {"tcp://10.0.0.7:1": TimeoutError("timed out")}
    assert cluster.check_imports(client, "tcp://10.0.0.5:8786") == 0
    client.answers = {"tcp://10.0.0.9:1": RuntimeError("cannot unpickle the probe")}
    with pytest.raises(cluster.WorkerImportError, match="RuntimeError"):  # not a lost link
        cluster.check_imports(client, "tcp://10.0.0.5:8786")


class _PluginClient:
    """A client whose ``register_plugin`` raises the listed errors first, then succeeds."""

    status = "running"

    def __init__(self, errors):
        self.errors, self.calls, self.removed = list(errors), 0, []

    def register_plugin(self, plugin, name):
        self.calls += 1
        if self.errors:
            raise self.errors.pop(0)

    def unregister_worker_plugin(self, name):
        self.removed.append(name)


def test_a_worker_lost_during_the_warm_up_broadcast_is_not_a_failed_warm_up():
    # stop 41's "left alone": a worker dying during register_plugin's broadcast was
    # reported as "could not warm up: CommClosedError(...)", the import check's race
    from distributed.comm.core import CommClosedError

    from fault_tolerance.engine import warmup

    lost = CommClosedError("in <TCP (closed) Scheduler Broadcast>: reset by peer")
    client = _PluginClient([lost])
    with warmup.registered(client, int, "tcp://10.0.0.5:8786"):
        pass
    assert client.calls == 2 and len(client.removed) == 1  # broadcast again, then removed
    client = _PluginClient([lost, TimeoutError("timed out"), lost, lost])
    ran = []
    with warmup.registered(client, int, "tcp://10.0.0.5:8786"):
        ran.append(True)  # the run goes on: warming up saves time, results do not need it
    assert ran and client.calls == warmup.REGISTER_TRIES
    for error, expected in ((FileNotFoundError("robots/arm.urdf"), "could not warm up"),
                            (RuntimeError("boom"), "before the run: boom")):
        client = _PluginClient([error])  # the plugin's own failure, an OSError included
        with (pytest.raises(warmup.EngineError, match=expected),
              warmup.registered(client, int, "tcp://10.0.0.5:8786")):
            pass
        assert client.calls == 1


def test_the_import_probe_runs_where_fault_tolerance_cannot_be_imported(tmp_path):
    # The probe travels pickled by value: a worker without the package can run it.
    import subprocess
    import sys

    import cloudpickle

    from fault_tolerance.engine import cluster

    shadow = tmp_path / "fault_tolerance"
    shadow.mkdir()
    (shadow / "__init__.py").write_text("raise ImportError('not installed here')\n")
    (tmp_path / "probe.pkl").write_bytes(cloudpickle.dumps(cluster._import_probe()))
    code = ("import pickle, sys; print(pickle.loads(open(sys.argv[1], 'rb').read())())")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "probe.pkl")],
                         env={"PYTHONPATH": str(tmp_path)}, capture_output=True, text=True,
                         check=True, cwd=tmp_path).stdout
    assert out == "(False, 'ImportError: not installed here')\n"
    from fault_tolerance import __version__

    assert cluster._import_probe()() == (True, __version__)


# ------------------------------------------------------------------ the warm-up plugin
def _warm_up_plugins(cluster, settle: set[str] | None = None) -> set[str]:
    """The warm-up plugins on the scheduler; with ``settle``, waited for (up to 5 s) to be
    those again (the unregistration reaches the scheduler as a message)."""
    import time

    deadline = time.monotonic() + 5.0
    while True:
        names = {name for name in cluster.scheduler.worker_plugins
                 if name.startswith("fault-tolerance-warmup")}
        if settle is None or names == settle or time.monotonic() > deadline:
            return names
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_the_warm_up_plugin_is_removed_when_the_run_ends(dask_cluster):
    # Before: 'fault-tolerance-warmup' stayed on the scheduler after every run (also a
    # failed one), and every worker joining later ran the old run's warm() or failed to start.
    import importlib

    address = dask_cluster.scheduler_address
    # the session's cluster may hold the plugin of a run another test interrupted (a client
    # killed by a signal cannot clean up): each run here must leave the set as it found it
    before = _warm_up_plugins(dask_cluster)
    warm = functools.partial(int)  # a warm() every worker can run
    assert engine.map_chunks(triple, range(4), scheduler=address, warm=warm) == [0, 3, 6, 9]
    assert _warm_up_plugins(dask_cluster, before) == before
    with pytest.raises(ZeroDivisionError):  # a failed run
        engine.map_chunks(functools.partial(operator.truediv, 1), [1, 0], scheduler=address,
                          warm=warm)
    assert _warm_up_plugins(dask_cluster, before) == before
    broken = functools.partial(importlib.import_module, "no_such_module_for_this_test")
    with pytest.raises(engine.EngineError) as e:  # a warm() that fails on the workers
        engine.map_chunks(triple, [1], scheduler=address, warm=broken)
    assert str(e.value).startswith(
        f"the Dask workers at {address} could not warm up (load the mechanism, the kernel) "
        "before the run: ")
    assert "No module named 'no_such_module_for_this_test'" in str(e.value)
    assert _warm_up_plugins(dask_cluster, before) == before
