"""The workspace fraction's bootstrap interval: binomial draws are the resampling bootstrap.

Resampling N voxels of a 0/1 vector with replacement counts its ones as Binomial(N, mean),
so the interval drawn from the binomial is the resampling bootstrap's (stop 35: the (1000,
N) draws took 0.2 s of a 10^4-sample map's 1.0 s process).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.mapping.result import COVERAGE, WorkspaceMap


def _map(best: np.ndarray) -> WorkspaceMap:
    V = best.size
    return WorkspaceMap(size=0.1, dims=3, centers=np.zeros((V, 3)), count=np.ones(V, int),
                        regular=np.ones(V, int), best=best, mean=best, best_floor=best)


def test_the_interval_is_the_resampling_bootstrap() -> None:
    rng = np.random.default_rng(3)
    best = np.where(rng.random(600) < 0.3, 0.6, 0.1)  # 30 % of the voxels at least 0.5
    best[:20] = np.nan  # voxels without a regular sample count as misses
    lo, hi = _map(best).fraction_interval(0.5)
    hit = (np.nan_to_num(best, nan=-1.0) >= 0.5).astype(float)
    draws = rng.integers(0, hit.size, size=(4_000, hit.size))
    tail = 100 * (1 - COVERAGE) / 2
    ref_lo, ref_hi = np.percentile(hit[draws].mean(axis=1), [tail, 100 - tail])
    assert abs(lo - ref_lo) <= 0.008 and abs(hi - ref_hi) <= 0.008
    assert lo < hit.mean() < hi
    # seeded: the same interval twice; all hits or none: a point interval
    assert _map(best).fraction_interval(0.5) == (lo, hi)
    assert _map(np.full(50, 0.9)).fraction_interval(0.5) == (1.0, 1.0)
    assert _map(np.full(50, 0.1)).fraction_interval(0.5) == (0.0, 0.0)
