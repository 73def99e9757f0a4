"""``fault-tolerance theory``: the fundamental limitations of Section IV for n joints, no search."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from fault_tolerance.cli.common import count, print_document
from fault_tolerance.core.validate import short_int
from fault_tolerance.errors import DesignError
from fault_tolerance.io.files import FIGURE_SUFFIXES, check_output_path, save_figure

EPILOG = """examples:
  fault-tolerance theory 8 --failures 2          # Theorem 2: no 8-DOF arm is equal for pairs
  fault-tolerance theory 6 --task-dim 3 --failures 2
  fault-tolerance theory 6 --task planar --failures 2
  fault-tolerance theory 16 --failures 2 --json
  fault-tolerance theory 10 --failures 4 --plot theory10.png
  fault-tolerance theory 4 --task planar-position --failures 2   # Theorem 5: (1/2) sin(pi/4)
"""


def register(sub: Any) -> None:
    """Add the ``theory`` subcommand."""
    from fault_tolerance.core.theory import TASK_DIMENSION

    p = sub.add_parser(
        "theory",
        help="what the paper's theorems allow for N joints: bounds, equal fault tolerance, counts",
        description="For N joints and a task of dimension M, for each number of failures f <= K: "
        "the bound (9) on the worst-case rho, whether equal fault tolerance (every rho at the "
        "bound) is possible, impossible (naming the theorem, the integrality or parity argument) "
        "or open, the proven optimum where known, the speed ratio rho^(1/M) (the paper's "
        "speed retained, Section VI: a geometric mean over the task directions), and the "
        "free-parameter counts of Section II-B (the paper's 24 - 2r and "
        "the effective 17 - 2r after the 7-dimensional gauge, for M = 6). No search is run.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("joints", type=count, metavar="N", help="number of joints")
    p.add_argument("--task-dim", type=count, default=None, metavar="M",
                   help="task dimension (default 6, or the dimension of --task)")
    p.add_argument("--task", choices=tuple(TASK_DIMENSION), default=None,
                   help="kind of Jacobian columns: spatial lines (6), planar revolute (3), "
                   "orientation (3), position (3), planar-position (2)")
    p.add_argument("--failures", dest="max_failures", type=count, default=None, metavar="K",
                   help="report f = 1..K (default min(N - M, 3))")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png",
                   help="save the bound, the proven optima and the speed per level")
    p.set_defaults(func=run)


def theory_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~fault_tolerance.core.theory.TheoryReport` of the parsed arguments."""
    from fault_tolerance.core.theory import TASK_DIMENSION, theory

    m = args.task_dim
    if args.task is not None:
        dim = TASK_DIMENSION[args.task]
        if m is not None and m != dim:
            raise DesignError(f"--task {args.task} has dimension {dim}; drop --task-dim {m} "
                              f"or use --task-dim {dim}")
        m = dim
    m = 6 if m is None else m
    if m < 1:
        raise DesignError(f"--task-dim must be >= 1, got {m}")
    n = args.joints
    if n <= m:
        raise DesignError(f"N = {short_int(n)} joints are not redundant for a task of "
                          f"dimension {short_int(m)}; give N >= {short_int(m + 1)}")
    if args.max_failures is not None and args.max_failures < 1:
        raise DesignError(f"--failures must be >= 1, got {args.max_failures}")
    return theory(n, m, args.max_failures, task=args.task)


def run(args: argparse.Namespace) -> int:
    """Run ``theory``."""
    if args.plot:
        check_output_path(args.plot, FIGURE_SUFFIXES)
    report = theory_from_args(args)
    if args.json:
        print_document(report.to_document())
    else:
        print_theory(report)
    if args.plot:
        from fault_tolerance.plots.theory import theory_figure

        save_figure(theory_figure(report), args.plot)
    return 0


def print_theory(report: Any) -> None:
    """Human-readable lines: one block per level, then the counts and the warnings."""
    print(f"theory: n = {report.n}, m = {report.m} ({report.task}), r = {report.r}")
    for lvl in report.levels:
        opt = "unknown" if lvl.optimum is None else f"{lvl.optimum:.6f}"
        print(
            f"f = {lvl.f}: bound (9) {lvl.bound:.6f}, equal fault tolerance {lvl.verdict}, "
            f"proven optimum {opt}, speed ratio rho^(1/m) at the bound "
            f"{100 * lvl.speed_bound:.2f} %"
            + ("" if lvl.speed_optimum is None or lvl.optimum == lvl.bound
               else f" (at the optimum {100 * lvl.speed_optimum:.2f} %)")
        )
        print(f"       why: {lvl.reason}")
    spatial = report.task == "spatial"
    print(
        f"free parameters: {report.free_parameters} ("
        + ("the paper's count, Section II-B: 24 - 2r" if spatial else
           "Section II-B's count generalized: m (m - c) - c r, c conditions per column")
        + f"); {report.free_parameters_effective} effective after the {report.gauge}-dimensional "
        "gauge" + (" of rigid motions and the length unit (17 - 2r)" if spatial else "")
        + f"; orthogonal: {report.free_parameters_orthogonal_independent} independent"
        + (f" (the paper's count 9 - 2r = {report.free_parameters_orthogonal})" if spatial
           else "")
    )
    if report.integrality is not None:
        c = report.integrality
        print(
            f"eqs. (20)-(22): q^2 = {c.q_squared}"
            + (f", q = {c.q} (eq. (22)'s sign)" if c.integer else ", q an integer: False")
            + ", "
            f"n1 = (q + n)/2 an integer: {c.parity}"
        )
    for w in report.warnings:
        print(f"warning: {w}", file=sys.stderr)
