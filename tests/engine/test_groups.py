"""Tasks of several chunks merged on the worker, and workers that warm up once (issue 26)."""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np
import pytest

from fault_tolerance.engine.chunks import grouped, map_chunks
from fault_tolerance.io.documents import to_json
from fault_tolerance.mapping.chunk import MAX_GROUP, TASK_CONFIGURATIONS, task_group
from fault_tolerance.mapping.run import map as ft_map


def _chunk_value(c: int) -> list[int]:
    return [c]


def _concat(a: list[int], b: list[int]) -> list[int]:
    return a + b


def test_grouped_tasks_merge_their_chunks_in_order():
    """Groups of consecutive chunks, merged left to right; consume sees one result per group
    in group order, progress every chunk (the last group may be short)."""
    got, ticks = [], []
    out = map_chunks(_chunk_value, range(10), merge=_concat, group=4,
                     consume=lambda pos, part: got.append((pos, part)),
                     progress=lambda done, total, **info: ticks.append((done, total,
                                                                        info["chunk"])))
    assert out == []
    assert got == [(0, [0, 1, 2, 3]), (1, [4, 5, 6, 7]), (2, [8, 9])]
    assert ticks == [(k + 1, 10, k) for k in range(10)]
    assert map_chunks(_chunk_value, [7, 3, 5], merge=_concat, group=2) == [[7, 3], [5]]
    assert grouped(_chunk_value, _concat, range(3, 6)) == [3, 4, 5]
    assert map_chunks(_chunk_value, range(3), merge=_concat, group=1) == [[0], [1], [2]]


def test_task_group_is_from_the_chunk_size_alone():
    """Up to TASK_CONFIGURATIONS configurations and MAX_GROUP chunks per task, whatever the
    number of samples (a time-limited map's prefix of whole tasks is a map of its own)."""
    for samples in (1000, 10**6, 10**12):
        assert task_group(SimpleNamespace(samples=samples, chunk_size=2**15)) == min(
            MAX_GROUP, TASK_CONFIGURATIONS // 2**15)
    assert task_group(SimpleNamespace(samples=10**6, chunk_size=2**19)) == 1
    assert task_group(SimpleNamespace(samples=10**6, chunk_size=512)) == MAX_GROUP


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_grouped_map_is_the_same_in_process_and_on_workers(reuse_dask_cluster):
    """A map whose tasks hold 8 chunks each (merged on the workers) gives the same bits in
    process and on two workers."""
    kwargs = dict(samples=512 * 64, max_failures=2, seed=7, voxel=0.2, chunk_size=512)
    assert task_group(SimpleNamespace(samples=512 * 64, chunk_size=512)) == 8
    local = ft_map("table2-7r", **kwargs)
    dask = ft_map("table2-7r", workers=2, **kwargs)
    for field in local.stats.__dataclass_fields__:
        x, y = getattr(local.stats, field), getattr(dask.stats, field)
        assert np.array_equal(x, y, equal_nan=True), field
    assert to_json(local.to_dict()) == to_json(dask.to_dict())
    assert local.stats.samples == 512 * 64


def test_warm_plugin_runs_its_callable():
    """The worker plugin's setup runs the warm-up (here without a cluster)."""
    pytest.importorskip("distributed")
    from fault_tolerance.engine.warmup import Warmup

    calls: list[int] = []
    Warmup(functools.partial(calls.append, 1)).setup(worker=None)
    assert calls == [1]
