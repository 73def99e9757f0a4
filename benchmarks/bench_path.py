"""Benchmark: ``ft.plan_path`` on the issue's two goals (issue 24).

Run: ``.venv/bin/python benchmarks/bench_path.py [--quick]``

1. Planar 3R (built-in ``planar3r``, unit links, task planar-position), the documented
   straight line across the workspace (docs/path.md), 61 stations, default settings, in
   process on one core: CPU and wall seconds of the plan (manifolds, node tolerance, the
   dynamic programme and refinement) and of the whole run (baselines and the exact event
   tables included), and the tolerated fractions of the plan and the baselines. Goal: the
   plan in <= 5 s on one core, >= 99 % tolerated where the baselines tolerate < 50 %.
2. A spatial arm: Panda, 6-D pose task (r = 1), a 50-station straight line (0.4 m in y at
   a fixed orientation), the plan, both baselines and the event table, in process and on a
   local Dask cluster of two workers (the manifolds in chunks), wall seconds per stage.
   Goal: <= 60 s on this 2-core machine.

BLAS runs single-threaded. ``--quick``: 31 planar stations and 20 Panda stations (a smoke
run, not the goals).
"""

from __future__ import annotations

import argparse
import os
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import fault_tolerance as ft  # noqa: E402

#: The documented planar line (docs/path.md).
PLANAR_LINE = ((-1.2, 0.55), (1.75, 0.55))
#: The Panda line: x, y, z, roll, pitch, yaw (m, rad), the gripper pointing down.
PANDA_LINE = ((0.45, -0.2, 0.5, np.pi, 0.0, 0.0), (0.45, 0.2, 0.5, np.pi, 0.0, 0.0))


def _run(mech, path, **kwargs):
    """(result, CPU seconds, wall seconds) of one plan_path call."""
    c0, w0 = time.process_time(), time.perf_counter()
    res = ft.plan_path(mech, path, **kwargs)
    return res, time.process_time() - c0, time.perf_counter() - w0


def _report(name, res, cpu, wall):
    laps = ", ".join(f"{k} {v:.2f}" for k, v in res.timings.items())
    plan_wall = sum(res.timings[k] for k in ("manifolds", "tolerance", "plan"))
    print(f"{name}: {res.path.stations} stations, {res.nodes:,} nodes; CPU {cpu:.2f} s, wall "
          f"{wall:.2f} s (the plan alone {plan_wall:.2f} s wall); stages (wall): {laps}")
    for mo in res.motions:
        ev = mo.events
        print(f"  {mo.method:<14} tolerated {100 * ev.fraction():6.2f} % "
              f"({int(ev.tolerated.sum())}/{ev.tolerated.size}), min worst rho "
              f"{mo.min_rho:.4f}, reached {mo.reached}, largest step {mo.largest_step:.3f}")
    print(f"  predicted by the planner {res.predicted:.0f}, exact "
          f"{int(res.plan.events.tolerated.sum())}")


def planar(stations: int) -> None:
    arm = ft.load("planar3r", task="planar-position")
    path = ft.line_path(arm, *PLANAR_LINE, stations)
    a = np.array(PLANAR_LINE[0])
    ft.plan_path(arm, ft.line_path(arm, a, a + [0.1, 0.0], 5), seeds=8)  # imports, caches
    res, cpu, wall = _run(arm, path)
    _report("planar 3R", res, cpu, wall)
    f = [mo.events.fraction() for mo in res.motions]
    plan_cpu = cpu - sum(res.timings[k] for k in ("baselines", "events")) * cpu / wall
    print(f"  goal: plan <= 5 s on one core (about {plan_cpu:.2f} CPU s of the {cpu:.2f}), "
          f">= 99 % tolerated ({100 * f[0]:.1f} %) where the baselines tolerate < 50 % "
          f"({100 * f[1]:.1f} %, {100 * f[2]:.1f} %)")


def spatial(stations: int, workers: int | None) -> None:
    arm = ft.load("panda", geometry=False)
    path = ft.line_path(arm, *PANDA_LINE, stations)
    res, cpu, wall = _run(arm, path, workers=workers)
    where = "in process" if workers is None else f"{workers} Dask workers"
    _report(f"Panda pose line, {where}", res, cpu, wall)
    print(f"  goal: plan, baselines and event table <= 60 s wall: {wall:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer stations (a smoke run)")
    args = parser.parse_args()
    planar(31 if args.quick else 61)
    spatial(20 if args.quick else 50, None)
    if not args.quick:
        spatial(50, 2)


if __name__ == "__main__":
    main()
