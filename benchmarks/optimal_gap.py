"""Benchmark: the per-point optimal map's optimum against a brute force (audit api2-1).

Run: ``.venv/bin/python benchmarks/optimal_gap.py [--robot planar4r|planar3r] [--cell 0.5]
[--grid 200] [--seeds 32]``

``ft.optimal_map(ROBOT, task="planar-position", cell=CELL)`` is timed (CPU and wall), then
every reachable cell is compared with an independent brute force over the cell's whole
self-motion. The planar 4R (r = 2, the "ascent" method) reaching p has two free angles, the
absolute angles (phi1, phi2) of links 1 and 2; the planar 3R (r = 1, the "traced" method)
one, phi1. On a grid of them (``--grid`` per angle for the 4R, ``--grid``^2 points for the
3R: the same budget), the last two links follow in closed form (both elbows of the 2R
inverse kinematics of p minus the free links). rho_i = |n_i| for the unit null vectors of
the 2 x n position Jacobian (an orthonormal basis of its null space), w(J) = the product of
its singular values, and the same floor as the map (``om.floor``). The six best local
maxima of each elbow's grid are then refined by Nelder-Mead in the free angles on the same
closed form (the oracle is a max over the grid, polished; it never uses the package's
optimizer). Prints the cells the oracle beats by more than 1e-3, the largest and the mean
gap (oracle - map), the spread of the map's best over cells of the same radius (joint 1 is
an unlimited base revolute, so the optimum depends on the radius only), and the map's time.

Measured, planar 4R (cell 0.5 m, seeds 32, floor 0.2961, 232 reachable cells). Before the
spread starts and the neighbour seeding (ascents and their 2 polishes only): the oracle beat
the map by > 1e-3 in 136 cells, largest gap 0.0756, mean 0.0085, spread among cells of one
radius 0.074, map 2.3 s CPU (2.6-3.8 s under load). With them (mapping/optimal/starts.py:
12 spread starts of 256 IK solutions ranked by a linear prediction; neighbours.py: each
cell restarted from its better neighbours' optima until none improves): 0 cells, largest
gap -1.1e-13, mean -1.3e-12 (the map equals the oracle to 1e-11), spread 1.3e-13, map
8.4-14.7 s CPU. The oracle takes about 3.5 minutes.

Planar 3R, unit links (``--robot planar3r --cell 0.2``): stop 37's audit found 8 of 716
cells low by more than 1e-3 (0.5314 where the optimum is 1/sqrt(3), a sharp peak between
two stations of a lower local maximum); with the refinement starting from the stations'
local maxima (manifolds/best.py): 0 of 716, largest gap 3.3e-11, mean 6.1e-12, spread among
cells of one radius 3.3e-11, map 4.9 s CPU; the oracle takes about 3 minutes.
"""

from __future__ import annotations

import argparse
import os
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

import fault_tolerance as ft  # noqa: E402

#: The built-in robots measured: planar4r (links 1, 1, 1, 1.307 m), planar3r (unit links);
#: every joint unlimited.
ROBOTS = ("planar4r", "planar3r")


def closed_form(p: np.ndarray, a: np.ndarray, free: np.ndarray, elbow: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(absolute link angles (K, n), ok (K,)) of a planar nR at p from the free angles.

    ``free``: (K, n - 2) absolute angles of the first n - 2 links; the last two follow.
    """
    d = free.shape[1]
    px = p[0] - np.cos(free) @ a[:d]
    py = p[1] - np.sin(free) @ a[:d]
    c = (px * px + py * py - a[d] ** 2 - a[d + 1] ** 2) / (2 * a[d] * a[d + 1])
    ok = np.abs(c) <= 1.0
    t = elbow * np.arccos(np.clip(c, -1.0, 1.0))
    last = np.arctan2(py, px) - np.arctan2(a[d + 1] * np.sin(t), a[d] + a[d + 1] * np.cos(t))
    return np.column_stack([free, last, last + t]), ok, c


def worst_of(phis: np.ndarray, a: np.ndarray, floor: float) -> np.ndarray:
    """Worst-case rho_1 of absolute angles (K, n); -1 below the floor."""
    K, n = phis.shape
    J = np.zeros((K, 2, n))
    for i in range(n):
        for k in range(i, n):
            J[:, 0, i] -= a[k] * np.sin(phis[:, k])
            J[:, 1, i] += a[k] * np.cos(phis[:, k])
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    rho = np.linalg.norm(vt[:, 2:, :], axis=1)  # column norms of the null-space basis
    w = np.prod(s, axis=1)
    return np.where(w >= floor, rho.min(axis=1), -1.0)


def _grid_maxima(v: np.ndarray, shape: tuple[int, ...], top: int) -> np.ndarray:
    """Flat indices of the ``top`` best local maxima of v on the periodic grid ``shape``."""
    V = v.reshape(shape)
    peak = V > -1.0
    for step in np.ndindex(*(3,) * len(shape)):
        if any(k != 1 for k in step):
            peak &= np.roll(V, tuple(k - 1 for k in step), axis=tuple(range(len(shape)))) <= V
    idx = np.flatnonzero(peak.ravel())
    return idx[np.argsort(-v[idx])][:top]


def oracle(p: np.ndarray, a: np.ndarray, floor: float, grid: int = 200, top: int = 6
           ) -> float:
    """The best worst-case rho_1 over the self-motion at p (-1: none above the floor).

    The ``top`` best local maxima of each elbow's grid are refined by Nelder-Mead.
    """
    d = len(a) - 2
    points = grid if d == 2 else grid * grid  # the same budget for one free angle
    ph = np.linspace(-np.pi, np.pi, points, endpoint=False)
    free = np.column_stack([g.ravel() for g in np.meshgrid(*([ph] * d), indexing="ij")])
    best = -1.0
    for elbow in (1.0, -1.0):
        phis, ok, _ = closed_form(p, a, free, elbow)
        v = np.where(ok, worst_of(phis, a, floor), -1.0)

        def f(x: np.ndarray, elbow: float = elbow) -> float:
            ph_, ok_, _ = closed_form(p, a, x[None], elbow)
            return 1.0 if not ok_[0] else -float(worst_of(ph_, a, floor)[0])

        for k in _grid_maxima(v, (points,) * d, top):
            res = minimize(f, free[k], method="Nelder-Mead",
                           options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 2000})
            best = max(best, float(v[k]), -float(res.fun))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", choices=ROBOTS, default=ROBOTS[0])
    ap.add_argument("--cell", type=float, default=0.5)
    ap.add_argument("--grid", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=32)
    args = ap.parse_args()
    c0, w0 = time.process_time(), time.perf_counter()
    om = ft.optimal_map(args.robot, task="planar-position", cell=args.cell, seeds=args.seeds)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    g = om.grids[-1]
    a = np.asarray(ft.load(args.robot, task="planar-position").dh["a"], dtype=float)
    idx = np.flatnonzero(g.reachable)
    exact = np.array([oracle(g.centres[i][:2], a, om.floor, args.grid) for i in idx])
    got = np.nan_to_num(g.best[idx], nan=-1.0)
    gap = exact - got
    radius = np.round(np.linalg.norm(g.centres[idx, :2], axis=1), 6)
    spread = max(np.ptp(got[radius == r]) for r in np.unique(radius))
    print(f"{args.robot} planar-position ({om.method}), cell {args.cell:g} m, seeds "
          f"{args.seeds}, floor {om.floor:.4g}: {len(idx)} reachable cells")
    print(f"map time: {cpu:.2f} s CPU, {wall:.2f} s wall")
    print(f"oracle beats the map by > 1e-3 in {int((gap > 1e-3).sum())} of {len(idx)} cells")
    print(f"gap (oracle - map): largest {gap.max():.4g}, mean {gap.mean():.4g}, "
          f"smallest {gap.min():.3g}")
    print(f"largest spread of best among cells of one radius: {spread:.4g}")


if __name__ == "__main__":
    main()
