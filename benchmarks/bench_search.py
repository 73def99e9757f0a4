"""Benchmark of ``fault_tolerance.search``: reliability, time to target, floor, trade-off.

Cases (the issue's goals), each over ``--seeds`` seeds (20; ``--quick``: 3):

  unconstrained (``min_manipulability=0``, the paper's problem), one failure unless noted:
    panda     Franka Panda within its limits    target: best known rho1 - 1e-3
    table2    the paper's 7R arm (Table II)     no nominal start (q = 0 is optimal)
    table4    the paper's 8R arm, failures 2    rho1 and rho2 within 1e-3 of q = 0's values
              (Table IV with shifted offsets)   no nominal start
    xarm7     UFactory xArm7
    baxter    Baxter's left arm
    tiago     TIAGo torso + arm (tiago_no_hand; prismatic torso in metres)
  The best known values are robots/reference/<robot>_search.json (long unconstrained
  searches by benchmarks/panda_reference.py) and the paper's designs at q = 0.

  default floor: the default search of each robot; checks that no returned pose is below
    its floor and prints the sampled robust worst rho1 over +-0.01 rad.
  trade-off: the Panda's curve from w >= 0 to w >= 0.5 w_max (``ft`` tradeoff).

Time to target is the CPU time (time.process_time, so that the load of a shared machine
does not count) from the call until the search's progress first reports a best value at
the target; the wall time from the result's improvement history and the total CPU and
wall seconds of each run are printed too. The baseline,
run in the same process, is the previous search strategy: 500 scrambled Sobol starts
without screening (``screen=0``), each refined by the same local solver, with a time limit
of ``--budget`` seconds; it runs on the first ``--baseline-seeds`` seeds (a seed that
misses counts as infinitely slow in the medians).

Usage:
    .venv/bin/python benchmarks/bench_search.py [--quick] [--seeds 20] [--case panda ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import fault_tolerance as ft
from fault_tolerance.configsearch.tradeoff import tradeoff

ROOT = Path(__file__).resolve().parents[1]
CASES = ("panda", "table2", "table4", "xarm7", "baxter", "tiago")
ROBOT = {"panda": "panda", "table2": "table2-7r", "table4": "table4-8r", "xarm7": "xarm7",
         "baxter": "baxter", "tiago": "tiago_no_hand"}


def setup(case: str) -> tuple[ft.Mechanism, int, bool, tuple[float, ...], str]:
    """(mechanism, failures, nominal start, best known values, where they come from)."""
    mech = ft.load(ROBOT[case])
    if case in ("table2", "table4"):
        K = 1 if case == "table2" else 2
        rep = ft.analyze(mech.jacobian(mech.q0), K)
        return mech, K, False, tuple(lvl.worst for lvl in rep.levels), "the design at q = 0"
    path = ROOT / "robots" / "reference" / f"{ROBOT[case]}_search.json"
    ref = json.loads(path.read_text())
    return mech, 1, True, (ref["worst_rho1"],), str(path.relative_to(ROOT))


def reached(values, target) -> bool:
    return all(v >= t for v, t in zip(values, target))


def run(mech, K, nominal, seed, target, **kw) -> dict:
    c0 = time.process_time()
    first_cpu = [float("inf")]

    def progress(done, total, best=(), **info) -> None:
        if not np.isfinite(first_cpu[0]) and best and reached(best, target):
            first_cpu[0] = time.process_time() - c0

    res = ft.search(mech, max_failures=K, seed=seed, include_nominal=nominal, progress=progress,
                    **kw)
    cpu = time.process_time() - c0
    hit = [h[0] for h in res.history if reached(h[3], target)]
    ok = reached(res.worst, target)
    return {"ok": ok, "t": hit[0] if ok and hit else float("inf"),
            "tc": first_cpu[0] if ok else float("inf"), "wall": res.seconds,
            "cpu": cpu, "values": res.worst, "result": res}


def fmt(t: float) -> str:
    return f"{t:6.3f} s" if np.isfinite(t) else "not reached"


def unconstrained(case: str, seeds: int, baseline_seeds: int, budget: float) -> None:
    mech, K, nominal, best, source = setup(case)
    target = tuple(b - 1e-3 for b in best)
    ours = [run(mech, K, nominal, s, target, min_manipulability=0, robust_radius=0)
            for s in range(seeds)]
    ok = sum(o["ok"] for o in ours)
    med_t = float(np.median([o["t"] for o in ours]))
    med_tc = float(np.median([o["tc"] for o in ours]))
    tgt = ", ".join(f"rho{f + 1} >= {t:.5f}" for f, t in enumerate(target))
    print(f"\n{case} ({mech.name}, failures {K}, unconstrained; best known "
          f"{', '.join(f'{b:.6f}' for b in best)} from {source}; target {tgt})")
    print(f"  search (screened)    : {ok:2d}/{seeds} seeds within 1e-3; median time to target "
          f"{fmt(med_tc)} CPU ({fmt(med_t)} wall); median run "
          f"{np.median([o['cpu'] for o in ours]):.2f} s CPU "
          f"({np.median([o['wall'] for o in ours]):.2f} s wall)")
    for s, o in enumerate(ours):
        if not o["ok"]:
            print(f"  missed with seed {s}: "
                  + ", ".join(f"rho{f + 1} = {v:.5f}" for f, v in enumerate(o["values"])))
    if baseline_seeds > 0:
        base = [run(mech, K, nominal, s, target, min_manipulability=0, robust_radius=0,
                    screen=0, starts=500, time_limit=budget) for s in range(baseline_seeds)]
        ok_b = sum(b["ok"] for b in base)
        med_b = float(np.median([b["tc"] for b in base]))
        med_o = float(np.median([o["tc"] for o in ours[:baseline_seeds]]))
        ratio = (f"{med_b / med_o:.1f}x" if np.isfinite(med_b) and np.isfinite(med_o)
                 else "n/a (a median is not reached)")
        print(f"  baseline (Sobol, 500): {ok_b:2d}/{baseline_seeds} seeds; median time to target "
              f"{fmt(med_b)} CPU; median run {np.median([b['cpu'] for b in base]):.2f} s CPU "
              f"({np.median([b['wall'] for b in base]):.2f} s wall, time limit {budget:g} s "
              "wall)")
        cpu_b = np.median([b["cpu"] for b in base])
        cpu_o = np.median([o["cpu"] for o in ours[:baseline_seeds]])
        print(f"  ratio on the same {baseline_seeds} seeds: median CPU time to target "
              f"baseline/screened {ratio}; median CPU per run {cpu_b / cpu_o:.1f}x"
              + (" (one seed: which strategy is luckier on it, not a ratio to quote; run "
                 "without --quick for five)" if baseline_seeds == 1 else ""))
    sys.stdout.flush()


def floored(case: str, seeds: int) -> None:
    mech, K, nominal, _, _ = setup(case)
    runs = [run(mech, K, nominal, s, (np.inf,)) for s in range(seeds)]
    res = [r["result"] for r in runs]
    ratio_w = [r.dexterity.manipulability / r.floor.min_manipulability for r in res]
    below = sum(x < 1 - 1e-6 for x in ratio_w)
    print(f"\n{case} ({mech.name}, failures {K}, default floor; {res[0].floor.describe()})")
    print(f"  {seeds - below}/{seeds} seeds at or above the floor (min w(J)/W = "
          f"{min(ratio_w):.4f}); none singular: {not any(r.dexterity.singular for r in res)}")
    print("  worst rho1 per seed   : " + " ".join(f"{r.level(1).worst:.4f}" for r in res))
    print("  robust rho1 (+-0.01)  : " + " ".join(f"{r.robust.worst[0]:.4f}" for r in res)
          + f"  (sampled, {res[0].robust.samples} perturbations)")
    print("  sigma_min(J) per seed : " + " ".join(f"{r.dexterity.sigma_min:.4f}" for r in res))
    print(f"  median run {np.median([r['cpu'] for r in runs]):.2f} s CPU "
          f"({np.median([r['wall'] for r in runs]):.2f} s wall)")
    sys.stdout.flush()


def curve() -> None:
    mech = ft.load("panda")
    c0 = time.process_time()
    c = tradeoff(mech, seed=0)
    cpu = time.process_time() - c0
    print(f"\npanda trade-off (w >= 0 ... 0.5 w_max, {len(c.fractions)} points): "
          f"{c.seconds:.1f} s wall, {cpu:.1f} s CPU; w_max = {c.w_max:.4f}")
    for i, fr in enumerate(c.fractions):
        print(f"  w >= {fr:.2f} w_max: worst rho1 {c.worst[i, 0]:.4f}, w/w_max "
              f"{c.manipulability[i] / c.w_max:.3f}, sigma_min {c.sigma_min[i]:.4f}, robust rho1 "
              f"{c.robust[i]:.4f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="search benchmark")
    parser.add_argument("--quick", action="store_true", help="3 seeds per robot, baseline on 1")
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--baseline-seeds", type=int, default=None)
    parser.add_argument("--floor-seeds", type=int, default=None)
    parser.add_argument("--budget", type=float, default=None,
                        help="baseline time limit per seed, wall seconds (default 10; --quick 3)")
    parser.add_argument("--case", action="append", choices=CASES)
    parser.add_argument("--no-tradeoff", action="store_true")
    args = parser.parse_args(argv)
    seeds = (3 if args.quick else 20) if args.seeds is None else args.seeds
    base = args.baseline_seeds if args.baseline_seeds is not None else (1 if args.quick else 5)
    fseeds = (1 if args.quick else 5) if args.floor_seeds is None else args.floor_seeds
    budget = (3.0 if args.quick else 10.0) if args.budget is None else args.budget
    if seeds < 1 or fseeds < 0 or budget <= 0:
        parser.error(f"--seeds must be >= 1, --floor-seeds >= 0 and --budget > 0, got "
                     f"{seeds}, {fseeds}, {budget:g}")
    cases = args.case or list(CASES)
    w0, c0 = time.perf_counter(), time.process_time()
    print(f"fault-tolerance {ft.__version__}: search benchmark, {seeds} seeds per robot "
          f"(baseline on {base}, default floor on {fseeds})")
    for case in cases:
        unconstrained(case, seeds, base if case in ("panda", "tiago", "xarm7") else 0, budget)
    for case in cases:
        if fseeds > 0:  # 0: no default-floor rows
            floored(case, fseeds)
    if not args.no_tradeoff:
        curve()
    print(f"\ntotal {time.perf_counter() - w0:.1f} s wall, {time.process_time() - c0:.1f} s CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
