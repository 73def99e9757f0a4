"""Cross-checks of the self-motion engine on many targets (issue 22's trust, not its speed).

Run: ``.venv/bin/python benchmarks/smm_crosscheck.py [--targets N] [--fine STEP]``

For pose targets made from random configurations of the paper's 7R, the Panda, the xArm7
and the iiwa14 (DH table), per arm:

1. the configuration each target was made from lies on a found component (the engine's
   own membership test: the corrector on the section through it lands on it);
2. the default trace (step 0.25) against one with step ``--fine`` (whose stations see
   everything between the default's): targets whose component counts differ, components
   whose counts of critical points, singular points or runs differ, the largest difference
   of a whole-component joint range end;
3. every run's joint ranges lie within the joint limits;
4. with ``--against-seeds N``: the targets where the default seeds (and their rounds) found
   fewer components than N seeds.

``--step-turn X`` traces the default (not the fine) trace with another step-control target
(``continuation.STEP_TURN``), as the stop-34 sweep did; ``--arms`` a subset.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import fault_tolerance as ft  # noqa: E402
from fault_tolerance.manifolds import continuation  # noqa: E402
from fault_tolerance.manifolds.engine import _members_all  # noqa: E402
from fault_tolerance.manifolds.torus import TWO_PI  # noqa: E402
from fault_tolerance.robot.task import task_coordinates, task_targets  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ARMS = {"table2-7r": "table2-7r", "panda": "panda", "xarm7": "xarm7",
        "iiwa14": str(ROOT / "tests" / "data" / "iiwa14-dh.csv")}


def configurations(mech: ft.Mechanism, count: int, seed: int) -> np.ndarray:
    """(count, n) random configurations inside the limits (the whole circle where none)."""
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    return lo + (hi - lo) * np.random.default_rng(seed).uniform(0.02, 0.98, (count, mech.n))


def on_found(mech: ft.Mechanism, Q: np.ndarray, X: np.ndarray, sms) -> int:
    """How many of the configurations Q lie on none of their target's components."""
    missed = 0
    for q, x, sm in zip(Q, X, sms):
        curves = [_as_curve(c) for c in sm.components]
        if not curves:
            missed += 1
            continue
        on = _members_all(mech, task_targets(mech, x), np.zeros(1, dtype=int), q[None],
                          curves, np.zeros(len(curves), dtype=int), sm.periodic)
        missed += not on.any()
    return missed


def _as_curve(comp):
    """A component's stations as the engine's membership test reads them."""
    from fault_tolerance.manifolds.continuation import Curve

    P = np.unwrap(comp.points, axis=0)
    T = np.gradient(P, axis=0)
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    return Curve(points=P, tangents=T, arc=comp.arc, orientation=np.ones(len(P)),
                 closed=comp.closed, reason=comp.reason, rejected=0)


def against_fine(coarse, fine) -> tuple[int, int, int, int, float]:
    """(targets, critical, singular, runs) counts that differ, and the largest range gap."""
    counts = crit = sing = runs = 0
    worst = 0.0
    for cs, fs in zip(coarse, fine):
        if len(cs.components) != len(fs.components):
            counts += 1
            continue
        for cc in cs.components:
            d = [sum(abs(a.lower - b.lower) + abs(a.upper - b.upper)
                     for a, b in zip(cc.ranges, cf.ranges)) for cf in fs.components]
            # the nearest ranges, then the nearest length (components whose every joint
            # covers the full circle have the same ranges)
            k = min(range(len(d)), key=lambda i: (round(d[i], 6),
                                                  abs(cc.length - fs.components[i].length)))
            cf = fs.components[k]
            worst = max(worst, d[k])
            crit += len(cc.critical) != len(cf.critical)
            sing += len(cc.singular) != len(cf.singular)
            runs += len(cc.runs) != len(cf.runs)
    return counts, crit, sing, runs, worst


def runs_outside(mech: ft.Mechanism, sms) -> tuple[int, int]:
    """(runs, runs with a joint range outside the joint limits) over the limited joints."""
    total = bad = 0
    for sm in sms:
        for c in sm.components:
            for run in c.runs:
                total += 1
                for j, r in enumerate(run.ranges):
                    if not np.isfinite(mech.lower[j]) or mech.upper[j] - mech.lower[j] >= TWO_PI:
                        continue
                    lo = r.lower + TWO_PI * np.round((mech.lower[j] - r.lower) / TWO_PI)
                    if lo < mech.lower[j] - 1e-9:
                        lo += TWO_PI
                    if r.full or lo + r.width > mech.upper[j] + 1e-9:
                        bad += 1
                        break
    return total, bad


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--targets", type=int, default=200, help="targets per arm (default 200)")
    p.add_argument("--fine", type=float, default=0.05, help="the fine trace's step (0.05)")
    p.add_argument("--seed", type=int, default=31)
    p.add_argument("--against-seeds", type=int, default=0, metavar="N",
                   help="also count the targets where N seeds find more components")
    p.add_argument("--step-turn", type=float, default=continuation.STEP_TURN,
                   help=f"the default trace's STEP_TURN (default {continuation.STEP_TURN})")
    p.add_argument("--arms", default=",".join(ARMS), help="comma-separated subset of "
                   + ", ".join(ARMS))
    args = p.parse_args()
    print(f"fault-tolerance {ft.__version__}; {args.targets} pose targets per arm, "
          f"step 0.25 (STEP_TURN {args.step_turn:g}) against {args.fine:g}")
    limits = continuation._LIMITS
    for name in args.arms.split(","):
        mech = ft.load(ARMS[name])
        Q = configurations(mech, args.targets, args.seed)
        X = task_coordinates(mech, Q)
        # both engines' step control (the compiled one reads it from _LIMITS)
        turn = continuation.STEP_TURN
        continuation.STEP_TURN = args.step_turn
        continuation._LIMITS = limits[:6] + (args.step_turn,) + limits[7:]
        coarse = ft.self_motions(mech, X, unreachable="empty")
        continuation._LIMITS, continuation.STEP_TURN = limits, turn
        fine = ft.self_motions(mech, X, step=args.fine, unreachable="empty")
        missed = on_found(mech, Q, X, coarse)
        counts, crit, sing, runs, worst = against_fine(coarse, fine)
        total, bad = runs_outside(mech, coarse)
        print(f"{name}: {sum(len(s.components) for s in coarse)} components; the target's own "
              f"configuration on none of them: {missed}; against the fine trace: targets with "
              f"other component counts {counts}, components with other counts of critical "
              f"points {crit}, singular points {sing}, runs {runs}, largest summed range "
              f"difference {worst:.1e}; runs with a range outside the limits: {bad} of {total}; "
              f"stations {sum(len(c.points) for s in coarse for c in s.components)}, seeds "
              f"per target {np.mean([s.seeds for s in coarse]):.1f}", flush=True)
        if args.against_seeds:
            many = ft.self_motions(mech, X, seeds=args.against_seeds, unreachable="empty")
            short = sum(len(a.components) < len(b.components) for a, b in zip(coarse, many))
            print(f"  against {args.against_seeds} seeds ({sum(len(s.components) for s in many)} "
                  f"components): targets with fewer components {short}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
