"""Rank's measures (ranking/measures.py): the exact mean and 5 % quantile, in bounded memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from fault_tolerance.ranking import rank
from fault_tolerance.ranking.measures import finalize, keep_count, merge, reduce_block


def test_running_merge_is_the_exact_quantile_and_the_exact_mean():
    rng = np.random.default_rng(3)
    values = rng.random((2, 1000, 5))
    values[0, ::7, 2] = np.nan
    singular = np.isnan(values[..., 2])
    k = keep_count(1000)
    parts = [reduce_block(values[:, i: i + 64], singular[:, i: i + 64], k)
             for i in range(0, 1000, 64)]
    acc = parts[0]
    for p in parts[1:]:
        acc = merge([acc, p])
    got = finalize(acc)
    assert np.array_equal(got, finalize(merge(parts)), equal_nan=True)
    for c in range(2):
        for q in range(5):
            v = values[c, :, q]
            v = v[~np.isnan(v)]
            assert got[c, 2 * q] == pytest.approx(v.mean(), rel=1e-12)
            assert got[c, 2 * q + 1] == pytest.approx(np.quantile(v, 0.05), rel=1e-12)


@pytest.mark.slow
def test_quantile_state_does_not_grow_with_the_number_of_sample_blocks():
    # Before: every sample block's k smallest values (k = 5 % of all samples) waited for
    # one merge, O(samples^2 / block) memory: 225 MB peak at 200,000 samples in blocks of
    # 1024. Same property, small: 8 and 64 blocks of 64 samples. Waiting for one merge
    # (the old driver, checked by hand) grows the peak by 1.18 MB from 512 to 4096 samples;
    # merging as blocks arrive grows it by the k smallest values alone (0.03 MB).
    rank("eq11-jacobian", orders=1, samples=128, sample_block=64)  # imports and caches
    peaks = []
    for samples in (512, 4096):
        tracemalloc.start()
        try:
            rank("eq11-jacobian", orders=1, samples=samples, sample_block=64)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    assert peaks[1] - peaks[0] < 0.3 * 2**20, peaks
