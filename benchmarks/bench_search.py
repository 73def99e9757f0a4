"""Benchmark of ``fault_tolerance.search`` against a naive baseline, over 20 seeds.

Cases (the issue's "must show"):
  table2   the paper's 7R arm (Table II), random starts only: worst rho1 >= 0.3775
  table4   the paper's 8R arm (Table IV), --failures 2, random starts only:
           rho1 >= 0.4995 and rho2 >= 0.0955
  panda    the Panda within its joint limits, default settings: worst rho1 within 1e-3 of
           the reference in robots/reference/panda_search.json

For each seed the project's search runs with its default settings (the paper's arms without
the nominal start q = 0, which is optimal by construction) and the time to reach the target
is read from its improvement history. The baseline, run in the same process, is what a user
would write with scipy alone: SLSQP on the worst case itself (non-smooth) with
finite-difference gradients, level by level (level 2 constrained to keep level 1 within the
tolerance), from uniformly random starts within the limits, until the target is reached or
the time budget is spent. Printed: success rates, the median time to target over all seeds
(a seed that misses the target counts as infinitely slow) and the ratio of the medians.

Usage:
    .venv/bin/python benchmarks/bench_search.py [--seeds 20] [--budget 10] [--case panda ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

import fault_tolerance as ft
from fault_tolerance.analysis import worst_case_batch

ROOT = Path(__file__).resolve().parents[1]


def targets(case: str) -> tuple[float, ...]:
    if case == "table2":
        return (0.3775,)
    if case == "table4":
        return (0.4995, 0.0955)
    ref = json.loads((ROOT / "robots" / "reference" / "panda_search.json").read_text())
    return (ref["worst_rho1"] - 1e-3,)


def setup(case: str):
    if case == "table2":
        return ft.load("table2-7r"), 1, False
    if case == "table4":
        return ft.load("table4-8r"), 2, False
    return ft.load("panda"), 1, True


def reached(values, target) -> bool:
    return all(v >= t for v, t in zip(values, target))


def run_project(mech, K, nominal, seed, target) -> tuple[bool, float, float, tuple]:
    """(success, seconds to target, total seconds, values) of the project's default search."""
    res = ft.search(mech, max_failures=K, seed=seed, include_nominal=nominal)
    hit = [h[0] for h in res.history if reached(h[3], target)]
    ok = reached(res.worst, target)
    return ok, (hit[0] if ok and hit else float("inf")), res.seconds, res.worst


def worst(mech, q, f) -> float:
    w = worst_case_batch(mech.jacobian(q)[None], f)[0]
    return 0.0 if not np.isfinite(w) else float(w)


def run_baseline(mech, K, seed, target, budget, tol=1e-4) -> tuple[bool, float, int]:
    """(success, seconds to target, starts used) of SLSQP + finite differences."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    bounds = list(zip(lo, hi)) if np.all(np.isfinite(mech.lower)) else None
    t0 = time.perf_counter()
    best: tuple[float, ...] = ()
    starts = 0
    while time.perf_counter() - t0 < budget:
        starts += 1
        q = lo + rng.random(mech.n) * (hi - lo)
        values = []
        cons = []
        for f in range(1, K + 1):
            res = minimize(lambda x, f=f: -worst(mech, x, f), q, method="SLSQP", bounds=bounds,
                           constraints=cons, options={"maxiter": 200})
            q = res.x
            v = worst(mech, q, f)
            values.append(v)
            cons = cons + [{"type": "ineq",
                            "fun": lambda x, f=f, v=v: worst(mech, x, f) - (v - tol / 2)}]
        values = tuple(worst(mech, q, f) for f in range(1, K + 1))
        if not best or values > best:
            best = values
        if reached(values, target):
            return True, time.perf_counter() - t0, starts
    return False, float("inf"), starts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="search benchmark")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--budget", type=float, default=10.0,
                        help="baseline time budget per seed, seconds (default 10)")
    parser.add_argument("--case", action="append", choices=("table2", "table4", "panda"))
    args = parser.parse_args(argv)
    cases = args.case or ["table2", "table4", "panda"]
    print(f"fault-tolerance {ft.__version__}: search benchmark, {args.seeds} seeds, "
          f"baseline budget {args.budget:g} s per seed")
    for case in cases:
        mech, K, nominal = setup(case)
        target = targets(case)
        ours, base = [], []
        for seed in range(args.seeds):
            ours.append(run_project(mech, K, nominal, seed, target))
            base.append(run_baseline(mech, K, seed, target, args.budget))
        ok_o = sum(o[0] for o in ours)
        ok_b = sum(b[0] for b in base)
        # Median time to target over all seeds; a seed that never reaches it counts as
        # infinitely slow (so a median above the budget means most seeds failed).
        med_o = float(np.median([o[1] for o in ours]))
        med_b = float(np.median([b[1] for b in base]))
        tot_o = float(np.median([o[2] for o in ours]))

        def fmt(t: float) -> str:
            return f"{t:7.3f} s" if np.isfinite(t) else f"> {args.budget:g} s (not reached)"

        if np.isfinite(med_b):
            ratio = f"{med_b / med_o:.1f}x"
        else:
            ratio = f">= {args.budget / med_o:.1f}x (baseline median censored at the budget)"
        tgt = ", ".join(f"rho{f + 1} >= {t:.4f}" for f, t in enumerate(target))
        print(f"\n{case} ({mech.name}, failures {K}; target {tgt})")
        print(f"  search (default)     : success {ok_o:2d}/{args.seeds}, median time to target "
              f"{fmt(med_o)} (median run {tot_o:.2f} s)")
        print(f"  baseline SLSQP + FD  : success {ok_b:2d}/{args.seeds}, median time to target "
              f"{fmt(med_b)} (budget {args.budget:g} s per seed, median starts "
              f"{int(np.median([b[2] for b in base]))})")
        print(f"  ratio                : success rate {ok_o / args.seeds:.2f} vs "
              f"{ok_b / args.seeds:.2f}; median time to target baseline/search {ratio}")
        missed = [(seed, o[3]) for seed, o in enumerate(ours) if not o[0]]
        for seed, values in missed:
            print(f"  search missed the target with seed {seed}: "
                  + ", ".join(f"rho{f + 1} = {v:.5f}" for f, v in enumerate(values)))
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
