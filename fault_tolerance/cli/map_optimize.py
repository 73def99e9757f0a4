"""``fault-tolerance map --optimize``: the per-point optimal map (its options and output)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_vector_option,
    check_orientation_degrees,
    count,
    load_from_args,
    number,
    parse_vector,
    print_document,
    robot_spec,
)
from fault_tolerance.cli.failure_options import excluded_from_args
from fault_tolerance.cli.options import dexterity_floor, engine_options
from fault_tolerance.cli.progress import progress_display
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.errors import InputError
from fault_tolerance.io.files import save_figure

__all__ = ["add_optimize_arguments", "given_optimize_options", "run_optimize"]

EXAMPLES = """  fault-tolerance map panda --optimize --orientation 3.1416,0,0 --voxel 0.1
  fault-tolerance map panda --optimize --orientation 3.1416,0,0 --z 0.4 --refine 3
  fault-tolerance map panda --optimize --orientation 3.1416,0,0 --voxel 0.1 --refine 2 --adapt 1
  fault-tolerance map panda --optimize --tool-axis 0,0,-1 --rolls 8 --z 0.3 --voxel 0.1
  fault-tolerance map panda --optimize --voxel 0.1 --workers 2 --out cells.parquet
"""


def add_optimize_arguments(p: argparse.ArgumentParser) -> None:
    """Add --optimize and the options of the per-point optimal map."""
    g = p.add_argument_group("per-point optimal map (--optimize)")
    g.add_argument("--optimize", action="store_true",
                   help="per cell of the workspace grid (--voxel), the best worst-case ρ₁ "
                   "over the cell's self-motion with the dexterity floor, and the "
                   "configuration achieving it (in --out)")
    add_vector_option(g, "--orientation", metavar="R,P,Y",
                      help="fixed tool orientation (roll,pitch,yaw in rad, deg with --degrees; "
                      "one angle for a planar arm); default: free (the position task)")
    g.add_argument("--degrees", action="store_true",
                   help="--orientation in degrees (the output stays in radians)")
    add_vector_option(g, "--tool-axis", metavar="X,Y,Z",
                      help="the tip frame's z axis along this direction, roll free (sampled)")
    g.add_argument("--rolls", type=count, default=None, metavar="K",
                   help="roll angles sampled about --tool-axis (default 8)")
    add_vector_option(g, "--z", type=number, metavar="H",
                      help="only the cells of the plane z = H (a working height, metres)")
    g.add_argument("--slice", metavar="AXIS=VALUE",
                   help="only the cells of one plane, e.g. x=0.4 (the same as --z for z)")
    g.add_argument("--refine", type=count, default=None, metavar="N",
                   help="grids at --voxel x 2^(N-1), ..., --voxel: the region fraction's "
                   "convergence (default 1)")
    g.add_argument("--adapt", type=count, default=None, metavar="N",
                   help="then N adaptive levels: only the cells on the region's boundary are "
                   "split into cells of half the edge, down to --voxel / 2^N (0-3; default 0)")
    g.add_argument("--adapt-workspace", action="store_true",
                   help="the adaptive levels split the workspace's boundary cells too (the "
                   "reachable volume: often most of the boundary cells)")
    g.add_argument("--seeds", type=count, default=None, metavar="S",
                   help="inverse-kinematics seeds per cell (default 32)")


def _slice(args: argparse.Namespace) -> tuple[str, float] | None:
    """(axis, value) of --z / --slice, or None."""
    if args.z is not None and args.slice is not None:
        raise InputError("give --z or --slice, not both")
    if args.z is not None:
        return ("z", float(args.z))
    if args.slice is None:
        return None
    axis, sep, value = args.slice.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not sep or axis.strip() not in ("x", "y", "z") or not np.isfinite(number):
        raise InputError(f"--slice takes AXIS=VALUE with AXIS x, y or z, got {args.slice!r}")
    return (axis.strip(), number)


#: The options of ``--optimize`` and their values when not given (None: no value).
OPTIMIZE_DEFAULTS: dict[str, Any] = {"orientation": None, "tool_axis": None, "rolls": 8,
                                     "z": None, "slice": None, "refine": 1, "adapt": 0,
                                     "adapt_workspace": False, "seeds": 32, "degrees": False}


def given_optimize_options(args: argparse.Namespace) -> list[str]:
    """The --optimize options given on the command line (their defaults are None/False)."""
    return ["--" + name.replace("_", "-") for name in OPTIMIZE_DEFAULTS
            if getattr(args, name, None) is not None
            and getattr(args, name, None) is not False]  # 0 (--z 0) is given


def _defaults(args: argparse.Namespace) -> None:
    """Fill in the --optimize options not given with their defaults."""
    for name, value in OPTIMIZE_DEFAULTS.items():
        if getattr(args, name, None) is None:
            setattr(args, name, value)


def check_optimize_args(args: argparse.Namespace) -> None:
    """Refuse the plain map's options that a per-point map does not take (and bad values).

    The --optimize options not given take their defaults here.
    """
    rolls_given = args.rolls is not None
    _defaults(args)
    if args.max_failures != 1:
        raise InputError("--optimize maps one failure (f = 1); drop --failures")
    if getattr(args, "failure_probability", None) is not None or \
            str(getattr(args, "failure_mode", "locked")) not in ("locked", "FailureMode.LOCKED"):
        raise InputError("--optimize maps locked-joint failures; drop --failure-mode and "
                         "--failure-probability")
    if args.html:
        raise InputError("--html draws the sampled map; drop it with --optimize")
    check_orientation_degrees(args)
    if getattr(args, "chunk_size", None) is not None:
        raise InputError("--chunk-size sizes the sampled map's tasks (map without "
                         "--optimize); drop it with --optimize")
    for flag, value in (("--rolls", args.rolls), ("--refine", args.refine),
                        ("--seeds", args.seeds)):
        if value < 1:
            raise InputError(f"{flag} must be >= 1, got {value}")
    if rolls_given and args.tool_axis is None:
        raise InputError("--rolls samples the roll about --tool-axis; give --tool-axis X,Y,Z "
                         "or drop --rolls")


def settings_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~fault_tolerance.mapping.optimal.OptimalSettings` of the command line."""
    from fault_tolerance.mapping.optimal.settings import OptimalSettings

    orientation = None if args.orientation is None else tuple(
        float(v) for v in parse_vector(args.orientation, "--orientation"))
    if orientation is not None and args.degrees:
        orientation = tuple(float(np.deg2rad(v)) for v in orientation)
    axis = None if args.tool_axis is None else tuple(
        float(v) for v in parse_vector(args.tool_axis, "--tool-axis"))
    return OptimalSettings(cell=args.voxel, orientation=orientation, tool_axis=axis,
                           rolls=args.rolls, slice=_slice(args), threshold=args.threshold,
                           refine=args.refine, adapt=args.adapt,
                           adapt_workspace=args.adapt_workspace, samples=args.samples,
                           seeds=args.seeds, seed=args.seed)


def print_optimal(res: Any) -> None:
    """The per-point map in words and one table of the grids."""
    from rich.table import Table

    from fault_tolerance.cli.common import console as make_console
    from fault_tolerance.mapping.optimal.result import summary_line

    out = make_console()
    what = ("orientation " + ",".join(f"{v:g}" for v in res.orientation)
            if res.orientation is not None else
            f"tool axis {','.join(f'{v:.3g}' for v in res.tool_axis)} ({res.rolls} rolls)"
            if res.tool_axis is not None else "position only")
    out.print(f"[bold]{markup_safe(res.robot)}[/bold]: per-point optimal map, task {res.task} "
              f"(r = {res.n - res.m}), {what}"
              + (f", slice {res.slice[0]} = {res.slice[1]:g} m" if res.slice else "")
              + f"; method {res.method}; floor w(J) ≥ {res.floor:.3g} ({res.floor_rule})")
    if res.cannot_fail:
        out.print(f"cannot fail (--exclude-failures): {markup_safe(', '.join(res.cannot_fail))}"
                  "; every worst case is over the failures of the other joints")
    if res.timed_out:
        g = res.grid
        out.print(f"time limit: a partial map (timed_out): the last grid measured "
                  f"{g.cells:,} of its {g.requested:,} cells (the first in cell order), and "
                  "the grids and levels after it were not started")
    table = Table(title="grids", title_justify="left", show_edge=False)
    for col in ("cell (m)", "cells", "reachable", "fraction ≥ level", "± error", "median ρ₁",
                "best ρ₁", "seconds"):
        table.add_column(col, justify="right")
    for g in res.sequence:
        d = g.to_dict()
        adaptive = bool(d.get("adaptive"))
        # an adaptive level is a composite: its leaves (the split cells' halves and the
        # cells inherited from the level above) and, of them, the reachable; its median
        # and best are over the cells it evaluated (none when nothing was split)
        none = "- (none split)" if adaptive and not d["split"] else "-"
        table.add_row(f"{g.size:g}" + (" (adaptive)" if adaptive else ""),
                      f"{d['leaves']:,} ({d['split']:,} split)" if adaptive else str(g.cells),
                      str(d["reachable"]),
                      f"{100 * g.fraction:.3g} %" if np.isfinite(g.fraction) else "-",
                      f"{100 * g.error:.2g} %" if np.isfinite(g.error) else "-",
                      none if d["median"] is None else f"{d['median']:.4f}",
                      none if d["best"] is None else f"{d['best']:.4f}", f"{g.seconds:.1f}")
    out.print(table)
    out.print(summary_line(res))
    if res.converged is not None:
        a, b = res.sequence[-2:]
        agree = ("they are equal" if a.fraction == b.fraction else
                 f"they share {res.digits} significant digit(s)")
        out.print(("converged: the last two grids agree within the finer grid's error; "
                   if res.converged else "not converged: the last two grids differ by more "
                   "than the finer grid's error (refine further: --refine, --adapt, smaller "
                   "--voxel); ") + agree)


def run_optimize(args: argparse.Namespace) -> int:
    """Run ``map --optimize`` (the outputs were checked by the caller)."""
    from fault_tolerance.mapping.optimal.run import run_optimal_map

    check_optimize_args(args)
    settings = settings_from_args(args)
    mech = load_from_args(args, cached=True)  # its warnings (a mixed revolute/prismatic chain)
    engine, floor = engine_options(args), dexterity_floor(args)
    with progress_display("map --optimize", enabled=not args.no_progress) as progress:
        res = run_optimal_map(robot_spec(args), settings, floor=floor, engine=engine,
                              progress=progress,
                              exclude_failures=excluded_from_args(args, mech.joint_names))
    if args.out:
        res.write(args.out)
    if args.plot:
        from fault_tolerance.plots.optimal import optimal_figure

        save_figure(optimal_figure(res), args.plot)
    if args.json:
        print_document(res.to_document())
    else:
        print_optimal(res)
    return 0
