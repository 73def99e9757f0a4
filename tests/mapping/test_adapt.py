"""Issue 25: adaptive refinement of a per-point map's boundary cells (``--adapt``)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fault_tolerance import load
from fault_tolerance.errors import InputError
from fault_tolerance.mapping.optimal import OptimalSettings, optimal_map
from fault_tolerance.mapping.optimal.adapt import Leaves, split_cells
from fault_tolerance.mapping.optimal.lattice import (
    cell_centres,
    cell_index,
    children,
    free_axes,
    neighbour_differs,
    region_fraction,
)
from fault_tolerance.mapping.optimal.result import same_digits
from fault_tolerance.robot.task import task_coordinates
from tests.helpers import DATA
from tests.mapping.test_optimal import _brute_force

PLANAR3R = str(DATA / "planar3r.csv")


def _differs_by_loop(index, value, among, absent):
    """The oracle of neighbour_differs: a dictionary and a loop over every face."""
    cells = {tuple(k): i for i, k in enumerate(index.tolist())}
    out = np.zeros(len(index), dtype=bool)
    for i, k in enumerate(index.tolist()):
        for axis, step in itertools.product(range(index.shape[1]), (1, -1)):
            nb = list(k)
            nb[axis] += step
            j = cells.get(tuple(nb))
            if j is not None and among[j]:
                out[i] |= bool(value[j] != value[i])
            elif absent is not None:
                out[i] |= bool(value[i] != absent)
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3), st.integers(0, 2**31 - 1), st.sampled_from([None, False, True]))
def test_neighbour_differs_equals_a_loop_over_the_faces(d, seed, absent):
    rng = np.random.default_rng(seed)
    index = np.unique(rng.integers(-3, 4, size=(40, d)), axis=0)
    value, among = rng.random(len(index)) < 0.5, rng.random(len(index)) < 0.7
    np.testing.assert_array_equal(neighbour_differs(index, value, among, absent),
                                  _differs_by_loop(index, value, among, absent))


def test_children_nest_in_their_parent_and_centres_round_trip():
    index = np.array([[0, 0, 0], [-1, 2, 5], [3, -4, -1]])
    kids = children(index)
    assert kids.shape == (24, 3)
    np.testing.assert_array_equal(kids // 2, np.repeat(index, 8, axis=0))
    assert len(np.unique(kids, axis=0)) == 24
    axes = free_axes(3, None)
    for size in (0.05, 0.1, 0.3):
        c = cell_centres(kids, size, axes, None)
        np.testing.assert_array_equal(cell_index(c, size, axes), kids)
        # the children's centres lie in the parent cell of twice the edge
        np.testing.assert_array_equal(cell_index(c, 2 * size, axes), np.repeat(index, 8, 0))
    sliced = free_axes(3, ("z", 0.4))
    np.testing.assert_array_equal(sliced, [0, 1])
    c = cell_centres(children(index[:, :2]), 0.1, sliced, ("z", 0.4))
    assert np.all(c[:, 2] == 0.4) and len(c) == 12


def _disk_leaves(size, radius_reach, radius_up):
    """A synthetic map on a planar lattice: reachable inside one disk, above inside another."""
    r = int(np.ceil(1.3 * radius_reach / size))
    index = np.array(list(itertools.product(range(-r, r), repeat=2)))
    c = (index + 0.5) * size
    dist = np.linalg.norm(c, axis=1)
    return Leaves.of_grid(size, index, dist < radius_reach, dist < radius_up)


def test_refining_only_boundary_cells_gives_the_uniform_finer_grid():
    # a field evaluated exactly at cell centres: the composite after k levels must judge
    # every cell as the uniform grid of that edge does (both boundaries are smooth and
    # convex, so the cells kept whole are one-sided)
    leaves = _disk_leaves(0.25, 1.0, 0.55)
    for _ in range(3):
        split = split_cells(leaves)
        assert 0 < split.sum() < len(split)
        c = cell_centres(children(leaves.index[split]), 0.5 * leaves.size, free_axes(2, None),
                         None)
        dist = np.linalg.norm(c[:, :2], axis=1)
        leaves = leaves.refined(split, dist < 1.0, dist < 0.55)
        uniform_c = (leaves.index + 0.5) * leaves.size
        d = np.linalg.norm(uniform_c, axis=1)
        np.testing.assert_array_equal(leaves.reachable, d < 1.0)
        np.testing.assert_array_equal(leaves.above, d < 0.55)
    f, err, _ = leaves.fraction()
    exact = 0.55 ** 2  # area ratio of the two disks
    assert abs(f - exact) <= err
    assert err < 0.05


def test_without_the_workspace_its_boundary_keeps_its_judged_cells_in_the_error():
    grid = _disk_leaves(0.25, 1.0, 0.55)
    f0, err0, _ = grid.fraction()
    split = split_cells(grid, workspace=False)
    assert split.sum() < split_cells(grid).sum()
    c = cell_centres(children(grid.index[split]), 0.125, free_axes(2, None), None)
    dist = np.linalg.norm(c[:, :2], axis=1)
    fine = grid.refined(split, dist < 1.0, dist < 0.55)
    assert np.all(fine.judged[np.repeat(split, 4)] == 0) and np.all(
        fine.judged[~np.repeat(split, 4)] == 1)
    # the workspace boundary's cells were not re-judged: each still counts its whole coarse
    # cell (4 fine cells), so the error's workspace share is not halved by the finer lattice
    f1, err1, _ = fine.fraction()
    untouched = region_fraction(fine.index, fine.reachable, fine.above)[1]
    assert err1 > untouched


def test_a_boundary_cell_judged_coarser_counts_its_whole_cell_once():
    # a row of six cells: 0-3 reachable, 4-5 not; cells 2 and 3 stand for one cell kept whole
    # (judged one level coarser), the others were evaluated at their own centres
    index = np.arange(6)[:, None]
    reachable = np.array([1, 1, 1, 1, 0, 0], bool)
    judged = np.array([0, 0, 1, 1, 0, 0])
    f, err, _ = region_fraction(index, reachable, np.ones(6, bool), judged)
    # workspace boundary: cells 0 (off the row), 3 and 4; cell 3 counts the whole cell {2, 3}
    assert f == 1.0 and err == pytest.approx(0.5 * (1 + 2 + 1) / 4)
    assert region_fraction(index, reachable, np.ones(6, bool))[1] == pytest.approx(
        0.5 * 3 / 4)


def test_same_digits():
    assert same_digits(0.2004, 0.2013, 2) and not same_digits(0.2004, 0.2013, 3)
    assert same_digits(0.2004, 0.1996, 2) and not same_digits(0.2004, 0.1946, 2)
    assert same_digits(0.2004, 0.1946, 1)
    assert not same_digits(0.0042, 0.0030, 2) and same_digits(0.00298, 0.00302, 2)
    assert not same_digits(float("nan"), 0.1, 1) and same_digits(0.0, 0.0, 3)


def _planar_exact_fraction(floor, level):
    """The planar 3R's exact region fraction: its best rho_1 depends on the radius alone.

    No joint limits: the reachable set is the disk of radius 2.3 and the best worst case at
    p depends on |p| only, so the region is a union of annuli whose radii are bisected on
    the brute-force optimum (tests/mapping/test_optimal.py).
    """
    def f(r):
        return _brute_force(np.array([r, 0.0]), floor, 20_001) - level

    rs = np.linspace(1e-3, 2.3 - 1e-3, 120)
    v = np.array([f(r) for r in rs]) >= 0
    edges = []
    for i in np.flatnonzero(v[1:] != v[:-1]):
        a, b = rs[i], rs[i + 1]
        for _ in range(30):
            mid = 0.5 * (a + b)
            if (f(mid) >= 0) == v[i]:
                a = mid
            else:
                b = mid
        edges.append(0.5 * (a + b))
    radii = [0.0, *edges, 2.3]
    area = sum(radii[k + 1] ** 2 - radii[k] ** 2 for k in range(len(radii) - 1)
               if v[0] == (k % 2 == 0))
    return area / 2.3 ** 2


@pytest.mark.slow
def test_planar3r_adaptive_levels_converge_to_the_exact_fraction():
    res = optimal_map(PLANAR3R, task="planar", cell=0.25, refine=2, threshold=0.75, adapt=2,
                      adapt_workspace=True)
    exact = _planar_exact_fraction(res.floor, res.threshold * res.bound)
    assert 0.3 < exact < 0.7  # the level cuts the region (a real check)
    seq = res.sequence
    assert [g.size for g in seq] == [0.5, 0.25, 0.125, 0.0625]
    assert len(res.refinements) == 2 and res.fraction == seq[-1].fraction
    for g in seq:
        assert abs(g.fraction - exact) <= g.error
    errors = [g.error for g in seq]
    assert all(b < 0.6 * a for a, b in itertools.pairwise(errors))  # about halves per level
    assert abs(res.fraction - exact) < 0.01
    last = res.refinements[-1]
    # only boundary cells were evaluated: the uniform grid of that edge holds every leaf
    assert last.cells < 0.6 * last.leaves
    # every evaluated cell holds its own optimum: a configuration reaching its centre
    ok = ~np.isnan(last.best)
    tips = task_coordinates(load(PLANAR3R, task="planar-position"), last.q[ok])
    np.testing.assert_allclose(tips, last.centres[ok][:, :2], atol=1e-9)
    d = res.to_dict()
    assert [r["cell"] for r in d["refinements"]] == [0.125, 0.0625]
    assert d["fraction"] == res.fraction and d["error"] == res.error
    assert d["digits"] == res.digits
    # the region's boundary alone: the same fraction to the workspace's cells, fewer cells
    alone = optimal_map(PLANAR3R, task="planar", cell=0.25, refine=2, threshold=0.75, adapt=2)
    assert alone.refinements[-1].cells < last.cells
    assert abs(alone.fraction - exact) <= alone.error


def test_adapt_is_checked():
    with pytest.raises(InputError, match="adapt"):
        OptimalSettings(adapt=4)
    with pytest.raises(InputError, match="adapt"):
        OptimalSettings(adapt=-1)
    assert OptimalSettings(adapt=2).adapt == 2


def test_cli_refuses_a_bad_adapt(run_cli, tmp_path):
    out = tmp_path / "cells.npz"
    code, _, err = run_cli("map", PLANAR3R, "--task", "planar", "--optimize", "--adapt", "9",
                           "--out", str(out))
    assert code == 2 and err.startswith("error:") and "--adapt" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
