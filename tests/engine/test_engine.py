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
