"""``fault-tolerance search``: find optimally fault-tolerant configurations."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ..configsearch import DEFAULT_STARTS, LEVEL_TOL, SearchResult, search
from ..errors import InputError
from ..outputs import check_output_path, save_figure, to_json
from .common import add_source_arguments, add_vector_option, info, load_from_args, parse_vector

EPILOG = f"""examples:
  fault-tolerance search table2-7r --no-nominal --seed 1
  fault-tolerance search table4-8r --failures 2 --json
  fault-tolerance search panda --starts 400 --time-limit 30 --plot panda_search.png
  fault-tolerance search panda --pose "0.4 0.1 0.5 3.1416 0 0"
  fault-tolerance search panda --pose "0.4 0.1 0.5 3.1416 0 0" --html found.html

The objective is lexicographic (Section V of the paper): maximize the worst-case rho for
single failures, then, keeping it within --tolerance (default {LEVEL_TOL:g}) of its best
value, the worst case for pairs, and so on up to --failures K. Each of --starts (default
{DEFAULT_STARTS}) starts (the nominal configuration, then quasi-random ones within the
joint limits) is refined by SLSQP with analytic gradients; multi-level searches first
screen the joint space with differential evolution (--explore generations).
--pose holds the tip at x y z (m) roll pitch yaw (rad) in the base frame while searching.
"""


def register(sub: Any) -> None:
    """Add the ``search`` subcommand."""
    p = sub.add_parser(
        "search",
        help="find the configuration that best survives joint failures",
        description="Search the joint space (or the self-motion manifold of a tip pose) for "
        "a configuration that is optimally fault tolerant for up to K failures, "
        "lexicographically (Roberts, Yu & Maciejewski 2008, Section V).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_source_arguments(p)
    p.add_argument("--failures", type=int, metavar="K",
                   help="optimize f = 1..K failures lexicographically (default min(r, 3))")
    p.add_argument("--starts", type=int, default=DEFAULT_STARTS, metavar="N",
                   help=f"number of starts, the nominal one included (default {DEFAULT_STARTS})")
    p.add_argument("--seed", type=int, default=0, help="seed of the start points (default 0)")
    p.add_argument("--time-limit", type=float, metavar="SEC",
                   help="stop after SEC seconds with the best found so far")
    add_vector_option(p, "--pose", metavar='"X Y Z ROLL PITCH YAW"',
                      help="hold the tip at this pose (m, rad, base frame) while searching; "
                      "3 numbers (x y z) with --task position")
    p.add_argument("--no-limits", action="store_true",
                   help="ignore joint limits (every revolute joint becomes periodic)")
    p.add_argument("--no-nominal", action="store_true",
                   help="do not start from the nominal configuration (random starts only)")
    p.add_argument("--tolerance", type=float, default=LEVEL_TOL,
                   help=f"lexicographic tolerance on rho of the lower levels (default "
                   f"{LEVEL_TOL:g})")
    p.add_argument("--explore", type=int, metavar="GEN",
                   help="differential-evolution generations before the local starts "
                   "(default 300 for multi-level searches, else 0; 0 disables)")
    p.add_argument("--degrees", action="store_true", help="print the configuration in degrees")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png",
                   help="save a figure: rho before (nominal) and after, convergence")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--view", action="store_true",
                   help="show the found configuration in the browser (meshcat)")
    p.add_argument("--html", metavar="FILE.html",
                   help="write the found configuration as a standalone viewer page")
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> np.ndarray | None:
    if args.failures is not None and args.failures < 1:
        raise InputError(f"--failures must be >= 1, got {args.failures}")
    if args.starts < 1:
        raise InputError(f"--starts must be >= 1, got {args.starts}")
    if args.time_limit is not None and not args.time_limit > 0:
        raise InputError(f"--time-limit must be a positive number of seconds, got "
                         f"{args.time_limit:g}")
    if not args.tolerance > 0:
        raise InputError(f"--tolerance must be positive, got {args.tolerance:g}")
    if args.explore is not None and args.explore < 0:
        raise InputError(f"--explore must be >= 0 generations, got {args.explore}")
    if args.plot:
        check_output_path(args.plot, (".png", ".pdf", ".svg"))
    if args.html:
        check_output_path(args.html, (".html",))
    if args.pose is None:
        return None
    return parse_vector(args.pose, "--pose")


def result_dict(mech: Any, result: SearchResult) -> dict:
    """The ``--json`` object."""
    out = {"robot": mech.name, "source": mech.source, "task": mech.task, "tip": mech.tip_frame}
    out.update(result.to_dict())
    return out


def print_result(mech: Any, result: SearchResult, degrees: bool = False) -> None:
    """Human output: configuration table, worst case per f with the bound, verdict."""
    from rich.console import Console
    from rich.table import Table

    console = Console(file=sys.stdout, highlight=False, soft_wrap=True)
    console.print(f"[bold]{mech.describe()}[/bold]")
    console.print(mech.describe_chain(), markup=False)
    stop = " (time limit reached)" if result.timed_out else ""
    console.print(
        f"{result.starts} of {result.requested_starts} starts{stop}, "
        f"{result.evaluations} evaluations, {result.seconds:.2f} s, seed {result.seed}"
    )
    unit = "deg" if degrees else "rad / m"
    table = Table(title="configuration", title_justify="left", show_edge=False)
    table.add_column("joint")
    table.add_column(f"q ({unit})", justify="right")
    table.add_column("lower", justify="right")
    table.add_column("upper", justify="right")
    table.add_column("")
    rot = [t in ("revolute", "continuous") for t in mech.joint_types]
    for i, name in enumerate(result.joint_names):
        conv = np.rad2deg if (degrees and rot[i]) else (lambda v: v)
        lo = f"{conv(mech.lower[i]):.4f}" if np.isfinite(mech.lower[i]) else "-"
        hi = f"{conv(mech.upper[i]):.4f}" if np.isfinite(mech.upper[i]) else "-"
        mark = "at limit" if name in result.at_limits else ""
        table.add_row(name, f"{conv(result.q[i]):.6f}", lo, hi, mark)
    console.print(table)
    levels = Table(title="worst case per number of failures", title_justify="left",
                   show_edge=False)
    for col in ("f", "worst ρ", "failed joints", "bound (9)", "gap", ""):
        levels.add_column(col, justify="right" if col in ("f", "worst ρ", "bound (9)", "gap")
                          else "left")
    for lvl in result.levels:
        note = "optimized" if lvl.optimized else ("f > r: ρ = 0" if lvl.f > mech.r else "")
        levels.add_row(str(lvl.f), f"{lvl.worst:.5f}", ", ".join(lvl.worst_joints),
                       f"{lvl.bound:.5f}", f"{lvl.gap:.5f}", note)
    console.print(levels)
    console.print(result.null_space.describe())
    if result.pose_errors is not None:
        dp, dr = result.pose_errors
        console.print(f"pose held: position error {dp:.2e} m, orientation error {dr:.2e} rad")
    label = "verdict" if result.fault_tolerant else "[red]not fault tolerant[/red]"
    console.print(f"[bold]{label}:[/bold] {result.message}")


def run(args: argparse.Namespace) -> int:
    """Run ``search``."""
    pose = _check_args(args)
    mech = load_from_args(args, geometry=bool(args.html or args.view))
    result = search(
        mech,
        failures=args.failures,
        starts=args.starts,
        seed=args.seed,
        time_limit=args.time_limit,
        pose=pose,
        use_limits=not args.no_limits,
        include_nominal=not args.no_nominal,
        tolerance=args.tolerance,
        explore=args.explore,
        progress=not args.quiet,
    )
    if args.plot:
        from ..plots.search import search_figure

        save_figure(search_figure(mech, result), args.plot)
        info(f"wrote {args.plot}")
    if args.json:
        print(to_json(result_dict(mech, result)))
    else:
        print_result(mech, result, degrees=args.degrees)
    if args.html or args.view:
        _show(mech, result, html=args.html, open_browser=args.view)
    return 0


def _show(mech: Any, result: SearchResult, html: str | None, open_browser: bool) -> None:
    """Show or export the found configuration with the viewer (imported lazily)."""
    try:
        from ..viewer import view
    except ImportError as e:  # pragma: no cover - the viewer ships with the package
        raise InputError("the viewer is not available in this installation") from e
    failed = result.levels[0].worst_joints if result.levels else ()
    if html:
        view(mech, q=result.q, failed=failed, html=html, open_browser=False)
        info(f"wrote {html}")
    if open_browser:
        view(mech, q=result.q, failed=failed, open_browser=True)
