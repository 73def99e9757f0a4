"""ft.map: joint-space statistics and voxels against a brute-force column-deletion loop."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.numerics import ZERO_TOL
from fault_tolerance.errors import InputError
from fault_tolerance.io.documents import to_json
from fault_tolerance.mapping import map as ft_map
from fault_tolerance.mapping.reductions import RHO_BINS
from fault_tolerance.sampling import chunk_configurations, chunk_count, joint_box, unit_chunk
from tests.helpers import DATA
from tests.oracles import all_rho_by_deletion


def _samples(mech, samples, chunk_size, seed):
    box = joint_box(mech)
    lo, hi = box.lower, box.upper
    return np.concatenate([
        chunk_configurations(lo, hi, seed, c, chunk_size, samples)
        for c in range(chunk_count(samples, chunk_size))
    ])


@pytest.mark.slow
def test_chunks_depend_on_seed_and_index_only():
    a = unit_chunk(7, 3, 5, 64)
    assert np.array_equal(a, unit_chunk(7, 3, 5, 64))
    assert not np.array_equal(a, unit_chunk(7, 3, 6, 64))
    assert not np.array_equal(a, unit_chunk(7, 4, 5, 64))
    assert np.array_equal(unit_chunk(7, 3, 5, 10), a[:10])  # the last chunk is a prefix
    assert a.min() >= 0 and a.max() < 1
    mech = ft.load("panda", geometry=False)  # the kinematics only: no meshes
    qs = _samples(mech, 300, 128, 0)
    assert qs.shape == (300, 7)
    assert np.all(qs >= mech.lower) and np.all(qs <= mech.upper)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["table2-7r", "panda"])
def test_statistics_match_column_deletion_loop(name):
    samples, chunk, seed, voxel = 240, 100, 7, 0.4
    res = ft_map(name, samples=samples, max_failures=2, seed=seed, chunk_size=chunk,
                 voxel=voxel, min_manipulability=0.05)
    mech = ft.load(name, geometry=False)
    qs = _samples(mech, samples, chunk, seed)
    r = mech.r
    worst = np.empty((samples, 2))
    arg = np.empty((samples, 2), dtype=int)
    rho1 = np.empty((samples, mech.n))
    sig = np.empty(samples)
    w = np.empty(samples)
    tips = np.empty((samples, 3))
    for b, q in enumerate(qs):  # one configuration at a time
        J = mech.jacobian(q)
        for f in (1, 2):
            rho = all_rho_by_deletion(J, f)
            worst[b, f - 1] = rho.min()
            arg[b, f - 1] = np.argmin(rho)
        rho1[b] = all_rho_by_deletion(J, 1)
        s = np.linalg.svd(J, compute_uv=False)
        sig[b], w[b] = s[-1], np.prod(s)
        tips[b] = mech.tip_pose(q).translation
    assert res.samples == samples and res.singular_fraction == 0.0
    for f in (1, 2):
        lvl = res.levels[f - 1]
        x = worst[:, f - 1]
        assert lvl.bound == pytest.approx(ft.bound(mech.n, r, f))
        assert lvl.worst == pytest.approx(x.min(), abs=1e-9)
        assert lvl.best == pytest.approx(x.max(), abs=1e-9)
        assert lvl.mean == pytest.approx(x.mean(), abs=1e-9)
        assert lvl.std == pytest.approx(x.std(), abs=1e-7)
        hist = np.bincount(np.clip((x * RHO_BINS).astype(int), 0, RHO_BINS - 1),
                           minlength=RHO_BINS)
        near_edge = np.sum(np.abs(x * RHO_BINS - np.round(x * RHO_BINS)) < 1e-6)
        assert np.abs(lvl.histogram - hist).sum() <= 2 * near_edge
        assert lvl.histogram.sum() == samples
        assert lvl.fraction_at_threshold == np.mean(x >= res.threshold * lvl.bound)
        if f <= r:
            expected = np.bincount(arg[:, f - 1], minlength=comb(mech.n, f)) / samples
            np.testing.assert_array_equal(lvl.worst_fraction, expected)
            assert lvl.corr_sigma_min == pytest.approx(np.corrcoef(x, sig)[0, 1], abs=1e-7)
            assert lvl.corr_manipulability == pytest.approx(np.corrcoef(x, w)[0, 1], abs=1e-7)
        else:  # f > r: every rho is 0
            assert lvl.best == pytest.approx(0.0, abs=1e-7) and lvl.bound == 0.0
    np.testing.assert_array_equal(res.critical_fraction, (rho1 < ZERO_TOL).mean(axis=0))
    assert res.sigma_min.min == pytest.approx(sig.min(), rel=1e-9)
    assert res.sigma_min.mean == pytest.approx(sig.mean(), rel=1e-9)
    assert res.manipulability.max == pytest.approx(w.max(), rel=1e-9)
    # voxels: dictionary of cells from the brute-force tips
    cells: dict[tuple, list[int]] = {}
    for b, p in enumerate(tips):
        cells.setdefault(tuple(np.floor(p / voxel).astype(int)), []).append(b)
    ws = res.workspace
    assert ws.count.sum() == samples and len(ws.count) == len(cells)
    for k, center in enumerate(ws.centers):
        members = cells[tuple(np.floor(center / voxel).astype(int))]
        assert ws.count[k] == len(members)
        assert ws.best[k] == pytest.approx(worst[members, 0].max(), abs=1e-9)
        assert ws.mean[k] == pytest.approx(worst[members, 0].mean(), abs=1e-9)
        above = [b for b in members if w[b] >= 0.05]
        if above:
            assert ws.best_floor[k] == pytest.approx(worst[above, 0].max(), abs=1e-9)
        else:
            assert np.isnan(ws.best_floor[k])
    thr = res.threshold * res.levels[0].bound
    assert res.workspace_fraction == pytest.approx(np.mean(ws.best >= thr))


def test_result_does_not_depend_on_order_of_merging_counts():
    """Chunks merged in another order give the same counts, extremes and voxel keys."""
    from fault_tolerance.mapping.run import ChunkPlan, chunk_partial

    mech = ft.load("table2-7r")
    box = joint_box(mech)
    lo, hi = box.lower, box.upper
    plan = ChunkPlan(robot=None, lower=tuple(lo), upper=tuple(hi), seed=1, chunk_size=64,
                     samples=256, max_failures=1, voxel=0.5, planar=False, floor=0.0)
    parts = [chunk_partial(plan, c, mech) for c in range(4)]
    a = parts[0][0].merge(parts[1][0]).merge(parts[2][0]).merge(parts[3][0])
    b = parts[3][0].merge(parts[1][0]).merge(parts[0][0]).merge(parts[2][0])
    for field in ("rho_hist", "rho_min", "rho_max", "worst_counts", "sig_hist", "w_min"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    va = parts[0][1].merge(parts[1][1]).merge(parts[2][1]).merge(parts[3][1])
    vb = parts[2][1].merge(parts[3][1]).merge(parts[0][1]).merge(parts[1][1])
    for field in ("keys", "count", "best", "best_floor"):
        np.testing.assert_array_equal(getattr(va, field), getattr(vb, field))


def test_planar_small_map_stays_in_disc():
    h = 0.25
    res = ft_map(DATA / "planar4r.csv", task="planar", samples=4000, voxel=h)
    assert res.workspace.dims == 2 and res.m == 3 and res.n == 4
    c = res.workspace.centers
    assert np.all(np.linalg.norm(np.maximum(np.abs(c) - h / 2, 0.0), axis=1) <= 4.0)
    assert res.workspace.count.sum() == 4000
    mech = ft.load(DATA / "planar4r.csv", task="planar")
    tips = mech.tip_positions(_samples(mech, 4000, res.chunk_size, res.seed))
    assert np.all(np.linalg.norm(tips[:, :2], axis=1) <= 4.0 + 1e-12)
    assert np.allclose(tips[:, 2], 0.0)


# test_in_process_map_does_not_import_dask: in tests/test_import.py (one fresh interpreter).


@pytest.mark.slow
def test_planar_4r_oracle_disc_at_a_million_samples():
    """No tip outside the disc of radius 4; the non-empty cells are the disc within one ring."""
    h = 0.25
    res = ft_map(DATA / "planar4r.csv", task="planar", samples=1_000_000, voxel=h,
                 max_failures=1)
    c = res.workspace.centers
    near = np.linalg.norm(np.maximum(np.abs(c) - h / 2, 0.0), axis=1)  # nearest cell point
    far = np.linalg.norm(np.abs(c) + h / 2, axis=1)  # farthest cell point
    assert np.all(near <= 4.0)  # every non-empty cell meets the disc: no tip outside it
    grid = (np.arange(-int(4 / h) - 1, int(4 / h) + 1) + 0.5) * h
    gx, gy = np.meshgrid(grid, grid, indexing="ij")
    full = np.c_[gx.ravel(), gy.ravel()]
    inner = np.linalg.norm(np.abs(full) + h / 2, axis=1) <= 4.0 - h  # inside, one ring in
    have = {tuple(np.round(p / h - 0.5).astype(int)) for p in c}
    missing = [p for p in full[inner] if tuple(np.round(p / h - 0.5).astype(int)) not in have]
    assert not missing, f"{len(missing)} cells of the disc have no sample"
    assert far.max() > 4.0 - 2 * h  # the rim is reached within one ring
    assert res.levels[0].bound == pytest.approx(ft.bound(4, 1, 1))


def test_bad_arguments():
    with pytest.raises(InputError, match="samples must be an integer >= 1"):
        ft_map("panda", samples=0)
    with pytest.raises(InputError, match="voxel must be a positive"):
        ft_map("panda", samples=10, voxel=-1.0)
    with pytest.raises(InputError, match="voxel must be a number"):
        ft_map("panda", samples=10, voxel="big")
    with pytest.raises(InputError, match="threshold"):
        ft_map("panda", samples=10, threshold=2.0)
    with pytest.raises(InputError,
                       match=r"max_failures must be <= 7 \(cannot fail 8 of 7 joints\), got 8"):
        ft_map("table2-7r", samples=10, max_failures=8)
    with pytest.raises(InputError, match="constant Jacobian"):
        ft_map("table1-gsp7", samples=10)
    with pytest.raises(InputError, match="in process only"):
        ft_map(ft.load("table2-7r"), samples=10, workers=2)


def test_a_task_singular_everywhere_fails_before_the_chunks(monkeypatch):
    """A planar arm with the 3-D position task: the error names the task and the planar one
    (not "use more --samples", which cannot help), before any chunk is evaluated."""
    from fault_tolerance.mapping import run as map_run

    def no_chunk(*args, **kwargs):
        raise AssertionError("a chunk ran")

    for name in ("chunk_with", "chunk_partial", "_pilot"):
        monkeypatch.setattr(map_run, name, no_chunk)
    with pytest.raises(InputError, match=r"singular at every one of 24 sampled configurations "
                       r"with task='position' \(the Jacobian's rank is at most 2 < m = 3\)"
                       r".*try task='planar-position'") as err:
        ft_map("planar4r", task="position", samples=200, voxel=0.2)
    assert err.value.parameter != "samples"


def _assert_identical(a, b):
    for field in a.stats.__dataclass_fields__:
        x, y = getattr(a.stats, field), getattr(b.stats, field)
        assert np.array_equal(x, y, equal_nan=True), field
    for field in ("centers", "count", "regular", "best", "mean", "best_floor"):
        x, y = getattr(a.workspace, field), getattr(b.workspace, field)
        assert np.array_equal(x, y, equal_nan=True), field
    assert to_json(a.to_dict()) == to_json(b.to_dict())


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_two_workers_bitwise_identical_to_in_process_panda_50k(reuse_dask_cluster):
    # workers=2 runs on the session's two-worker cluster (conftest.reuse_dask_cluster)
    # the default chunk size: arrays large enough for threaded BLAS in this process, while
    # Dask workers run BLAS single-threaded (a threaded dot product is not reproducible)
    kwargs = dict(samples=50_000, max_failures=1, seed=3, voxel=0.1)
    local = ft_map("panda", **kwargs)
    dask = ft_map("panda", workers=2, **kwargs)
    _assert_identical(local, dask)
    assert local.workspace.count.sum() == 50_000


def _cached_table2() -> int:
    """How many table2-7r mechanisms this process (a Dask worker) has loaded and cached."""
    from fault_tolerance.core import cache

    return sum(1 for key in cache._CACHE
               if key[0] == "mechanism" and key[1].source == "table2-7r")


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_killed_worker_chunk_is_recomputed(dask_cluster):
    # on the session's shared cluster (conftest.dask_cluster): its nanny restarts the killed
    # worker, and the test waits for it so that the later Dask tests see two workers again
    distributed = pytest.importorskip("distributed")
    import os
    import signal

    kwargs = dict(samples=24 * 512, max_failures=2, seed=5, voxel=0.2, chunk_size=512)
    local = ft_map("table2-7r", **kwargs)
    killed = []
    with distributed.Client(dask_cluster) as client:
        client.wait_for_workers(2, timeout=120)
        pids = client.run(os.getpid)

        def kill_one(done, total, **info):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:  # a worker with a chunk in flight: that chunk is lost
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(busy[0])

        try:
            remote = ft_map("table2-7r", scheduler=dask_cluster.scheduler_address,
                            progress=kill_one, **kwargs)
            cached = client.run(_cached_table2)  # each worker loaded the robot once
        finally:  # the scheduler dropped the killed worker (its chunk was recomputed)
            client.wait_for_workers(2, timeout=120)  # and the nanny's new one has joined
        assert cached and all(v == 1 for v in cached.values()), cached
    assert killed, "no worker was busy when the first chunk finished"
    _assert_identical(local, remote)


def test_length_scale_multiplies_prismatic_columns(tmp_path):
    path = tmp_path / "rrp.csv"
    path.write_text(
        "# name: rrpr\n# convention: standard\n"
        "alpha,a,theta,d,type,lower,upper\n"
        "1.2,0.5,0.3,0.2,R,-3,3\n"
        "0.7,0.4,-0.4,0.1,R,-3,3\n"
        "1.9,0.2,0.8,0.1,P,0,0.5\n"
        "0.5,0.3,0.2,0.3,R,-3,3\n"
    )
    scale = 3.0
    res = ft_map(path, task="position", samples=200, chunk_size=64, length_scale=scale,
                 voxel=0.1)
    mech = ft.load(path, task="position")
    assert mech.joint_types[2] == "prismatic"
    qs = _samples(mech, 200, 64, 0)
    cols = np.array([1.0, 1.0, scale, 1.0])
    worst = []
    for q in qs:
        J = mech.jacobian(q) * cols
        worst.append(all_rho_by_deletion(J, 1).min())
    assert res.levels[0].mean == pytest.approx(np.mean(worst), abs=1e-9)
    plain = ft_map(path, task="position", samples=200, chunk_size=64, voxel=0.1)
    assert plain.levels[0].mean != pytest.approx(res.levels[0].mean, abs=1e-6)


@pytest.mark.parametrize("samples, compiled", [(2000, False), (40_000, True)])
def test_workers_warm_the_compiled_kernel_only_for_chunks_that_run_it(samples, compiled,
                                                                     monkeypatch):
    # stop 37's audit: a 2000-sample map on 2 workers had each compile, for minutes, a
    # kernel its 2000-configuration chunks (below COMPILED_MIN_BATCH) never ran
    from fault_tolerance.batch import compiled as kernels
    from fault_tolerance.core.floor import DexterityFloor
    from fault_tolerance.engine.options import EngineOptions
    from fault_tolerance.failures.model import FailureModel
    from fault_tolerance.mapping.chunk import runs_compiled
    from fault_tolerance.mapping.plan import plan_map
    from fault_tolerance.mapping.run import MapSettings

    monkeypatch.setattr(kernels, "available", lambda: True)
    monkeypatch.delenv(kernels.ENV, raising=False)  # the rule of "auto", whatever the shell's
    mech = ft.load("table2-7r")
    plan, _ = plan_map(mech, None, MapSettings(samples=samples), FailureModel(),
                       DexterityFloor(0.0), EngineOptions())
    assert runs_compiled(plan, mech) is compiled
