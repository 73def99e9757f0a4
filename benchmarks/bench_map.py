"""Benchmark: ``ft.map`` throughput, two-worker speedup and memory, against a naive loop.

Run: ``.venv/bin/python benchmarks/bench_map.py [--quick] [--samples N] [--big N]``

1. Baseline, same process: a naive per-configuration loop doing what one map sample does
   (``mech.jacobian`` + rho of every single failure by column deletion + sigma_min, w +
   ``tip_pose``), on ``--baseline`` configurations of Panda.
2. In process, one core: ``ft.map("panda", samples=N, max_failures=1)`` end to end (Sobol
   sampling, batch kernel, tip positions, voxel binning, reductions); configurations/s in
   CPU time (``time.process_time``) and wall time, the ratio to the baseline. Goals:
   >= 150k configurations/s and a 10^6-sample map in <= 15 s.
3. Two workers on a ``--big``-sample map vs in process on the same map: the cluster is the
   one ``--workers 2`` starts (``engine.local_cluster(2)``), started and warmed up (imports,
   the mechanism loaded once per worker) before the clock starts; that start-up is reported
   separately. Also the workers' CPU time per configuration (``client.run``), which does not
   depend on how many other processes share the cores. Goal: >= 1.6x wall.
4. Memory: a ``--big``-sample in-process map in a child process; its peak RSS
   (``ru_maxrss``). Goal: < 500 MB.

5. Whole processes (issue 26): the CPU time (user + system, ``RUSAGE_CHILDREN``) of
   ``fault-tolerance analyze panda --json`` and of ``map panda`` with 10^4 and 10^6 samples,
   start-up included. Goals: <= 0.6 s, <= 0.8 s and <= 2.5 s.

``--quick`` uses 10^5 samples for 2 and 10^6 for 3 and 4 (a smoke run, not the goals).
BLAS runs single-threaded (as in Dask workers), so "in process" is one core.

``--optimize`` runs the per-point optimal map instead (issue 25): Panda, tool pointing down
(orientation pi, 0, 0), grids of 20, 10 and 5 cm (``--cell`` the finest) over the reachable
workspace on two Dask workers (``--workers``), then ``--adapt`` (default 3) adaptive levels
(only the cells on the region's boundary split, 5 cm down to 6.25 mm),
and prints per grid and level the cells, the time and the region fraction with its stated
error. Goals: the 5 cm map in <= 10 minutes, converged to two significant digits (the last
two estimates agree within the stated error, and to 2 significant digits).
``--threshold`` is the level as a fraction of the bound (9); the fraction at the absolute
level rho_1 >= 0.1 of issue 25 is printed too for the uniform grids.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from typing import Any

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core in process, as in the Dask workers

import numpy as np  # noqa: E402

import fault_tolerance as ft  # noqa: E402
from fault_tolerance.engine import chunks as engine  # noqa: E402
from fault_tolerance.io.documents import to_json  # noqa: E402


def naive_rate(n_configs: int) -> tuple[float, float]:
    """(configurations per CPU second, per wall second) of the naive per-configuration loop."""
    mech = ft.load("panda")
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    qs = np.random.default_rng(0).uniform(lo, hi, size=(n_configs, mech.n))
    c0, w0 = time.process_time(), time.perf_counter()
    for q in qs:
        J = mech.jacobian(q)
        det = np.linalg.det(J @ J.T)
        rho = [np.sqrt(max(np.linalg.det(np.delete(J, i, 1) @ np.delete(J, i, 1).T), 0) / det)
               for i in range(mech.n)]
        s = np.linalg.svd(J, compute_uv=False)
        _ = (min(rho), s[-1], np.prod(s), mech.tip_pose(q).translation)
    return n_configs / (time.process_time() - c0), n_configs / (time.perf_counter() - w0)


class Clock:
    """Times of the chunk completions (progress callback)."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.marks: list[tuple[float, int]] = []

    def __call__(self, done: int, total: int, **info: object) -> None:
        self.marks.append((time.perf_counter(), done))

    def steady_rate(self) -> float:
        """Configurations per wall second between the first and the last finished chunk."""
        (t0, d0), (t1, d1) = self.marks[0], self.marks[-1]
        return (d1 - d0) / (t1 - t0) if t1 > t0 else float("nan")

    def startup(self) -> float:
        """Seconds from the call to the first finished chunk."""
        return self.marks[0][0] - self.start


def timed_map(samples: int, **kwargs) -> tuple[object, float, float, Clock]:
    clock = Clock()
    c0, w0 = time.process_time(), time.perf_counter()
    res = ft.map("panda", samples=samples, max_failures=1, progress=clock, **kwargs)
    return res, time.process_time() - c0, time.perf_counter() - w0, clock


#: The memory row's child process. Its peak is the VmHWM of its own address space
#: (/proc/self/status): ru_maxrss survives exec on Linux, so a child started by this
#: benchmark's large process reported that process's peak (733 MB for a 265 MB map).
CHILD = """
import sys, time
import fault_tolerance as ft
from fault_tolerance import engine  # noqa: E402
from fault_tolerance.io.documents import to_json  # noqa: E402
t = time.perf_counter()
ft.map("panda", samples=int(sys.argv[1]), max_failures=1)
secs = time.perf_counter() - t
with open("/proc/self/status") as f:
    hwm = next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
print(hwm / 1024, secs)
"""


def optimize(args: argparse.Namespace) -> int:
    """The per-point optimal map benchmark (module docstring)."""
    from fault_tolerance.mapping.optimal import optimal_map

    def run(scheduler: str | None = None) -> tuple[Any, float, float]:
        t0, c0 = time.perf_counter(), time.process_time()
        res = optimal_map("panda", cell=args.cell, orientation=(np.pi, 0.0, 0.0),
                          refine=args.refine, adapt=args.adapt, threshold=args.threshold,
                          scheduler=scheduler)
        return res, time.perf_counter() - t0, time.process_time() - c0

    if args.workers:
        import distributed

        with engine.local_cluster(args.workers) as cluster, \
                distributed.Client(cluster) as client:
            optimal_map("panda", cell=0.4, orientation=(np.pi, 0.0, 0.0),
                        scheduler=cluster.scheduler_address)  # warm-up: imports, loading
            cpu0 = client.run(time.process_time)
            res, wall, cpu = run(cluster.scheduler_address)
            cpu1 = client.run(time.process_time)
        cpu = sum(cpu1[w] - cpu0[w] for w in cpu1 if w in cpu0)
    else:
        res, wall, cpu = run()
    from fault_tolerance.mapping.optimal.lattice import cell_index, free_axes, region_fraction

    for g in res.grids:
        ok = ~np.isnan(g.best)
        at, err, _ = region_fraction(cell_index(g.centres, g.size, free_axes(res.dims, None)),
                                     g.reachable, np.nan_to_num(g.best, nan=-1.0) >= 0.1)
        print(f"cell {g.size:g} m: {g.cells:,} candidate cells, {int(g.reachable.sum()):,} "
              f"reachable, {g.seconds:.1f} s; fraction >= {res.threshold:g} x bound = "
              f"{100 * g.fraction:.3f} % +- {100 * g.error:.3f} %; fraction rho_1 >= 0.1 = "
              f"{100 * at:.2f} % +- {100 * err:.1f} %; median best rho_1 "
              f"{np.median(g.best[ok]):.4f}")
    for r in res.refinements:
        print(f"adaptive cell {r.size:g} m: {r.split:,} boundary cells split, {r.cells:,} cells "
              f"evaluated ({r.leaves:,} in the composite, {r.reachable_leaves:,} reachable), "
              f"{r.seconds:.1f} s; fraction >= {res.threshold:g} x bound = "
              f"{100 * r.fraction:.3f} % +- {100 * r.error:.3f} %")
    digits = res.digits
    idle = cpu / max(args.workers, 1)
    print(f"total {wall:.1f} s wall ({'met' if wall <= 600 else 'NOT met'}: goal <= 600 s), "
          f"{cpu:.1f} s CPU (workers') on {args.workers or 1} worker(s); on idle cores the wall "
          f"time would be about CPU / workers = {idle:.0f} s "
          f"({'met' if idle <= 600 else 'NOT met'} by that estimate); converged within the "
          f"stated error: {res.converged}; significant digits shared by the last two "
          f"estimates: {digits} ({'met' if digits and digits >= 2 else 'NOT met'}: goal 2); "
          f"load {tuple(round(x, 2) for x in os.getloadavg())} on "
          f"{os.cpu_count()} cores")
    return 0
def whole_process(argv: list[str]) -> float:
    """CPU seconds (user + system) of one ``fault-tolerance`` process, start-up included."""
    import resource

    # bytecode caching on, as `make` runs everything (PYTHONDONTWRITEBYTECODE=1, common in
    # containers, makes every process compile the modules it imports: +0.4 s here)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "fault_tolerance", *argv], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def processes() -> None:
    """Row 5: whole-process CPU of analyze and of two maps (the best of three runs).

    The best of three: the first run of a fresh checkout also writes the bytecode caches.
    """
    for argv, goal in ((["analyze", "panda", "--json"], 0.6),
                       (["map", "panda", "--samples", "10000", "--json"], 0.8),
                       (["map", "panda", "--samples", "1000000", "--json"], 2.5)):
        cpu = min(whole_process(argv) for _ in range(3))
        print(f"whole process: fault-tolerance {' '.join(argv)}: {cpu:.2f} s CPU "
              f"({'met' if cpu <= goal else 'NOT met'}: goal <= {goal} s)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--optimize", action="store_true",
                        help="the per-point optimal map benchmark instead")
    parser.add_argument("--cell", type=float, default=0.05, help="finest cell (--optimize)")
    parser.add_argument("--refine", type=int, default=3, help="grids (--optimize)")
    parser.add_argument("--adapt", type=int, default=3,
                        help="adaptive levels after the finest grid (--optimize)")
    parser.add_argument("--threshold", type=float, default=0.5,
                        help="fraction of the bound (--optimize)")
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (--optimize)")
    parser.add_argument("--samples", type=int, help="in-process map size (default 10^6)")
    parser.add_argument("--big", type=int, help="speedup and memory map size (default 10^7)")
    parser.add_argument("--baseline", type=int, default=2000)
    parser.add_argument("--skip-workers", action="store_true")
    parser.add_argument("--skip-memory", action="store_true")
    parser.add_argument("--processes", action="store_true", help="only row 5")
    args = parser.parse_args()
    if args.optimize:
        return optimize(args)
    if args.processes:
        processes()
        return 0
    samples = args.samples or (100_000 if args.quick else 1_000_000)
    big = args.big or (1_000_000 if args.quick else 10_000_000)

    cpu_rate, wall_rate = naive_rate(args.baseline)
    print(f"baseline (naive loop, {args.baseline} configurations): {cpu_rate:,.0f}/s CPU, "
          f"{wall_rate:,.0f}/s wall")
    ft.map("panda", samples=2048, chunk_size=2048)  # warm-up: imports, Sobol tables
    res, cpu, wall, _ = timed_map(samples)
    rate_cpu, rate_wall = samples / cpu, samples / wall
    print(f"in process, panda f=1 with binning, {samples:,} samples: {cpu:.2f} s CPU, "
          f"{wall:.2f} s wall -> {rate_cpu:,.0f} configurations/s CPU, {rate_wall:,.0f}/s "
          f"wall; ratio to the naive loop {rate_cpu / cpu_rate:.1f}x CPU, "
          f"{rate_wall / wall_rate:.1f}x wall")
    print(f"  goal >= 150,000/s: {'met' if rate_cpu >= 150_000 else 'NOT met'} (CPU); "
          f"10^6 samples in {1e6 / rate_wall:.1f} s wall at this rate "
          f"({'met' if 1e6 / rate_wall <= 15 else 'NOT met'}: goal <= 15 s); "
          f"{res.workspace.count.size:,} voxels")

    if not args.skip_workers:
        import distributed

        local, lcpu, lwall, _ = timed_map(big)
        t0 = time.perf_counter()
        with engine.local_cluster(2) as cluster, distributed.Client(cluster) as client:
            ft.map("panda", samples=4096, chunk_size=2048, scheduler=cluster.scheduler_address)
            startup = time.perf_counter() - t0
            cpu0 = client.run(time.process_time)
            dask, _, dwall, _ = timed_map(big, scheduler=cluster.scheduler_address)
            cpu1 = client.run(time.process_time)
        wcpu = sum(cpu1[w] - cpu0[w] for w in cpu1 if w in cpu0)
        same = to_json(local.to_dict()) == to_json(dask.to_dict())
        speed = lwall / dwall
        print(f"2 workers on {big:,} samples: in process {lwall:.1f} s wall ({lcpu:.1f} s CPU, "
              f"{big / lcpu:,.0f}/s CPU); 2 workers {dwall:.1f} s wall (workers' CPU "
              f"{wcpu:.1f} s, {big / wcpu:,.0f}/s per worker CPU second); speedup {speed:.2f}x "
              f"wall ({'met' if speed >= 1.6 else 'NOT met'}: goal >= 1.6x); start-up "
              f"(LocalCluster + warm-up) {startup:.1f} s, excluded; identical statistics: "
              f"{same}")
        print(f"  load: os.getloadavg() = {tuple(round(x, 2) for x in os.getloadavg())} on "
              f"{os.cpu_count()} cores (other processes share them); on idle cores the "
              f"speedup is bounded by 2 x {lcpu / wcpu:.2f} (CPU per configuration "
              "in process / in a worker)")

    if not args.skip_memory:
        out = subprocess.run([sys.executable, "-c", CHILD, str(big)], capture_output=True,
                             text=True, check=True).stdout.split()
        peak, secs = float(out[0]), float(out[1])
        print(f"memory: {big:,}-sample in-process map peak RSS {peak:.0f} MB in {secs:.1f} s "
              f"({'met' if peak < 500 else 'NOT met'}: goal < 500 MB)")
    processes()
    return 0


if __name__ == "__main__":
    sys.exit(main())
