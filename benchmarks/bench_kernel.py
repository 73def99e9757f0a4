"""Benchmark: the batch kernel and analyze against same-process baselines (issue 9 goals).

Run: ``.venv/bin/python benchmarks/bench_kernel.py [--quick] [--accuracy]``

Every row of the issue's goal table, each against a baseline run in this process:
  * naive: column deletion per configuration and per subset (eq. 2, ``np.delete`` +
    ``det(Jr Jr^T) / det(J J^T)``);
  * lean Pinocchio loop: ``computeFrameJacobian`` per configuration with precomputed
    slices (``Mechanism._jacobians_pinocchio``);
  * numpy-SVD reference: ``fault_tolerance.batch.reference.worst_case_reference``, the
    kernel's contract computed the plain way (an SVD per configuration, rho by column
    deletion: an SVD of every reduced Jacobian);
  * reference end to end: ``mech.jacobian`` per configuration + the reference;
  * previous analyze: one SVD, LU determinants of every principal block (``old_analyze``).
Figures are medians of CPU time (``time.process_time``) and of wall time
(``time.perf_counter``) over repeats, the candidates of a row interleaved repeat by repeat
(same load for each); ratios are baseline / project (> 1: faster). Peak
memory of analyze is from ``tracemalloc``. Before timing, each fast path is checked
against its baseline (max abs difference printed).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import itertools
import os
import statistics
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from math import comb

import numpy as np
from oracles import naive_rho

import fault_tolerance as ft
from fault_tolerance.batch import kernel as batch_kernel
from fault_tolerance.batch.reference import worst_case_reference
from fault_tolerance.core.numerics import MINOR_EPS, rho_from_minors


# --------------------------------------------------------------------------- baselines
def naive_worst(Js: np.ndarray, f: int) -> np.ndarray:
    """Naive worst case per configuration (a Python loop over configurations)."""
    return np.array([naive_rho(J, f).min() for J in Js])


def reference_worst(jacobians: np.ndarray, f: int = 1) -> np.ndarray:
    """The worst rho of level f by the numpy-SVD reference (column deletion), NaN if singular."""
    return worst_case_reference(jacobians, int(f), singular_values=False).worst[:, int(f) - 1]


def old_analyze(J: np.ndarray, K: int) -> list[np.ndarray]:
    """The previous analyze's work: SVD null space, LU determinants of every block, stats."""
    m, n = J.shape
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    N = vt[m:].T
    P = N @ N.T
    out = []
    for f in range(1, K + 1):
        idx = np.fromiter(itertools.chain.from_iterable(itertools.combinations(range(n), f)),
                          dtype=int, count=comb(n, f) * f).reshape(-1, f)
        rho = rho_from_minors(np.linalg.det(P[idx[:, :, None], idx[:, None, :]]))
        k = int(np.argmin(rho))
        keep = np.ones(n, dtype=bool)
        keep[idx[k]] = False
        np.linalg.svd(J[:, keep], compute_uv=False)
        float(rho.max()), float(rho.mean()), float(np.sum(rho**2))
        out.append(rho)
    return out


# ----------------------------------------------------------------------------- timing
def timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(median CPU seconds, median wall seconds) of ``fn`` over ``repeat`` runs."""
    cpu, wall = [], []
    for _ in range(repeat):
        c, w = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c)
        wall.append(time.perf_counter() - w)
    return statistics.median(cpu), statistics.median(wall)


def timed_together(fns: list[Callable[[], object]], repeat: int) -> list[tuple[float, float]]:
    """:func:`timed` for several functions, interleaved repeat by repeat.

    On a shared machine the load changes within seconds; alternating the candidates
    exposes them to the same load, so the ratios of the medians are steadier.
    """
    cpu: list[list[float]] = [[] for _ in fns]
    wall: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            c, w = time.process_time(), time.perf_counter()
            fn()
            cpu[k].append(time.process_time() - c)
            wall[k].append(time.perf_counter() - w)
    return [(statistics.median(c), statistics.median(w)) for c, w in zip(cpu, wall)]


def row(what: str, t: tuple[float, float], per: int, base: dict[str, tuple], goal: str) -> None:
    """Print one result line: per-item CPU/wall times and ratios against the baselines."""
    cpu, wall = t[0] / per * 1e6, t[1] / per * 1e6
    parts = [f"{what}: {cpu:.3g} us CPU, {wall:.3g} us wall per item"]
    for name, (bt, bper) in base.items():
        bc, bw = bt[0] / bper * 1e6, bt[1] / bper * 1e6
        parts.append(f"{bc / cpu:.2f}x (wall {bw / wall:.2f}x) vs {name} "
                     f"[{bc:.3g} us CPU]")
    print("  " + "; ".join(parts) + f"   goal: {goal}")


def random_qs(mech: ft.Mechanism, count: int, seed: int) -> np.ndarray:
    """Uniform configurations within the limits (or +-pi)."""
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, mech.n))


# ------------------------------------------------------------------------------ rows
def bench_batch(quick: bool) -> None:
    """Rows 1-3: worst_case_batch f = 1 (Panda), end to end, f = 2 (table4-8r)."""
    B = 2000 if quick else 10_000
    rep = 3 if quick else 5
    panda = ft.load("panda")
    qs = random_qs(panda, B, 0)
    Js = panda.jacobians(qs)
    nv = 200 if quick else 500
    err = np.nanmax(np.abs(ft.worst_case_batch(Js[:nv], 1) - naive_worst(Js[:nv], 1)))
    print(f"worst_case_batch vs naive deletion, max |diff| over {nv}: {err:.2e}")
    t_fast, t_naive, t_lean, t_svd = timed_together([
        lambda: ft.worst_case_batch(Js, 1), lambda: naive_worst(Js[:nv], 1),
        lambda: panda._jacobians_pinocchio(qs, "local_world_aligned"),
        lambda: reference_worst(Js, 1)], rep)
    print(f"1. worst_case_batch, f = 1, {B} Panda Jacobians")
    row("worst_case_batch", t_fast, B,
        {"naive": (t_naive, nv), "lean Pinocchio Jacobian loop": (t_lean, B),
         "numpy-SVD reference": (t_svd, B)},
        ">= 80x naive and >= 1.0x the lean loop")

    ref_n = 1000 if quick else 3000

    def reference() -> None:
        J = np.stack([panda.jacobian(q) for q in qs[:ref_n]])
        reference_worst(J, 1)

    wc = ft.worst_case(panda, qs, 1)
    err = np.nanmax(np.abs(wc.worst[:, 0] - reference_worst(Js, 1)))
    print(f"2. configurations -> worst rho_1, Panda, end to end ({B} configurations, "
          f"max |diff| vs the reference {err:.2e})")
    t_ref, t_e2e, t_e2e_ns, t_jac = timed_together([
        reference, lambda: ft.worst_case(panda, qs, 1),
        lambda: ft.worst_case(panda, qs, 1, singular_values=False),
        lambda: panda.jacobians(qs)], rep)
    row("ft.worst_case (all fields)", t_e2e, B, {"reference": (t_ref, ref_n)},
        ">= 6x (<= 2.5 us)")
    row("ft.worst_case(singular_values=False)", t_e2e_ns, B, {"reference": (t_ref, ref_n)},
        ">= 6x (<= 2.5 us)")
    row("  of which Mechanism.jacobians", t_jac, B,
        {"lean Pinocchio Jacobian loop": (t_lean, B)}, "(chain vs loop)")

    t4 = ft.load("table4-8r")
    qs4 = random_qs(t4, B, 1)
    J4 = t4.jacobians(qs4)
    err = np.nanmax(np.abs(ft.worst_case_batch(J4, 2) - reference_worst(J4, 2)))
    print(f"3. worst_case_batch, f = 2, {B} table4-8r Jacobians (max |diff| vs the reference "
          f"{err:.2e})")
    t_f2, t_f2_ref = timed_together([lambda: ft.worst_case_batch(J4, 2),
                                     lambda: reference_worst(J4, 2)], rep)
    row("worst_case_batch f = 2", t_f2, B, {"numpy-SVD reference": (t_f2_ref, B)},
        ">= 5x the SVD")


def bench_analyze(quick: bool) -> None:
    """Rows 4-6: analyze at n = 7 (f = 1), n = 30 (f <= 4), n = 40 (f <= 5)."""
    rng = np.random.default_rng(3)
    J7 = ft.load("table2-7r").jacobian(np.full(7, 0.3))
    reps = 200 if quick else 1000

    def many(fn: Callable[[], object], k: int) -> Callable[[], None]:
        def run() -> None:
            for _ in range(k):
                fn()
        return run

    err = np.abs(ft.analyze(J7, 1).level(1).rho - naive_rho(J7, 1)).max()
    print(f"4. analyze, n = 7, f = 1 (table2-7r; max |diff| vs naive {err:.2e})")
    k = reps // 10
    t_a, t_n, t_o = timed_together([many(lambda: ft.analyze(J7, 1), k),
                                    many(lambda: naive_rho(J7, 1), k),
                                    many(lambda: old_analyze(J7, 1), k)], 21)
    reps = k
    row("analyze", t_a, reps, {"naive": (t_n, reps), "previous analyze": (t_o, reps)},
        ">= 1.5x naive")

    J30 = rng.normal(size=(6, 30))
    rep = ft.analyze(J30, 4)
    err = max(np.abs(lvl.rho - r).max() for lvl, r in zip(rep.levels, old_analyze(J30, 4)))
    print(f"5. analyze, n = 30, f <= 4 (random 6 x 30; max |diff| vs previous {err:.2e})")
    t_a = timed(lambda: ft.analyze(J30, 4), 5 if quick else 11)
    t_o = timed(lambda: old_analyze(J30, 4), 3)
    print(f"  analyze: {t_a[0] * 1e3:.2f} ms CPU, {t_a[1] * 1e3:.2f} ms wall; "
          f"{t_o[0] / t_a[0]:.2f}x (wall {t_o[1] / t_a[1]:.2f}x) vs previous analyze "
          f"[{t_o[0] * 1e3:.2f} ms CPU]   goal: <= 3 ms")

    J40 = rng.normal(size=(6, 40))
    t_a = timed(lambda: ft.analyze(J40, 5), 3 if quick else 5)
    tracemalloc.start()
    ft.analyze(J40, 5)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    if quick:
        t_o, peak_o = (float("nan"), float("nan")), float("nan")
    else:
        t_o = timed(lambda: old_analyze(J40, 5), 1)
        tracemalloc.start()
        old_analyze(J40, 5)
        peak_o = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    print("6. analyze, n = 40, f <= 5 (random 6 x 40)")
    against = ("previous analyze skipped (--quick)" if quick else
               f"{t_o[0] / t_a[0]:.2f}x vs previous analyze [{t_o[0] * 1e3:.1f} ms CPU, "
               f"peak {peak_o / 1e6:.1f} MB]")
    print(f"  analyze: {t_a[0] * 1e3:.1f} ms CPU, {t_a[1] * 1e3:.1f} ms wall, peak "
          f"{peak / 1e6:.1f} MB; {against}   goal: <= 120 ms, <= 120 MB")

    from fault_tolerance.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "j40.csv")
        np.savetxt(path, J40, delimiter=",")

        def command() -> None:
            with contextlib.redirect_stdout(io.StringIO()) as out:
                code = main(["analyze", path, "--failures", "5", "--json"])
            if code != 0 or not out.getvalue().startswith("{"):
                raise RuntimeError("analyze --json failed")

        def old_json() -> None:
            from fault_tolerance.failures import failure_report
            from fault_tolerance.io.documents import to_json

            mech = ft.load(path)
            to_json(failure_report(ft.analyze(mech.jacobian(), 5)).to_document(mech, mech.q0))

        t_c = timed(command, 1 if quick else 3)
        t_j = timed(old_json, 1)
    print("7. analyze --json, n = 40, f <= 5, whole command (in process)")
    print(f"  command: {t_c[0]:.2f} s CPU, {t_c[1]:.2f} s wall; {t_j[0] / t_c[0]:.2f}x vs "
          f"the dict + to_json path [{t_j[0]:.2f} s CPU]   goal: <= 2 s")


def bench_accuracy() -> None:
    """The kernel against the numpy-SVD reference on 10^5 random configurations (no timing).

    ``--accuracy``: rho^2 of every single failure and rho itself where rho < 1e-3 (Panda),
    the worst rho for f = 2 where rho >= 1e-3 and its square everywhere (table4-8r: a
    minor's rounding of ~1e-16 is ~1e-16 / 2 rho on a small rho, which the reference's
    column deletion does not have), sigma_min and w(J) relative, the singular members.
    """
    print("accuracy: worst_case_jacobians against worst_case_reference, 100,000 configurations")
    for name, K in (("panda", 1), ("table4-8r", 2)):
        mech = ft.load(name)
        Js = mech.jacobians(random_qs(mech, 100_000, 21))
        wc = batch_kernel.worst_case_jacobians(Js, K)
        ref = worst_case_reference(Js, K)
        ok = ~ref.singular
        rho1, got1 = ref.rho1[ok], wc.rho1[ok]
        small = rho1 < 1e-3
        parts = [f"rho^2 {np.abs(got1**2 - rho1**2).max():.1e}"]
        if small.any():
            parts.append(f"rho where rho < 1e-3 ({int(small.sum())} entries) "
                         f"{np.abs(got1 - rho1)[small].max():.1e}")
        if K >= 2:
            want, got = ref.worst[ok, 1], wc.worst[ok, 1]
            big = want >= 1e-3
            parts.append(f"worst rho f = 2 where rho >= 1e-3 {np.abs(got - want)[big].max():.1e}"
                         f", its square {np.abs(got**2 - want**2).max():.1e}")
        for what, key in (("sigma_min", "sigma_min"), ("w", "manipulability")):
            rel = getattr(wc, key)[ok] / getattr(ref, key)[ok] - 1
            parts.append(f"{what} rel {np.abs(rel).max():.1e}")
        same = np.array_equal(wc.singular, ref.singular)
        print(f"  {name}: " + "; ".join(parts) + f"; singular {int(ref.singular.sum())}"
              f" ({'the same members' if same else 'DIFFERENT members'})")


def bench_memory() -> None:
    """Peak memory of ft.worst_case streaming 100k Panda configurations (K = 2)."""
    panda = ft.load("panda")
    qs = random_qs(panda, 100_000, 5)
    tracemalloc.start()
    ft.worst_case(panda, qs, 2, chunk_size=4096)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"8. ft.worst_case streaming 100,000 Panda configurations, K = 2: peak "
          f"{peak / 1e6:.1f} MB (input {qs.nbytes / 1e6:.1f} MB)")


def _cold_and_warm() -> str:
    """Seconds of the compiled kernel's load in a fresh process (warm: numba's cache)."""
    import subprocess

    code = ("import time; t = time.perf_counter(); from fault_tolerance.batch import compiled;"
            " compiled.prepare(); print(time.perf_counter() - t)")
    warm = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                check=True).stdout)
    return f"load in a fresh process {warm:.2f} s (numba's import and the cached machine code)"


def bench_fused(quick: bool) -> None:
    """Rows 9-12 (issue 26): the fused compiled kernel against the numpy kernel, one run."""
    from fault_tolerance.batch import compiled

    if not compiled.available():
        print("9-12. the fused kernel: numba is not installed (pip install '.[numba]')")
        return
    import numba

    B = 16_384 if quick else 65_536
    rep = 3 if quick else 7
    panda = ft.load("panda")
    qs = random_qs(panda, B, 0)
    print(f"9. the fused compiled kernel, {B} Panda configurations; {_cold_and_warm()}")

    def run(kernel: str, sv: bool = True) -> Callable[[], object]:
        def go() -> None:
            with compiled.use_kernel(kernel):
                ft.worst_case(panda, qs, singular_values=sv)
        return go

    run("numba")()  # loaded before timing
    numba.set_num_threads(1)
    t_np, t_nb, t_np0, t_nb0, t_pin = timed_together([
        run("numpy"), run("numba"), run("numpy", False), run("numba", False),
        lambda: panda._jacobians_pinocchio(qs[: B // 8], "local_world_aligned")], rep)
    row("numba ft.worst_case (all fields, 1 thread)", t_nb, B,
        {"numpy kernel": (t_np, B), "bare pin.computeFrameJacobian loop": (t_pin, B // 8)},
        ">= 4x the numpy kernel, <= 0.5x the Jacobian loop (>= 2x)")
    row("numba ft.worst_case(singular_values=False)", t_nb0, B,
        {"numpy kernel": (t_np0, B)},
        ">= 5x (set when the numpy path took 1.6 us: docs/performance.md)")
    numba.set_num_threads(2)
    t2, t1 = timed_together([run("numba"), _one_thread(run("numba"))], rep)
    print(f"  2 threads: {t1[1] / t2[1]:.2f}x one thread (wall; CPU {t2[0] / B * 1e9:.0f} "
          f"against {t1[0] / B * 1e9:.0f} ns per configuration; load "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)   goal: >= 1.6x")
    bench_fused_accuracy(10_000 if quick else 100_000)


def _one_thread(fn: Callable[[], object]) -> Callable[[], None]:
    def go() -> None:
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            fn()
        finally:
            numba.set_num_threads(before)
    return go


def bench_fused_accuracy(count: int) -> None:
    """Row 10: compiled against numpy on ``count`` configurations of three mechanisms."""
    from fault_tolerance.batch import compiled

    print(f"10. compiled against the numpy kernel, {count} configurations   goal: rho "
          "<= 1e-12, sigma_min and w <= 1e-11 relative")
    rng = np.random.default_rng(21)
    for name, K in (("panda", 1), ("table4-8r", 2), ("random 6 x 12", 3)):
        if name.startswith("random"):
            J = rng.normal(size=(count, 6, 12))
            want, got = batch_kernel.worst_case_jacobians(J, K), compiled.worst_case_stack(J, K)
        else:
            mech = ft.load(name)
            qs = random_qs(mech, count, 22)
            with compiled.use_kernel("numpy"):
                want = ft.worst_case(mech, qs, K)
            with compiled.use_kernel("numba"):
                got = ft.worst_case(mech, qs, K)
        ok = ~want.singular
        parts = [f"rho {np.abs(got.worst[ok] - want.worst[ok]).max():.1e}",
                 f"rho1 {np.abs(got.rho1[ok] - want.rho1[ok]).max():.1e}"]
        for what, key in (("sigma_min", "sigma_min"), ("w", "manipulability")):
            rel = getattr(got, key)[ok] / getattr(want, key)[ok] - 1
            parts.append(f"{what} rel {np.abs(rel).max():.1e}")
        same = np.array_equal(got.worst_subset, want.worst_subset)
        print(f"  {name} (K = {K}): " + "; ".join(parts) +
              f"; worst subsets {'the same' if same else 'DIFFERENT'}")


def main() -> int:
    """Run all rows."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller batches, fewer repeats")
    ap.add_argument("--accuracy", action="store_true",
                    help="only the accuracy against the SVD on 10^5 configurations")
    ap.add_argument("--fused", action="store_true", help="only rows 9-10 (the fused kernel)")
    args = ap.parse_args()
    print(f"fault-tolerance {ft.__version__}, numpy {np.__version__}, "
          f"{os.cpu_count()} CPUs; MINOR_EPS {MINOR_EPS}")
    if args.accuracy:
        bench_accuracy()
        return 0
    if args.fused:
        bench_fused(args.quick)
        return 0
    bench_batch(args.quick)
    bench_analyze(args.quick)
    if not args.quick:
        bench_memory()
    bench_fused(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
