"""Benchmark: the failure-tolerant workspace (issue 23's goals).

Run: ``.venv/bin/python benchmarks/bench_ftw.py [--quick] [--spatial-step H] [--skip-spatial]``

1. The equal-link planar 3R (Bader and Maciejewski 2020, first example): ``ft.ftw(...,
   optimize_limits=True)``; every distinct local optimum with its area, the best one's
   limits and area to three significant digits with the resolution sequence, and the wall
   time (goal: <= 60 s).
2. The same arm's design (link lengths at the total reach 3 and the limits together),
   and the ratio of its FTW area to (1)'s (the paper reports more than twice the area of
   previously published locally optimal designs).
3. One planar FTW evaluation (closed forms, one core): the time and the area's error
   estimate (goal: three significant digits in <= 0.5 s).
4. A spatial FTW: the Panda, position task, artificial limits the middle half of each
   joint's range, 5 cm cells on a local two-worker Dask cluster: the volume with its
   boundary-cell interval and the sequence on the nested 10 and 20 cm lattices (goal:
   <= 10 minutes on the 2-core machine); and, in process, where the time per cell goes.

The published optimal limits and area of (1) were not available to compare against (see
docs/ftw.md): the numbers here are this package's.
"""

from __future__ import annotations

import argparse
import os
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import fault_tolerance as ft  # noqa: E402


def _limits(lim: np.ndarray) -> str:
    return ", ".join(f"[{a:+.4f}, {b:+.4f}]" for a, b in lim)


def optimize(starts: int) -> ft.FTWResult:
    """Goal 1: the optimal artificial limits of the equal-link planar 3R."""
    t0 = time.perf_counter()
    res = ft.ftw("planar3r", task="planar-position", optimize_limits=True, starts=starts)
    wall = time.perf_counter() - t0
    opt = res.optimization
    print(f"1. equal-link planar 3R, optimized limits: {wall:.1f} s wall ({opt.starts} starts, "
          f"{opt.evaluations} area evaluations; goal <= 60 s)")
    for k, o in enumerate(opt.optima, 1):
        print(f"   optimum {k}: area {o.value:.5f} +- {o.error:.1g} m^2 ({o.starts} starts), "
              f"limits {_limits(o.limits)}")
    seq = ", ".join(f"{v:.6f} (h = {h:.4f})" for h, v in res.ftw.sequence)
    print(f"   best: FTW area {res.ftw.value:.3g} m^2 (of the reach disk's {9 * np.pi:.3g}); "
          f"sequence {seq}")
    return res


def design(starts: int, best: float) -> None:
    """Goal 2: link lengths and limits together at the total reach 3."""
    t0 = time.perf_counter()
    res = ft.ftw("planar3r", task="planar-position", design=True, starts=starts)
    o = res.optimization.optima[0]
    print(f"2. design (lengths + limits, reach 3): {time.perf_counter() - t0:.1f} s, "
          f"{len(res.optimization.optima)} distinct optima; best links "
          f"{', '.join(f'{v:.4f}' for v in o.lengths)}, limits {_limits(o.limits)}")
    print(f"   FTW area {o.value:.4g} m^2 = {o.value / best:.2f} x the equal-link optimum "
          f"{best:.4g} m^2")


def single(limits: np.ndarray) -> None:
    """Goal 3: one closed-form evaluation on one core."""
    ft.ftw("planar3r", limits, task="planar-position")  # imports, caches
    c0, t0 = time.process_time(), time.perf_counter()
    res = ft.ftw("planar3r", limits, task="planar-position")
    print(f"3. one planar FTW evaluation: {time.perf_counter() - t0:.3f} s wall, "
          f"{time.process_time() - c0:.3f} s CPU (goal <= 0.5 s); area {res.ftw.value:.6f} "
          f"+- {res.ftw.error:.1g} m^2 (relative {res.ftw.error / res.ftw.value:.1g})")


def panda_limits() -> np.ndarray:
    """The middle half of each of the Panda's joint ranges."""
    mech = ft.load("panda", geometry=False)
    c, w = 0.5 * (mech.lower + mech.upper), mech.upper - mech.lower
    return np.column_stack([c - 0.25 * w, c + 0.25 * w])


def where_the_time_goes(lim: np.ndarray, cells: int = 120) -> None:
    """ms per cell of each stage, in process, on cells of the Panda's W(A)."""
    from fault_tolerance.robot.task import task_coordinates
    from fault_tolerance.workspaces.coverage import ends_and_coverage
    from fault_tolerance.workspaces.flags import engine_theta
    from fault_tolerance.workspaces.limits import physical_limits
    from fault_tolerance.workspaces.reach import reachable

    mech = ft.load("panda", task="position", geometry=False)
    rng = np.random.default_rng(0)
    X = task_coordinates(mech, lim[:, 0] + (lim[:, 1] - lim[:, 0]) *
                         rng.uniform(0, 1, (cells, 7))) + rng.normal(0, 0.05, (cells, 3))
    t = time.process_time()
    pre = reachable(mech, X, lim[:, 0], lim[:, 1])
    t_pre = time.process_time() - t
    t = time.process_time()
    ends, cov = ends_and_coverage(mech, X, lim[:, 0], lim[:, 1], physical_limits(mech), pre)
    t_cov = time.process_time() - t
    open_ = pre & ends.all(axis=1) & ~cov.all(axis=1)
    t = time.process_time()
    if open_.any():
        engine_theta(mech, X[open_], lim[:, 0], lim[:, 1])
    t_eng = time.process_time() - t
    print(f"   per cell (in process, {cells} cells near W(A)): W(A) by inverse kinematics "
          f"{1e3 * t_pre / cells:.1f} ms, locked ends and climbs {1e3 * t_cov / cells:.1f} ms, "
          f"sampled manifolds for the {int(open_.sum())} cells the climbs leave open "
          f"{1e3 * t_eng / max(int(open_.sum()), 1):.0f} ms each "
          f"({1e3 * t_eng / cells:.1f} ms per cell)")


def spatial(step: float) -> None:
    """Goal 4: the Panda's FTW at ``step`` on two Dask workers."""
    lim = panda_limits()
    t0 = time.perf_counter()
    res = ft.ftw("panda", lim, task="position", resolution=step, workers=2)
    wall = time.perf_counter() - t0
    v = res.ftw
    seq = ", ".join(f"{val:.3f} (h = {h:g})" for h, val in v.sequence)
    cpu = res.cells.cpu
    print(f"4. Panda, position task, middle half of each range, {step:g} m cells, 2 Dask "
          f"workers: {wall:.0f} s wall ({wall / 60:.1f} min; goal <= 10 min), "
          f"{int(res.cells.evaluated.sum())} cells tested; the workers' CPU {cpu:.0f} s "
          f"({1e3 * cpu / max(int(res.cells.evaluated.sum()), 1):.0f} ms per cell): "
          f"{cpu / 2 / 60:.1f} min on two idle cores; load average "
          f"{os.getloadavg()[0]:.1f} at the end")
    print(f"   FTW volume {v.value:.3f} m^3 in [{v.lower:.3f}, {v.upper:.3f}] (boundary cells); "
          f"sequence {seq}; W(A) {res.pre.value:.3f} m^3")
    where_the_time_goes(lim)


def main() -> None:
    """Run the benchmarks."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer starts, 10 cm cells")
    p.add_argument("--spatial-step", type=float, default=None, help="cell size (m)")
    p.add_argument("--skip-spatial", action="store_true")
    args = p.parse_args()
    starts = 4 if args.quick else 12
    res = optimize(starts)
    design(starts, res.ftw.value)
    single(res.artificial)
    if not args.skip_spatial:
        spatial(args.spatial_step or (0.1 if args.quick else 0.05))


if __name__ == "__main__":
    main()
