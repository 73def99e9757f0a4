"""The r >= 2 per-point optimum: spread starts and neighbour seeding (benchmarks/optimal_gap.py).

The planar 4R (links 1, 1, 1, 1.307 m, no limits) in the position task has r = 2; its
self-motion at p is two free angles, the absolute angles of links 1 and 2, with links 3
and 4 in closed form (both elbows): the oracle is a brute force over a fine grid of them,
refined by Nelder-Mead, with the map's floor. It never uses the package's optimizer.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

import fault_tolerance as ft
from fault_tolerance.mapping.optimal import OptimalSettings, optimal_map
from fault_tolerance.mapping.optimal.neighbours import (
    SEED_NEIGHBOURS,
    neighbour_starts,
    neighbour_table,
    seed_from_neighbours,
)
from fault_tolerance.mapping.optimal.optimum import TargetOptima, optimize_targets
from fault_tolerance.mapping.optimal.starts import directions, predicted, spread_starts
from fault_tolerance.robot.task import task_targets

LINKS = np.array([1.0, 1.0, 1.0, 1.307])
MAP = dict(task="planar-position", cell=1.0, samples=2000)


def _closed_form(p, phi1, phi2, elbow):
    """(absolute angles (K, 4), ok (K,)) of the planar 4R at p from links 1, 2's angles."""
    a = LINKS
    px = p[0] - a[0] * np.cos(phi1) - a[1] * np.cos(phi2)
    py = p[1] - a[0] * np.sin(phi1) - a[1] * np.sin(phi2)
    c4 = (px * px + py * py - a[2] ** 2 - a[3] ** 2) / (2 * a[2] * a[3])
    t4 = elbow * np.arccos(np.clip(c4, -1.0, 1.0))
    phi3 = np.arctan2(py, px) - np.arctan2(a[3] * np.sin(t4), a[2] + a[3] * np.cos(t4))
    return np.stack([phi1, phi2, phi3, phi3 + t4], axis=-1), np.abs(c4) <= 1.0


def _worst(phis, floor):
    """Worst-case rho_1 of absolute angles (K, 4) by the 2 x 4 Jacobian's SVD; -1 below floor."""
    J = np.zeros((len(phis), 2, 4))
    for i in range(4):
        for k in range(i, 4):
            J[:, 0, i] -= LINKS[k] * np.sin(phis[:, k])
            J[:, 1, i] += LINKS[k] * np.cos(phis[:, k])
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    rho = np.linalg.norm(vt[:, 2:, :], axis=1)
    return np.where(np.prod(s, axis=1) >= floor, rho.min(axis=1), -1.0)


def _oracle(radius: float, floor: float, grid: int = 160, top: int = 5) -> float:
    """The best worst-case rho_1 at distance ``radius`` from the base (joint 1 is free)."""
    p = np.array([radius, 0.0])
    ph = np.linspace(-np.pi, np.pi, grid, endpoint=False)
    P1, P2 = (g.ravel() for g in np.meshgrid(ph, ph, indexing="ij"))
    best = -1.0
    for elbow in (1.0, -1.0):
        phis, ok = _closed_form(p, P1, P2, elbow)
        V = np.where(ok, _worst(phis, floor), -1.0).reshape(grid, grid)
        peak = V > -1.0
        for d1 in (-1, 0, 1):
            for d2 in (-1, 0, 1):
                peak &= np.roll(np.roll(V, d1, axis=0), d2, axis=1) <= V
        idx = np.flatnonzero(peak.ravel())

        def f(x, elbow=elbow):
            ph_, ok_ = _closed_form(p, x[:1], x[1:], elbow)
            return 1.0 if not ok_[0] else -float(_worst(ph_, floor)[0])

        for k in idx[np.argsort(-V.ravel()[idx])][:top]:
            res = minimize(f, [P1[k], P2[k]], method="Nelder-Mead",
                           options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 2000})
            best = max(best, float(V.ravel()[k]), -float(res.fun))
    return best


@pytest.fixture(scope="module")
def planar4r_map():
    return optimal_map("planar4r", **MAP)


@pytest.mark.slow
def test_planar4r_map_is_within_0_02_of_the_brute_force(planar4r_map):
    g = planar4r_map.grid
    idx = np.flatnonzero(g.reachable)
    assert idx.size > 40 and planar4r_map.method == "ascent"
    radius = np.round(np.linalg.norm(g.centres[idx, :2], axis=1), 9)
    exact = {r: _oracle(r, planar4r_map.floor) for r in np.unique(radius)}
    gap = np.array([exact[r] for r in radius]) - np.nan_to_num(g.best[idx], nan=-1.0)
    # measured: largest 0.0052, 1 of 60 cells beaten by > 1e-3 (before the spread starts and
    # neighbour seeding: 0.066, 42 of 60)
    assert gap.max() <= 0.02
    assert gap.min() >= -1e-9  # the map's value is achieved: never above the optimum


@pytest.mark.slow
def test_map_never_falls_below_the_old_start_set(planar4r_map):
    g = planar4r_map.grid
    mech = ft.load("planar4r", task="planar-position")
    chunk = OptimalSettings().chunk  # the old start set, task by task as the map ran it
    old = np.concatenate([optimize_targets(mech, g.centres[k: k + chunk, :2],
                                           planar4r_map.floor, 32, 0, k // chunk,
                                           spread=False).value
                          for k in range(0, g.cells, chunk)])
    ok = ~np.isnan(old)
    assert ok.sum() > 40
    assert np.all(g.best[ok] >= old[ok] - 1e-12)
    assert np.sum(g.best[ok] > old[ok] + 1e-3) >= 5  # and it is better in places
    wc = ft.worst_case(mech, g.q[ok], max_failures=1)  # the values are the configurations'
    np.testing.assert_allclose(wc.worst[:, 0], g.best[ok], atol=1e-9)
    assert np.all(wc.manipulability >= planar4r_map.floor * (1 - 1e-9))


@pytest.mark.slow
def test_two_workers_give_the_in_process_planar4r_map(planar4r_map, reuse_dask_cluster):
    dask = optimal_map("planar4r", workers=2, **MAP)
    np.testing.assert_array_equal(planar4r_map.grid.best, dask.grid.best)
    np.testing.assert_array_equal(planar4r_map.grid.q, dask.grid.q)


def test_neighbour_table_lists_the_3x3_minus_centre_neighbours():
    index = np.array([[0, 0], [1, 0], [0, 1], [5, 5], [1, 1]])
    table = neighbour_table(index)
    for i, row in enumerate(index):
        want = sorted(j for j, other in enumerate(index)
                      if j != i and np.abs(other - row).max() == 1)
        assert sorted(v for v in table[i] if v >= 0) == want
    assert table.shape == (5, 8)


def test_neighbour_starts_take_the_best_better_active_neighbours():
    index = np.array([[i, 0] for i in range(7)])  # a row of cells
    table = neighbour_table(index)
    value = np.array([0.5, 0.9, 0.1, 0.2, np.nan, 0.3, 0.3])
    q = np.arange(7.0)[:, None] * np.ones((1, 2))
    reach = np.array([True] * 6 + [True])
    rows, starts = neighbour_starts(table, 1, value, q, reach, np.ones(7, bool))
    # 0 <- 1; 2 <- 1, 3; 3 <- nothing better (4 is NaN); 4 (NaN) <- 3, 5; 5, 6 equal
    assert rows.tolist() == [0, 2, 4]
    got = [sorted(int(v) for v in s[:, 0] if not np.isnan(v)) for s in starts]
    assert got == [[1], [1, 3], [3, 5]]
    rows, _ = neighbour_starts(table, 1, value, q, reach, np.arange(7) == 3)
    assert rows.tolist() == [2, 4]  # only the active cell 3 seeds
    assert SEED_NEIGHBOURS >= 2


def test_neighbour_seeding_only_raises_values_and_stops():
    index = np.array([[i, 0] for i in range(5)])
    value = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    q = np.zeros((5, 1))
    calls = []

    def run(rows, starts):  # a polish that reaches 0.9 of the start's cell value
        calls.append(rows.tolist())
        got = 0.9 * np.nanmax(starts[:, :, 0], axis=1)
        return TargetOptima(np.ones(len(rows), bool), got, got[:, None],
                            np.zeros(len(rows), np.int64))

    q[:, 0] = value
    done = seed_from_neighbours(run, neighbour_table(index), 1, value, q,
                                np.ones(5, bool))
    np.testing.assert_allclose(value, 0.9 ** np.arange(5))
    assert calls == [[1], [2], [3], [4]] and done == 4  # a wave, then nothing to seed


def test_spread_starts_are_best_first_and_apart():
    q = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 0.0], [2 * np.pi - 0.05, 0.0], [3.0, 0.0]])
    score = np.array([0.9, 0.8, 0.7, 0.95, -1.0])
    got = spread_starts(q, score, np.array([True, True]), count=3, apart=0.3)
    assert got.tolist() == [3, 2]  # 0 and 1 are within 0.3 rad of 3 (wrapped); 4 never


def test_prediction_at_step_zero_is_the_worst_case_and_directions_are_unit():
    mech = ft.load("planar4r", task="planar-position")
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (6, 4))
    tg = task_targets(mech, mech.tip_positions(q)[:, :2])
    np.testing.assert_allclose(predicted(mech, tg, q, step=0.0),
                               ft.worst_case(mech, q, max_failures=1).worst[:, 0], atol=1e-12)
    assert np.all(predicted(mech, tg, q) >= predicted(mech, tg, q, step=0.0))
    for r in (2, 3, 4):
        u = directions(r)
        np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0)
        assert u.shape == ((24, 2) if r == 2 else (2 * r * r, r))
