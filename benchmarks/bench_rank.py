"""Benchmark: ``ft.rank`` of the 7R design of eq. (11), CI size and the 7! x 2,000 goal.

Run: ``.venv/bin/python benchmarks/bench_rank.py [--full] [--subset N] [--paths]``

0. The candidate path, old vs new, same process and candidates: the old task realized each
   candidate alone (``dh_from_jacobian``), built its Pinocchio model and chain
   (``DHTable.mechanism()``, ``Mechanism.jacobians``) and checked the design point per arm;
   ``rank_task`` now realizes a block at once (``dh_tables``) and evaluates one batched chain
   (``ArmBatch``). Both in rank's candidate blocks; printed: the ratio of CPU and wall time
   and the largest differences of the measures, at the notebook's size (5,040 orders x 16
   samples) and at the goal's (24 orders x 2,000).
1. CI size: 120 orders x 200 samples, f = 1, in process and with ``workers=2`` (goal <= 60 s).
2. Baseline in the same process: the same first candidates measured by a plain loop
   (realize, Mechanism.jacobians, kernel, and sigma_min after each column deletion by one SVD
   per deleted column), against ``rank`` on the same candidates: ratio of CPU and wall time.
3. The goal, all 5,040 orders x 2,000 samples, f = 1, ``workers=2`` (<= 10 min): with
   ``--full`` the whole run; otherwise ``--subset`` orders (default 240) x 2,000 samples,
   extrapolated linearly in the number of candidates (tasks are independent; cluster start-up
   is measured separately and not extrapolated).
Times are wall (perf_counter) and this process's CPU (process_time; the Dask workers' CPU is
not in it). The machine is shared, so wall times vary with the load; the ratios less so.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import fault_tolerance as ft
from fault_tolerance.core.analysis import null_space, rho_from_null_space
from fault_tolerance.ranking.candidates import all_orders, candidate_jacobian
from fault_tolerance.ranking.measures import (
    finalize,
    measure_names,
    reduce_block,
    sample_quantities,
)
from fault_tolerance.ranking.source import resolve_source
from fault_tolerance.ranking.task import TASK_CONFIGURATIONS, RankPlan, rank_task
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling import chunk_configurations


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def baseline(J: np.ndarray, orders: np.ndarray, samples: int, seed: int) -> np.ndarray:
    """A plain per-candidate loop: the mean of post-failure sigma_min per candidate."""
    qs = chunk_configurations(np.full(7, -np.pi), np.full(7, np.pi), seed, 0, samples, samples)
    out = []
    for o in orders:
        mech = ft.dh_from_jacobian(J, order=o).mechanism()
        wc = worst_case(mech, qs)
        Js = mech.jacobians(qs)
        post = np.min([np.linalg.svd(np.delete(Js, i, axis=2), compute_uv=False)[:, -1]
                       for i in range(7)], axis=0)
        out.append((wc.worst[:, 0].mean(), post.mean()))
    return np.array(out)


def old_task(plan: RankPlan) -> tuple:
    """The rank task before batching (one candidate block, sample block 0), kept as baseline."""
    n = plan.orders.shape[1]
    qs = chunk_configurations(np.full(n, -np.pi), np.full(n, np.pi), plan.seed, 0,
                              plan.sample_block, plan.samples)
    values, singular, d_rho, d_err = [], [], [], []
    for c in range(plan.orders.shape[0]):
        order = plan.orders[c].astype(np.int64)
        J = candidate_jacobian(plan.jacobian, plan.signs[c])
        mech = ft.dh_from_jacobian(J, order=order, tip_length=plan.tip_length).mechanism()
        N_arm, N_des = null_space(mech.jacobian(mech.q0)), null_space(J[:, order])
        r_arm = rho_from_null_space(N_arm, 1)
        d_err.append(np.max(np.abs(r_arm - rho_from_null_space(N_des, 1))))
        d_rho.append([r_arm.min()])
        v, s = sample_quantities(mech.jacobians(qs), plan.max_failures)
        values.append(v)
        singular.append(s)
    part = reduce_block(np.stack(values), np.stack(singular), plan.keep)
    return part, np.array(d_rho), np.array(d_err)


def task_spec(J: np.ndarray, orders: np.ndarray, samples: int) -> RankPlan:
    """The plan of one task holding every candidate and every sample."""
    return RankPlan.of(J, orders, np.ones(orders.shape), samples=samples, sample_block=samples,
                       seed=0, max_failures=1, candidate_block=len(orders))


def compare_paths(J: np.ndarray, orders: np.ndarray, samples: int) -> None:
    """Old and new task bodies on the same candidates, in rank's candidate blocks."""
    block = max(1, TASK_CONFIGURATIONS // samples)
    specs = [task_spec(J, orders[i:i + block], samples) for i in range(0, len(orders), block)]
    wo, co, old = timed(lambda: [old_task(sp) for sp in specs])
    wn, cn, new = timed(lambda: [rank_task(sp, 0) for sp in specs])
    m_old = np.concatenate([finalize(r[0]) for r in old])
    m_new = np.concatenate([finalize(r[0]) for r in new])
    names = measure_names(1)
    smin = np.array(["post_smin" in nm for nm in names])
    rel = np.abs(m_new - m_old) / np.maximum(np.abs(m_old), 1e-300)
    rel[np.isnan(m_old) & np.isnan(m_new)] = 0.0
    d_rho = max(np.abs(a[1] - b[1]).max() for a, b in zip(old, new))
    C = len(orders)
    print(f"{C:5d} orders x {samples:5d} samples: old {co:7.2f} s cpu ({co / C * 1e3:6.2f} ms "
          f"per arm), wall {wo:7.2f} s;  new {cn:6.2f} s cpu ({cn / C * 1e3:5.2f} ms per arm), "
          f"wall {wn:6.2f} s;  ratio cpu {co / cn:5.1f}x  wall {wo / wn:5.1f}x")
    print(f"      same measures: max relative difference {rel[:, ~smin].max():.1e} (w, rho, "
          f"pre sigma_min), post_smin {np.abs(m_new - m_old)[:, smin].max():.1e} absolute "
          f"(eigenvalues of G - c c^T: ~sqrt(eps) |J|); design rho {d_rho:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="run all 5,040 orders x 2,000")
    ap.add_argument("--subset", type=int, default=240, help="orders of the extrapolated run")
    ap.add_argument("--paths", action="store_true", help="only the old vs new candidate path")
    args = ap.parse_args()
    J = resolve_source("eq11-jacobian").jacobian

    print("== candidate path: old (a Pinocchio model per arm) vs new (one batched chain) ==")
    rank_task(task_spec(J, all_orders(7)[:8], 8), 0)  # imports outside the timings
    compare_paths(J, all_orders(7), 16)
    compare_paths(J, all_orders(7)[::210], 2000)
    if args.paths:
        return

    print("== CI size: 120 orders x 200 samples, f = 1 ==")
    w, c, r1 = timed(lambda: ft.rank(J, orders=120, samples=200))
    print(f"in process : wall {w:6.2f} s  cpu {c:6.2f} s  "
          f"{120 * 200 / w:,.0f} configurations/s  (goal <= 60 s)")
    w2, c2, r2 = timed(lambda: ft.rank(J, orders=120, samples=200, workers=2))
    same = np.array_equal(r1.measures, r2.measures)
    print(f"workers=2  : wall {w2:6.2f} s  (cluster start-up included)  identical: {same}")

    print("== baseline (plain loop) vs rank, same 24 candidates x 500 samples, in process ==")
    orders = r1.orders[:24]
    wb, cb, base = timed(lambda: baseline(J, orders, 500, 0))
    wr, cr, rr = timed(lambda: ft.rank(J, orders=orders, samples=500))
    agree = np.allclose(base[:, 0], rr.column("rho1_mean")) and np.allclose(
        base[:, 1], rr.column("post_smin_mean"), rtol=1e-7)
    print(f"baseline   : wall {wb:6.2f} s  cpu {cb:6.2f} s")
    print(f"rank       : wall {wr:6.2f} s  cpu {cr:6.2f} s   ratio baseline/rank: "
          f"cpu {cb / cr:.2f}x  wall {wb / wr:.2f}x   same values: {agree}")

    print("== load-independent estimate: CPU of 24 orders x 2,000 samples in process ==")
    wi, ci, _ = timed(lambda: ft.rank(J, orders=24, samples=2000))
    per = ci / 24
    print(f"cpu {ci:6.2f} s (wall {wi:6.2f} s): {per * 1e3:.0f} ms CPU per candidate, "
          f"{ci / 48000 * 1e6:.1f} us per configuration; 5,040 orders on 2 idle cores: "
          f"{per * 5040 / 2:6.1f} s + start-up (goal 600 s)")

    print("== goal: 5,040 orders x 2,000 samples, f = 1, workers=2 (<= 600 s) ==")
    ws, _, _ = timed(lambda: ft.rank(J, orders=[list(range(7))], samples=8, workers=2))
    print(f"cluster start-up + 1 tiny task: {ws:.2f} s")
    count = 5040 if args.full else int(args.subset)
    wg, cg, rg = timed(lambda: ft.rank(J, orders=count if count < 5040 else "all",
                                       samples=2000, workers=2))
    rate = count * 2000 / max(wg - ws, 1e-9)
    print(f"{count} orders x 2000: wall {wg:7.2f} s  ({rate:,.0f} configurations/s, "
          f"{count / max(wg - ws, 1e-9):.2f} candidates/s after start-up)")
    if count < 5040:
        est = ws + 5040 * 2000 / rate
        print(f"extrapolated to 5,040 orders: {est:7.1f} s  (goal 600 s; "
              f"{'met' if est <= 600 else 'not met'} at this load)")
    else:
        print(f"goal {'met' if wg <= 600 else 'not met'} ({wg:.1f} s)")
    best = int(rg.ranking[0])
    print(f"best by {rg.score_name}: #{best} order {rg.order_text(best)} "
          f"({rg.score[best]:.4f}); design check {rg.design_error.max():.1e}")


if __name__ == "__main__":
    main()
