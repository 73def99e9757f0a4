"""Benchmark: the per-point optimal map's r >= 2 optimum against a brute force (audit api2-1).

Run: ``.venv/bin/python benchmarks/optimal_gap.py [--cell 0.5] [--grid 200] [--seeds 32]``

``ft.optimal_map("planar4r", task="planar-position", cell=CELL)`` (r = 2, the "ascent"
method) is timed (CPU and wall), then every reachable cell is compared with an independent
brute force over the cell's whole self-motion: the planar 4R reaching p has two free
angles, the absolute angles (phi1, phi2) of links 1 and 2; on a ``--grid`` x ``--grid``
grid of them, links 3 and 4 follow in closed form (both elbows of the 2R inverse
kinematics of p - l1 e(phi1) - l2 e(phi2)). rho_i = |n_i| for the unit null vectors of
the 2 x 4 position Jacobian (an orthonormal basis of its 2-dimensional null space), w(J)
= the product of its singular values, and the same floor as the map (``om.floor``). The
six best local maxima of each elbow's grid are then refined by Nelder-Mead in (phi1, phi2)
on the same closed form (the oracle is a max over the grid, polished; it never uses the
package's optimizer). Prints the cells the oracle beats by more than 1e-3, the largest and
the mean gap (oracle - map), the spread of the map's best over cells of the same radius (joint 1 is
an unlimited base revolute, so the optimum depends on the radius only), and the map's time.

Measured (cell 0.5 m, seeds 32, floor 0.2961, 232 reachable cells). Before the spread
starts and the neighbour seeding (ascents and their 2 polishes only): the oracle beat the
map by > 1e-3 in 136 cells, largest gap 0.0756, mean 0.0085, spread among cells of one
radius 0.074, map 2.3 s CPU (2.6-3.8 s under load). With them (mapping/optimal/starts.py:
12 spread starts of 256 IK solutions ranked by a linear prediction; neighbours.py: each
cell restarted from its better neighbours' optima until none improves): 0 cells, largest
gap -1.1e-13, mean -1.3e-12 (the map equals the oracle to 1e-11), spread 1.3e-13, map
8.4-14.7 s CPU. The oracle takes about 3.5 minutes.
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

#: The built-in robot measured (links 1, 1, 1, 1.307 m, every joint unlimited).
ROBOT = "planar4r"


def closed_form(p: np.ndarray, a: np.ndarray, phi1: np.ndarray, phi2: np.ndarray,
                elbow: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(absolute link angles (K, 4), ok (K,)) of the planar 4R at p from (phi1, phi2)."""
    px = p[0] - a[0] * np.cos(phi1) - a[1] * np.cos(phi2)
    py = p[1] - a[0] * np.sin(phi1) - a[1] * np.sin(phi2)
    c4 = (px * px + py * py - a[2] ** 2 - a[3] ** 2) / (2 * a[2] * a[3])
    ok = np.abs(c4) <= 1.0
    t4 = elbow * np.arccos(np.clip(c4, -1.0, 1.0))
    phi3 = np.arctan2(py, px) - np.arctan2(a[3] * np.sin(t4), a[2] + a[3] * np.cos(t4))
    return np.stack([phi1, phi2, phi3, phi3 + t4], axis=-1), ok, c4


def worst_of(phis: np.ndarray, a: np.ndarray, floor: float) -> np.ndarray:
    """Worst-case rho_1 of absolute angles (K, 4); -1 below the floor."""
    K = len(phis)
    J = np.zeros((K, 2, 4))
    for i in range(4):
        for k in range(i, 4):
            J[:, 0, i] -= a[k] * np.sin(phis[:, k])
            J[:, 1, i] += a[k] * np.cos(phis[:, k])
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    rho = np.linalg.norm(vt[:, 2:, :], axis=1)  # row norms of the null-space basis
    w = np.prod(s, axis=1)
    return np.where(w >= floor, rho.min(axis=1), -1.0)


def _grid_maxima(v: np.ndarray, grid: int, top: int) -> np.ndarray:
    """Flat indices of the ``top`` best local maxima of v on the periodic grid x grid."""
    V = v.reshape(grid, grid)
    peak = V > -1.0
    for d1 in (-1, 0, 1):
        for d2 in (-1, 0, 1):
            if d1 or d2:
                peak &= np.roll(np.roll(V, d1, axis=0), d2, axis=1) <= V
    idx = np.flatnonzero(peak.ravel())
    return idx[np.argsort(-v[idx])][:top]


def oracle(p: np.ndarray, a: np.ndarray, floor: float, grid: int = 200, top: int = 6
           ) -> float:
    """The best worst-case rho_1 over the self-motion at p (-1: none above the floor).

    The ``top`` best local maxima of each elbow's grid are refined by Nelder-Mead.
    """
    ph = np.linspace(-np.pi, np.pi, grid, endpoint=False)
    P1, P2 = (g.ravel() for g in np.meshgrid(ph, ph, indexing="ij"))
    best = -1.0
    for elbow in (1.0, -1.0):
        phis, ok, _ = closed_form(p, a, P1, P2, elbow)
        v = np.where(ok, worst_of(phis, a, floor), -1.0)

        def f(x: np.ndarray, elbow: float = elbow) -> float:
            ph_, ok_, _ = closed_form(p, a, x[:1], x[1:], elbow)
            return 1.0 if not ok_[0] else -float(worst_of(ph_, a, floor)[0])

        for k in _grid_maxima(v, grid, top):
            res = minimize(f, np.array([P1[k], P2[k]]), method="Nelder-Mead",
                           options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 2000})
            best = max(best, float(v[k]), -float(res.fun))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell", type=float, default=0.5)
    ap.add_argument("--grid", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=32)
    args = ap.parse_args()
    c0, w0 = time.process_time(), time.perf_counter()
    om = ft.optimal_map(ROBOT, task="planar-position", cell=args.cell, seeds=args.seeds)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    g = om.grids[-1]
    a = ft.load(ROBOT, task="planar-position").dh["a"]
    idx = np.flatnonzero(g.reachable)
    exact = np.array([oracle(g.centres[i][:2], a, om.floor, args.grid) for i in idx])
    got = np.nan_to_num(g.best[idx], nan=-1.0)
    gap = exact - got
    radius = np.round(np.linalg.norm(g.centres[idx, :2], axis=1), 6)
    spread = max(np.ptp(got[radius == r]) for r in np.unique(radius))
    print(f"{ROBOT} planar-position, cell {args.cell:g} m, seeds {args.seeds}, floor "
          f"{om.floor:.4g}: {len(idx)} reachable cells")
    print(f"map time: {cpu:.2f} s CPU, {wall:.2f} s wall")
    print(f"oracle beats the map by > 1e-3 in {int((gap > 1e-3).sum())} of {len(idx)} cells")
    print(f"gap (oracle - map): largest {gap.max():.4g}, mean {gap.mean():.4g}, "
          f"smallest {gap.min():.3g}")
    print(f"largest spread of best among cells of one radius: {spread:.4g}")


if __name__ == "__main__":
    main()
