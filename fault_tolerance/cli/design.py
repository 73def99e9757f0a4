"""``fault-tolerance design``: an optimally fault-tolerant robot, its DH and strut tables."""

from __future__ import annotations

import argparse
from math import comb
from typing import Any

from fault_tolerance.cli.common import count, info, number, print_document, warn
from fault_tolerance.cli.options import add_budget_arguments, budget
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.core.validate import short_int
from fault_tolerance.errors import DesignError
from fault_tolerance.io.files import FIGURE_SUFFIXES, OutputBatch

EPILOG = """examples:
  fault-tolerance design --n 7 --dh-out arm7.csv
  fault-tolerance design --n 8 --failures 2 --orthogonal --struts-out gsp8.csv
  fault-tolerance design --n 9 --failures 3 --seed 1 --json
  fault-tolerance design --n 8 --failures 2 --order 1,3,5,7,2,4,6,8 --dh-out arm8.csv
  fault-tolerance design --n 6 --task-dim 3 --failures 2 --plot n6.png
  fault-tolerance design --n 12 --failures 2 --time-limit 60 --json   # a limit for large n
  fault-tolerance design --null-space eq12.csv --struts-out fig4.csv   # realize eq. (12)
  fault-tolerance analyze arm7.csv      # check the written table
"""


class _JointsIsCount(argparse.Action):
    """``--joints`` is a list of joint names in the other commands; here it says so."""

    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: Any = None):
        from fault_tolerance.cli.common import UsageError

        raise UsageError(f"design takes the number of joints as --n (--n {values}); "
                         "--joints is a list of joint names in the other commands")


def register(sub: Any) -> None:
    """Add the ``design`` subcommand."""
    p = sub.add_parser(
        "design",
        help="design an optimally fault-tolerant robot (null space, Jacobian, DH, struts)",
        description="Design a robot with N joints that is optimally fault tolerant for up to K "
        "failures at q = 0: the optimal null space (lexicographic max-min of the worst-case "
        "rho), a Jacobian with that null space whose columns are lines (minimal condition "
        "number, optionally orthogonal), a standard DH serial arm and a Gough-Stewart strut "
        "table realizing it, verified by reloading the DH table with Pinocchio.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--n", type=count, metavar="N",
                   help="number of joints (required unless --null-space gives it)")
    p.add_argument("--null-space", metavar="FILE.csv",
                   help="realize this null space (a CSV of n rows and r columns, any basis, "
                   "e.g. eq. (12)) instead of designing one; N = n, M = n - r")
    p.add_argument("--joints", action=_JointsIsCount, help=argparse.SUPPRESS)
    p.add_argument("--task-dim", dest="m", type=count, default=None, metavar="M",
                   help="task dimension (default 6, spatial, or n - r of --null-space; others "
                   "give the null space only)")
    p.add_argument("--failures", dest="max_failures", type=count, default=1, metavar="K",
                   help="design for up to K failures, 1 <= K <= N - M (default 1)")
    p.add_argument("--orthogonal", action="store_true",
                   help="require J J^T diagonal (an orthogonal Gough-Stewart platform)")
    p.add_argument("--order", metavar="I1,...,IN",
                   help="DH joint order: the designed columns (1-based) in arm order")
    p.add_argument("--seed", type=count, default=0, help="random seed, >= 0 (default 0)")
    add_budget_arguments(
        p, starts=12, starts_help="random starts of the numerical null-space search "
        "(default 12)", time_help="stop the numerical null-space search after SEC seconds and "
        "finish with the best found so far")
    p.add_argument("--synthesis-starts", type=count, default=8,
                   help="random starts of the Jacobian synthesis (default 8)")
    p.add_argument("--method", choices=("auto", "closed-form", "numerical"), default="auto",
                   help="null space: closed form where known (auto), or always numerical")
    p.add_argument("--tip-length", type=number, default=0.0, metavar="L",
                   help="offset of the DH tip frame along the last axis, m (default 0)")
    p.add_argument("--dh-out", metavar="FILE.csv", help="write the standard DH table")
    p.add_argument("--struts-out", metavar="FILE.csv", help="write the strut table")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_progress_argument(p)
    p.add_argument("--plot", metavar="FILE.png", help="save the null-space rows and levels")
    p.set_defaults(func=run)


def read_null_space(path: str) -> Any:
    """The (n, r) matrix of a null-space CSV file ('#' comments, no header).

    Raises:
        DesignError: a missing file or a table that is not numeric (n, r) with n > r >= 1.
    """
    import numpy as np

    from fault_tolerance.errors import FaultToleranceError
    from fault_tolerance.robot.loaders.table import read_csv

    try:
        table = read_csv(path)
    except FaultToleranceError as e:
        raise DesignError(f"--null-space {path!r}: {e}") from e
    if table.header is not None:
        raise DesignError(f"--null-space {path!r}: expected numbers only (n rows, r columns), "
                          f"found a header {','.join(table.header)}")
    try:
        rows = [[float(c) for c in cells] for _, cells in table.rows]
        N = np.array(rows, dtype=float)
    except ValueError as e:
        raise DesignError(f"--null-space {path!r}: rows of different lengths or non-numbers "
                          f"({e})") from e
    if N.ndim != 2 or N.shape[0] <= N.shape[1] or not np.all(np.isfinite(N)):
        raise DesignError(f"--null-space {path!r}: need an (n, r) matrix with n > r >= 1 and "
                          f"finite values, got shape {N.shape}")
    return N


def run(args: argparse.Namespace) -> int:
    """Run ``design``."""
    from fault_tolerance.design import design_robot
    from fault_tolerance.design.pipeline import check_design
    from fault_tolerance.design.realize import parse_order

    given = _given_null_space(args)
    n, m, K = args.n, args.m, args.max_failures
    outputs = OutputBatch([("--dh-out", args.dh_out, (".csv",)),
                           ("--struts-out", args.struts_out, (".csv",)),
                           ("--plot", args.plot, FIGURE_SUFFIXES)])
    if m != 6 and (args.dh_out or args.struts_out):
        raise DesignError(
            f"--dh-out and --struts-out need a spatial design (--task-dim 6), got --task-dim "
            f"{short_int(m)}"
        )
    check_design(n, m, K)
    order = parse_order(args.order, n) if args.order else None
    work = budget(args, 12, DesignError)
    with progress_display("design", enabled=not args.no_progress) as progress:
        result = design_robot(
            n, m, K, orthogonal=args.orthogonal, order=order, seed=args.seed,
            starts=work.starts, synthesis_starts=args.synthesis_starts, method=args.method,
            tip_length=args.tip_length, progress=progress, time_limit=work.time_limit,
            null_space=given,
        )
        if not result.success:  # inside: a failed design prints no final progress line
            raise DesignError(f"design failed: {result.message}")
    if result.null_space.timed_out:
        info("design: time limit reached; the result is the best found so far")
    written = _write_outputs(args, result, outputs)
    if args.json:
        print_document(result.to_document(written))
    else:
        print_design(result)
    for warning in result.warnings:
        warn(warning)
    return 0


def _given_null_space(args: argparse.Namespace) -> Any:
    """The --null-space matrix (setting --n and --task-dim from its shape), or None.

    Without --null-space, --task-dim defaults to 6.

    Raises:
        DesignError: no --n and no --null-space, or an --n or a --task-dim that disagrees
            with the shape (n, r) of the --null-space matrix (M = n - r).
    """
    if args.null_space is None:
        if args.n is None:
            raise DesignError("give --n N (the number of joints) or --null-space FILE.csv")
        args.m = 6 if args.m is None else args.m
        return None
    given = read_null_space(args.null_space)
    n_given, r_given = given.shape
    if args.n is not None and args.n != n_given:
        raise DesignError(f"--n {args.n} does not match --null-space "
                          f"{args.null_space!r} ({n_given} rows); drop --n")
    if args.m is not None and args.m != n_given - r_given:
        raise DesignError(f"--task-dim {args.m} does not match --null-space "
                          f"{args.null_space!r} (n = {n_given} rows, r = {r_given} "
                          f"column{'s' if r_given > 1 else ''}: task dimension n - r = "
                          f"{n_given - r_given}); drop --task-dim")
    args.n = n_given
    args.m = n_given - r_given
    return given


def _write_outputs(args: argparse.Namespace, result: Any, outputs: OutputBatch) -> list:
    """--dh-out, --struts-out and --plot, staged; the names written."""
    from fault_tolerance.robot.loaders.struts import format_strut_table

    n, K = result.n, result.max_failures
    comments = [
        f"designed by fault-tolerance: n = {n}, max_failures = {K}, "
        f"orthogonal (J J^T diagonal) = {bool(result.orthogonal)} (required: "
        f"{args.orthogonal}), seed = {args.seed}",
        "worst rho per level: " + ", ".join(f"f={lv.f}: {lv.worst!r}" for lv in result.levels),
    ]
    if "--dh-out" in outputs:
        outputs.text("--dh-out", result.dh.to_csv(name=f"design-{n}r-k{K}", comments=comments))
    if "--struts-out" in outputs:
        outputs.text("--struts-out", format_strut_table(
            result.struts, name=f"design-gsp{n}-k{K}", comments=comments
        ))
    if "--plot" in outputs:
        from fault_tolerance.plots.design import design_figure

        outputs.figure("--plot", design_figure(result))
    return outputs.commit()  # renamed into place once stdout has taken the output (main)


def print_design(result: Any) -> None:
    """Human-readable summary: levels with bounds, Jacobian quality, theory, check."""
    from rich.table import Table

    from fault_tolerance.cli.common import console as make_console

    console = make_console()
    K = result.max_failures
    title = (f"design: n = {result.n}, m = {result.m}, r = {result.r}, up to "
             f"{K} failure{'s' if K > 1 else ''}")
    table = Table(title=title)
    for col in ("f", "worst rho", "joints", "bound (9)", "gap", "proven optimum", "rho^(1/m)",
                "sigma_min ratio", "lost"):
        table.add_column(col, justify="right" if col not in ("joints",) else "left")
    for lv in result.levels:
        tied = f" ({lv.worst_ties} sets tie)" if lv.worst_ties > 1 else ""
        table.add_row(
            str(lv.f), f"{lv.worst:.6f}", ",".join(lv.worst_joints) + tied, f"{lv.bound:.6f}",
            f"{lv.gap:.6f}", "-" if lv.optimum is None else f"{lv.optimum:.6f}",
            f"{100 * lv.mean_speed_ratio:.2f}%", f"{100 * lv.min_speed_ratio:.3g}%",
            f"{lv.zero_subsets} of {comb(result.n, lv.f)}" if lv.zero_subsets else "-",
        )
    console.print(table)
    if result.dh is not None:
        console.print("sigma_min ratio: of the designed Jacobian (its columns as lines, the strut "
                      "table's); the DH arm has the same rho but its own sigma_min ratio (its "
                      "Jacobian at the tip frame): analyze its table for it")
    console.print(f"null space: {result.null_space.message}")
    if result.synthesis is not None:
        console.print(
            f"jacobian: cond {result.condition_number:.6f}, "
            f"{'orthogonal' if result.orthogonal else 'not orthogonal'} (J J^T "
            f"{'diagonal' if result.orthogonal else 'not diagonal'}), line residual "
            f"{result.synthesis.line_residual:.1e}, "
            f"|J N| {result.synthesis.null_space_residual:.1e}"
        )
    if result.dh_check is not None:
        console.print(
            f"check: the DH table reloaded with Pinocchio gives the designed rho to "
            f"{result.dh_check:.1e} at q = 0"
        )
    for line in result.theory.summary():
        console.print(f"theory: {line}")
