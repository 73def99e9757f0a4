"""Benchmark: self-motion manifolds (``ft.self_motion``) per target, amortized, and the oracle.

Run: ``.venv/bin/python benchmarks/bench_smm.py [--quick] [--single N] [--batch N] [--ik N]
[--oracle N]``

In one process, on one core (BLAS single-threaded), each line with the goal of issue 22:

1. One complete manifold (one target, every component) at a time, for pose targets of the
   paper's 7R arm (``table2-7r``) and of the Panda, made from random configurations (so
   each is reachable): CPU and wall milliseconds per manifold, components per target.
   Goal (7R, 6-D pose): <= 5 ms per complete manifold.
2. ``--batch`` targets traced together (``ft.self_motions``, the continuation vectorized over
   targets): CPU and wall per target and per component. Goal (7R): <= 1 ms per manifold.
3. The compiled IK alone (``--ik`` targets x 64 seeds, the engine's): on the kernel's
   lanes (``batch/numba_ik.py``) against the one-row loop it replaced, alternated in this
   process: CPU per (seed, target) pair, the ratio, and whether the same pairs converge;
   then ``ft.self_motions`` of ``--ik`` targets with either IK, alternated: what the lanes
   save on whole manifolds.
4. The planar 3R exact oracle (benchmarks/oracles.py) on ``--oracle`` targets across the
   whole workspace: the count of components against the closed form, the largest error of
   the critical values (every joint's, matched one to one), the largest distance of a
   station from the closed-form manifold. Goal: matched to 1e-9 on 10^4 targets.

``--quick``: 5 single targets, 100 together, 50 for the IK row, 10^3 oracle targets (a smoke
run, not the goals).
Rows 1 and 2 run for both engines in the same process, the compiled one (issue 26: the
corrector, tangents, tracing and IK in numba) and the numpy one (the reference);
``--kernel numba|numpy`` runs one.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
             "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core (numba's threads too: the batch kernel)

import numpy as np  # noqa: E402

import fault_tolerance as ft  # noqa: E402
from fault_tolerance.robot.task import task_coordinates  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from oracles import (  # noqa: E402
    planar3r_component_count,
    planar3r_critical_values,
    planar3r_point_error,
    wrap_pi,
)

REPO = Path(__file__).resolve().parents[1]
#: Oracle targets per ``self_motions`` call (bounded memory).
ORACLE_CHUNK = 1000


def pose_targets(mech: ft.Mechanism, count: int, seed: int = 0) -> np.ndarray:
    """(count, 6) reachable pose targets: the tip poses of random configurations in limits."""
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    q = lo + (hi - lo) * np.random.default_rng(seed).uniform(0.05, 0.95, (count, mech.n))
    return task_coordinates(mech, q)


def clocked(fn):
    """(result, CPU seconds, wall seconds) of ``fn()``."""
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def single(name: str, count: int) -> None:
    """One manifold at a time: ms per complete manifold."""
    mech = ft.load(name)
    X = pose_targets(mech, count + 1)
    ft.self_motion(mech, X[0])  # warm-up: imports, caches
    cpu, wall, comps = [], [], 0
    for x in X[1:]:
        sm, c, w = clocked(lambda x=x: ft.self_motion(mech, x))
        cpu.append(c)
        wall.append(w)
        comps += len(sm.components)
    goal = " (goal <= 5 ms: " + ("met" if np.median(cpu) <= 5e-3 else "NOT met") + ")" \
        if name == "table2-7r" else ""
    print(f"{name}, one pose target at a time ({count} targets, {comps / count:.1f} "
          f"components each): median {1e3 * np.median(cpu):.1f} ms CPU "
          f"({1e3 * np.median(wall):.1f} ms wall), mean {1e3 * np.mean(cpu):.1f} ms CPU per "
          f"complete manifold{goal}")


def batch(name: str, count: int) -> None:
    """``count`` targets together: ms per target and per component, amortized."""
    mech = ft.load(name)
    X = pose_targets(mech, count, seed=1)
    ft.self_motion(mech, X[0])
    sms, cpu, wall = clocked(lambda: ft.self_motions(mech, X))
    comps = sum(len(sm.components) for sm in sms)
    goal = " (goal <= 1 ms: " + ("met" if cpu / count <= 1e-3 else "NOT met") + ")" \
        if name == "table2-7r" else ""
    print(f"{name}, {count} pose targets together ({comps} components): "
          f"{1e3 * cpu / count:.2f} ms CPU ({1e3 * wall / count:.2f} ms wall) per manifold, "
          f"{1e3 * cpu / comps:.2f} ms CPU per component{goal}")


def ik_rows(name: str, count: int, repeats: int = 3) -> None:
    """The compiled IK of ``count`` targets x 64 seeds: on the lanes against one row at a time.

    The engine's seeds and targets (``manifolds.engine``), both iterations in this process,
    alternated ``repeats`` times (the least CPU time of each): the lanes
    (``numba_trace.ik_batch``, the engine's IK) against the one-row loop it replaced
    (``numba_trace._ik_rows``, kept for the rows whose system is singular on the lanes).
    """
    from fault_tolerance.batch import numba_task, numba_trace
    from fault_tolerance.manifolds import ik
    from fault_tolerance.manifolds.engine import DEFAULT_SEEDS, ik_seeds
    from fault_tolerance.robot.task import compiled_task, target_rows, task_targets
    from fault_tolerance.sampling.box import torus_box

    mech = ft.load(name)
    task = compiled_task(mech)
    S = DEFAULT_SEEDS
    seeds = np.tile(ik_seeds(torus_box(mech), S, 0), (count, 1))
    tg = task_targets(mech, pose_targets(mech, count, seed=2))
    rows = target_rows(tg.take(np.repeat(np.arange(count), S)), len(seeds))
    args = (ik.IK_TOL, ik.IK_ITERATIONS, ik._NEWTON_ZONE, (ik.IK_STALL, ik.IK_STALL_FLOOR))
    w = numba_task.work(task, mech.n)
    B = len(seeds)

    def lanes():
        q, err = seeds.copy(), np.empty(B)
        numba_trace.ik_batch(task, *rows, q, *args, err, ik.IK_LANES_TAIL)
        return err

    def one_row():
        q, err = seeds.copy(), np.empty(B)
        _one_row_batch(task, *rows, q, *args, err, ik.IK_LANES_TAIL, w)
        return err

    best = {"lanes": np.inf, "row": np.inf}
    for _ in range(repeats):
        e_lanes, c, _w = clocked(lanes)
        best["lanes"] = min(best["lanes"], c)
        e_row, c, _w = clocked(one_row)
        best["row"] = min(best["row"], c)
    same = np.array_equal(e_lanes <= ik.IK_TOL, e_row <= ik.IK_TOL)
    print(f"{name}, the IK of {count} targets x {S} seeds: on the lanes "
          f"{1e6 * best['lanes'] / B:.2f} us CPU per pair, one row at a time "
          f"{1e6 * best['row'] / B:.2f} us ({best['row'] / best['lanes']:.2f}x); "
          f"{int((e_lanes <= ik.IK_TOL).sum())} of {B} pairs converge "
          f"({'the same' if same else 'NOT the same'} pairs both ways)")
    engine_ab(mech, count, repeats, w)


def _one_row_batch(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, stall, err, tail, w):
    """``numba_trace.ik_batch`` as it was before the lanes: every row one at a time."""
    from fault_tolerance.batch import numba_trace

    B = len(q)
    return numba_trace._ik_rows(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, stall,
                                err, w, np.empty(w[16].shape), np.arange(B),
                                (np.full(B, 1e-2), np.zeros(B, dtype=np.int64)))


def engine_ab(mech: ft.Mechanism, count: int, repeats: int, w: tuple) -> None:
    """``ft.self_motions`` of ``count`` targets with the lanes' IK and with the one-row IK.

    Alternated ``repeats`` times in this process (the least CPU time of each): what the
    lanes save on whole manifolds, the rest of the engine the same code. ``w``: the one-row
    IK's work arrays (``numba_task.work``).
    """
    from fault_tolerance.batch import numba_trace

    X = pose_targets(mech, count, seed=1)
    lanes_ik = numba_trace.ik_batch
    best = {"lanes": np.inf, "row": np.inf}
    comps = {}
    try:
        for _ in range(repeats):
            for label, fn in (("lanes", lanes_ik), ("row", lambda *a: _one_row_batch(*a, w=w))):
                numba_trace.ik_batch = fn
                sms, c, _w = clocked(lambda: ft.self_motions(mech, X))
                best[label] = min(best[label], c)
                comps[label] = sum(len(sm.components) for sm in sms)
    finally:
        numba_trace.ik_batch = lanes_ik
    print(f"{mech.name}, {count} pose targets together, the engine with the IK on the lanes: "
          f"{1e3 * best['lanes'] / count:.2f} ms CPU per manifold, with the one-row IK "
          f"{1e3 * best['row'] / count:.2f} ms ({best['row'] / best['lanes']:.2f}x); "
          f"components {comps['lanes']} and {comps['row']}")


def _critical_error(x: np.ndarray, sm: ft.SelfMotion) -> tuple[float, bool]:
    """(largest critical-value error against the closed form, same number per joint)."""
    exact = planar3r_critical_values(x)
    worst, same = 0.0, True
    for j in range(3):
        got = np.sort(wrap_pi([c.value for comp in sm.components for c in comp.critical
                               if c.joint == j]))
        if got.size != exact[j].size:
            same = False
            continue
        if got.size:
            worst = max(worst, float(np.abs(wrap_pi(got - exact[j])).max()))
    return worst, same


def oracle(count: int) -> None:
    """The planar 3R closed forms on ``count`` targets across the workspace."""
    mech = ft.load(str(REPO / "tests" / "data" / "planar3r.csv"), task="planar-position")
    rng = np.random.default_rng(3)
    # uniform in the annulus of reach, away from its singular rim (the arm stretched out)
    radius = np.sqrt(rng.uniform(0.0, 2.29**2, count))
    angle = rng.uniform(-np.pi, np.pi, count)
    X = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    ft.self_motion(mech, X[0], limits="none")
    cpu = wall = 0.0
    counts_ok, per_joint_ok, crit_err, point_err = 0, 0, 0.0, 0.0
    expected = planar3r_component_count(X)
    for lo in range(0, count, ORACLE_CHUNK):
        chunk = X[lo:lo + ORACLE_CHUNK]
        sms, c, w = clocked(lambda chunk=chunk: ft.self_motions(mech, chunk, limits="none"))
        cpu, wall = cpu + c, wall + w
        for k, (x, sm) in enumerate(zip(chunk, sms)):
            counts_ok += len(sm.components) == expected[lo + k]
            err, same = _critical_error(x, sm)
            per_joint_ok += same
            crit_err = max(crit_err, err)
            point_err = max([point_err] + [planar3r_point_error(x, c.points)
                                           for c in sm.components])
    met = counts_ok == per_joint_ok == count and crit_err <= 1e-9 and point_err <= 1e-9
    print(f"planar 3R exact oracle, {count:,} targets ({1e3 * cpu / count:.2f} ms CPU, "
          f"{1e3 * wall / count:.2f} ms wall per target): component counts agree on "
          f"{counts_ok:,}, critical-point counts on {per_joint_ok:,}; largest critical-value "
          f"error {crit_err:.1e} rad, largest station distance {point_err:.1e} rad "
          f"(goal: all matched to 1e-9 on 10^4 targets: {'met' if met else 'NOT met'}"
          f"{'' if count >= 10_000 else ', fewer targets'})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--single", type=int, help="targets one at a time (default 20; 0: skip)")
    parser.add_argument("--batch", type=int,
                        help="targets traced together (default 1000; 0: skip)")
    parser.add_argument("--ik", type=int, help="targets of the compiled IK row (default "
                        "200 x 64 seeds; 0: skip)")
    parser.add_argument("--oracle", type=int,
                        help="planar 3R oracle targets (default 10^4; 0: skip)")
    parser.add_argument("--kernel", choices=("numba", "numpy"),
                        help="one engine only (default: both, the compiled one first)")
    args = parser.parse_args()
    # 0 skips a row (``args.x or default`` read 0 as "not given": --oracle 0 ran 10^4)
    n_single = (5 if args.quick else 20) if args.single is None else args.single
    n_batch = (100 if args.quick else 1000) if args.batch is None else args.batch
    n_ik = (50 if args.quick else 200) if args.ik is None else args.ik
    n_oracle = (1000 if args.quick else 10_000) if args.oracle is None else args.oracle
    print(f"fault-tolerance {ft.__version__}, one core (OPENBLAS_NUM_THREADS="
          f"{os.environ['OPENBLAS_NUM_THREADS']}, NUMBA_NUM_THREADS="
          f"{os.environ['NUMBA_NUM_THREADS']})")
    from fault_tolerance.batch import compiled

    kernels = [args.kernel] if args.kernel else (
        ["numba", "numpy"] if compiled.available() else ["numpy"])
    for kernel in kernels:
        with compiled.use_kernel(kernel):
            print(f"engine: {kernel}")
            for name in ("table2-7r", "panda"):
                if n_single > 0:
                    single(name, n_single)
            for name in ("table2-7r", "panda"):
                if n_batch > 0:
                    batch(name, n_batch)
            for name in ("table2-7r", "panda"):
                if kernel == "numba" and n_ik > 0:
                    ik_rows(name, n_ik)
    if n_oracle > 0:
        with compiled.use_kernel(kernels[0]):
            oracle(n_oracle)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
