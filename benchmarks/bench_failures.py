"""Benchmark: the failure models, vectorized over subsets, against a loop per subset.

Run: ``.venv/bin/python benchmarks/bench_failures.py [--quick]``

(a) ``ft.free_swinging_rho`` (one batched solve and SVD for all C(n, f) subsets) against a
    per-subset loop: build J_free = J_-F - J_F M_FF^-1 M_F,-F with ``np.linalg.solve``,
    then w(J_free) / w(J) with ``det``;
(b) ``failure_probabilities`` (P(S), expected rho, keep probability, the gradient by
    prefix/suffix products) against enumerating the sets one by one and the importance by
    recomputing E with each p_i doubled.

Random 6 x n Jacobians and SPD inertia matrices, baseline and project in the same process;
each timing is the best of several repeats, CPU (``time.process_time``) and wall
(``time.perf_counter``); ratios are loop / project (> 1: the project is faster). Before
timing, the script asserts that both give the same numbers (1e-9).
"""

from __future__ import annotations

import argparse
import itertools
import time
from collections.abc import Callable

import numpy as np

import fault_tolerance as ft
from fault_tolerance.failures import failure_probabilities, free_swinging_rho


def loop_free_rho(J: np.ndarray, M: np.ndarray, f: int) -> np.ndarray:
    """One subset at a time: J_free by solve, then sqrt(det(Jf Jf^T) / det(J J^T))."""
    m, n = J.shape
    det_full = np.linalg.det(J @ J.T)
    out = []
    for failed in itertools.combinations(range(n), f):
        work = [k for k in range(n) if k not in failed]
        F = list(failed)
        Jf = J[:, work] - J[:, F] @ np.linalg.solve(M[np.ix_(F, F)], M[np.ix_(F, work)])
        rho = np.sqrt(max(np.linalg.det(Jf @ Jf.T), 0.0) / det_full) if len(work) >= m else 0.0
        out.append(rho if rho >= 1e-7 else 0.0)
    return np.array(out)


def loop_expected(levels, p: np.ndarray) -> float:
    """E = P(empty) + sum_S P(S) rho(S), set by set."""
    total = float(np.prod(1 - p))
    for lvl in levels:
        for sub, rho in zip(lvl.subsets, lvl.rho, strict=True):
            s = set(sub.tolist())
            total += rho * float(np.prod([p[i] if i in s else 1 - p[i] for i in range(len(p))]))
    return total


def loop_importance(levels, p: np.ndarray) -> np.ndarray:
    base = loop_expected(levels, p)
    out = []
    for i in range(p.size):
        q = p.copy()
        q[i] *= 2
        out.append(base - loop_expected(levels, q))
    return np.array(out)


def best_of(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(best CPU seconds, best wall seconds) over ``repeats`` calls."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return min(cpu), min(wall)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    sizes = [(8, 2), (10, 3)] if args.quick else [(8, 2), (10, 3), (12, 3), (14, 4)]
    rng = np.random.default_rng(0)
    print("(a) free-swinging rho for every f-subset, 6 x n")
    print(f"{'n':>3} {'f':>2} {'C(n,f)':>7} {'project ms':>11} {'loop ms':>9} "
          f"{'CPU ratio':>9} {'wall ratio':>10}")
    for n, f in sizes:
        J = rng.normal(size=(6, n))
        A = rng.normal(size=(n, n))
        M = A @ A.T + n * np.eye(n)
        fast = free_swinging_rho(J, M, f)
        slow = loop_free_rho(J, M, f)
        if not np.allclose(fast, slow, rtol=1e-9, atol=1e-12):
            raise SystemExit(f"disagreement at n={n}, f={f}: {np.abs(fast - slow).max()}")
        pc, pw = best_of(lambda J=J, M=M, f=f: free_swinging_rho(J, M, f), repeats)
        lc, lw = best_of(lambda J=J, M=M, f=f: loop_free_rho(J, M, f), repeats)
        print(f"{n:>3} {f:>2} {len(fast):>7} {1e3 * pw:>11.2f} {1e3 * lw:>9.2f} "
              f"{lc / max(pc, 1e-9):>9.1f} {lw / pw:>10.1f}")
    print("\n(b) failure probabilities (expected rho, keep probability, importance), 6 x n")
    print(f"{'n':>3} {'K':>2} {'sets':>6} {'project ms':>11} {'loop ms':>9} "
          f"{'CPU ratio':>9} {'wall ratio':>10}")
    for n, K in sizes:
        J = rng.normal(size=(6, n))
        rep = ft.analyze(J, max_failures=K)
        p = rng.uniform(0.001, 0.3, size=n)
        fast = failure_probabilities(rep.levels, p, rep.joint_names)
        slow = loop_importance(rep.levels, p)
        if not (np.allclose(fast.importance, slow, atol=1e-9)
                and abs(fast.expected_rho - loop_expected(rep.levels, p)) < 1e-9):
            raise SystemExit(f"disagreement at n={n}, K={K}")
        sets = sum(len(lvl.rho) for lvl in rep.levels)
        pc, pw = best_of(lambda r=rep, p=p: failure_probabilities(r.levels, p, r.joint_names),
                         repeats)
        lc, lw = best_of(lambda r=rep, p=p: loop_importance(r.levels, p), max(1, repeats // 3))
        print(f"{n:>3} {K:>2} {sets:>6} {1e3 * pw:>11.2f} {1e3 * lw:>9.2f} "
              f"{lc / max(pc, 1e-9):>9.1f} {lw / pw:>10.1f}")


if __name__ == "__main__":
    main()
