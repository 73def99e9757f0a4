"""Issue 25: the per-point optimal map (``ft.optimal_map``, mapping/optimal)."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.mapping.optimal import OptimalSettings, optimal_map
from fault_tolerance.mapping.optimal.cells import cell_targets, tool_rotations
from fault_tolerance.mapping.optimal.optimum import optimize_targets
from fault_tolerance.robot.task import task_coordinates, task_targets
from tests.helpers import DATA

PLANAR3R = str(DATA / "planar3r.csv")
LINKS = (1.0, 0.8, 0.5)


def _brute_force(p: np.ndarray, floor: float, count: int = 200_001) -> float:
    """The best worst-case rho_1 of the planar 3R (links 1, 0.8, 0.5) at p, by brute force.

    Every configuration reaching p: the last link at angle phi (a fine grid), the wrist at
    p - l3 (cos phi, sin phi), both elbows of the 2R inverse kinematics; rho_i = |n_i| for
    the unit null vector n of the 2 x 3 position Jacobian; no joint limits.
    """
    l1, l2, l3 = LINKS
    phi = np.linspace(-np.pi, np.pi, count)
    w = p[None, :] - l3 * np.column_stack([np.cos(phi), np.sin(phi)])
    d2 = np.sum(w * w, axis=1)
    c2 = (d2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    ok = np.abs(c2) <= 1.0
    best = -1.0
    for sign in (1.0, -1.0):
        t2 = sign * np.arccos(np.clip(c2[ok], -1, 1))
        t1 = np.arctan2(w[ok, 1], w[ok, 0]) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2))
        a1, a2, a3 = t1, t1 + t2, phi[ok]
        # columns of the position Jacobian: d p / d theta_i
        J = np.zeros((a1.size, 2, 3))
        for i in range(3):
            for k, (ak, lk) in enumerate(zip((a1, a2, a3), LINKS)):
                if k >= i:
                    J[:, 0, i] -= lk * np.sin(ak)
                    J[:, 1, i] += lk * np.cos(ak)
        nvec = np.cross(J[:, 0], J[:, 1])
        norm = np.linalg.norm(nvec, axis=1)
        w_j = norm  # w(J) of a 2 x 3 Jacobian is the norm of the cross product of its rows
        rho = np.abs(nvec) / norm[:, None]
        worst = np.where(w_j >= floor, rho.min(axis=1), -1.0)
        best = max(best, float(worst.max()))
    return best


@pytest.fixture(scope="module")
def planar_map():
    return optimal_map(PLANAR3R, task="planar", cell=0.5, refine=2, min_manipulability=0.05)


def test_planar3r_cells_equal_the_brute_force_optimum(planar_map):
    g = planar_map.grid
    ok = ~np.isnan(g.best)
    assert ok.sum() >= 60
    for c, v in zip(g.centres[ok][::3], g.best[ok][::3]):
        exact = _brute_force(c[:2], 0.05)
        assert v >= exact - 1e-9  # refined along the manifold: never below a grid point
        assert v == pytest.approx(exact, abs=2e-4)  # the brute force's grid resolution


def test_planar3r_unreachable_cells_are_empty(planar_map):
    g = planar_map.grid
    radius = np.linalg.norm(g.centres[:, :2], axis=1)
    assert not g.reachable[radius > sum(LINKS) + 1e-9].any()
    assert np.all(np.isnan(g.best[~g.reachable]))
    assert np.all(g.reachable[radius < sum(LINKS) - 0.05])
    # the best configuration reaches its cell
    ok = ~np.isnan(g.best)
    mech = ft.load(PLANAR3R, task="planar-position")
    tips = task_coordinates(mech, g.q[ok])
    np.testing.assert_allclose(tips, g.centres[ok][:, :2], atol=1e-9)


def test_region_fraction_converges_within_its_stated_error():
    res = optimal_map(PLANAR3R, task="planar", cell=0.25, refine=3, threshold=0.75)
    a, b = res.grids[-2:]
    assert [g.size for g in res.grids] == [1.0, 0.5, 0.25]
    assert abs(a.fraction - b.fraction) <= b.error
    assert res.converged is True
    assert 0 < b.fraction < 1  # the level cuts the region (a real check)


def test_panda_cell_with_fixed_orientation_equals_search_pose():
    """The map's optimum at a cell is search --pose's (the same objective and floor) or
    higher (search missed the global optimum; the engine traces every component)."""
    mech = ft.load("panda")
    q0 = np.array([0.3, -0.2, 0.5, -1.1, -0.4, 1.2, 0.6])
    x = task_coordinates(mech, q0[None])[0]
    floor = 0.02
    opt = optimize_targets(mech, x[None], floor, 32, 0)
    found = ft.search(mech, pose=x, max_failures=1, starts=40, min_manipulability=floor)
    assert opt.reachable[0]
    assert opt.value[0] >= found.level(1).worst - 1e-7
    assert opt.value[0] == pytest.approx(found.level(1).worst, abs=1e-4)
    wc = ft.worst_case(mech, opt.q[0][None], max_failures=1)
    assert wc.manipulability[0] >= floor and wc.worst[0, 0] == pytest.approx(opt.value[0])


def test_panda_position_cell_equals_search_pose():
    mech = ft.load("panda", task="position")
    x = task_coordinates(mech, np.array([[-0.5, 0.4, 0.1, -1.5, 0.7, 0.9, -0.3]]))[0]
    opt = optimize_targets(mech, x[None], 0.01, 32, 0)
    found = ft.search(mech, pose=x, max_failures=1, starts=40, min_manipulability=0.01)
    assert opt.value[0] == pytest.approx(found.level(1).worst, abs=1e-6)


def test_tool_axis_targets_point_the_axis_and_take_the_best_roll():
    axis = np.array([0.0, 0.6, -0.8])
    R = tool_rotations(axis, 6)
    np.testing.assert_allclose(R[:, :, 2], np.tile(axis, (6, 1)), atol=1e-12)
    np.testing.assert_allclose(np.einsum("bij,bkj->bik", R, R), np.tile(np.eye(3), (6, 1, 1)),
                               atol=1e-12)
    settings = OptimalSettings(tool_axis=tuple(axis), rolls=6)
    targets, cell, roll = cell_targets(np.array([[0.4, 0.1, 0.4]]), "spatial", settings)
    mech = ft.load("panda")
    got = task_targets(mech, targets).rotations
    np.testing.assert_allclose(got, R, atol=1e-12)
    assert cell.tolist() == [0] * 6 and roll[1] == pytest.approx(np.pi / 3)
    res = optimal_map(mech, tool_axis=tuple(axis), rolls=6, slice=("z", 0.4), cell=0.4,
                      samples=4096, min_manipulability=0)
    g = res.grid
    k = int(np.nanargmax(g.best))
    per_roll = optimize_targets(mech, cell_targets(g.centres[k:k + 1], "spatial", settings)[0],
                                0.0, 32, 0).value
    assert g.best[k] == pytest.approx(np.nanmax(per_roll), abs=1e-12)


def test_two_workers_give_the_in_process_map(reuse_dask_cluster):
    # workers=2 runs on the session's two-worker cluster (conftest.reuse_dask_cluster)
    kw = dict(task="planar", cell=0.5, refine=2, min_manipulability=0.05)
    local = optimal_map(PLANAR3R, **kw)
    dask = optimal_map(PLANAR3R, workers=2, **kw)
    for a, b in zip(local.grids, dask.grids):
        np.testing.assert_array_equal(a.best, b.best)
        np.testing.assert_array_equal(a.q, b.q)
    assert local.to_dict()["fraction"] == dask.to_dict()["fraction"]


def test_counts_past_memory_are_refused_by_the_settings():
    """Stop 40's audit: huge refine and samples hung, huge seeds and rolls raised numpy's or
    the Sobol sampler's ValueError; the most that is held is the bound."""
    from fault_tolerance.mapping.optimal.settings import MAX_REFINE, MAX_ROLLS, MAX_SAMPLES

    ok = OptimalSettings(cell=0.5, refine=MAX_REFINE, rolls=MAX_ROLLS, samples=MAX_SAMPLES)
    assert (ok.refine, ok.rolls, ok.samples) == (30, 360, 10_000_000)
    assert ok.sizes[0] == 0.5 * 2**29
    with pytest.raises(ft.InputError, match="refine takes 1 to 30 grids, got 31") as e:
        OptimalSettings(refine=MAX_REFINE + 1)
    assert e.value.parameter == "refine"
    for name, most in (("rolls", MAX_ROLLS), ("samples", MAX_SAMPLES), ("seeds", 2**20)):
        with pytest.raises(ft.ProblemTooLarge, match=f"^{name} = about 10\\^400 is more") as e:
            OptimalSettings(**{name: 10**400})
        assert (e.value.parameter, e.value.limit) == (name, most)


@pytest.mark.parametrize("bad", ["zz", 0.4, "z4", ("z", "a"), ("z",), ("xy", 1.0), ("", 1.0),
                                 (["z"], 1.0), ("z", np.nan), ("z", True), {"z": 1.0},
                                 ("z", None)])
def test_a_malformed_slice_is_refused(bad):
    # "zz" leaked a ValueError (float("z")), 0.4 a TypeError (len), "z4" became ("z", 4.0)
    with pytest.raises(ft.InputError, match=r"slice must be \(axis, value\) with axis x, y or z"):
        OptimalSettings(cell=0.5, slice=bad)
    if bad in ("zz", 0.4):
        with pytest.raises(ft.InputError, match=r"slice must be \(axis, value\)") as e:
            ft.optimal_map("planar3r", cell=0.5, slice=bad)
        assert e.value.parameter == "slice"
    assert OptimalSettings(cell=0.5, slice=["x", np.float64(2)]).slice == ("x", 2.0)
