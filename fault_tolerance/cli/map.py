"""``fault-tolerance map``: global fault tolerance over joint space and the workspace."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_length_scale_argument,
    add_source_arguments,
    count,
    load_from_args,
    number,
    print_document,
    require,
    robot_spec,
    warn,
)
from fault_tolerance.cli.failure_options import (
    add_failure_arguments,
    check_failure_args,
    failure_model_from_args,
    print_map_failures,
)
from fault_tolerance.cli.map_optimize import EXAMPLES as OPTIMIZE_EXAMPLES
from fault_tolerance.cli.map_optimize import (
    add_optimize_arguments,
    given_optimize_options,
    run_optimize,
)
from fault_tolerance.cli.options import (
    add_engine_arguments,
    add_floor_arguments,
    dexterity_floor,
    engine_options,
)
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.errors import InputError
from fault_tolerance.io.files import check_output_path, save_figure
from fault_tolerance.mapping.plan import FLOOR_FRACTION, PILOT_SAMPLES
from fault_tolerance.mapping.result import MIN_VOXEL_SAMPLES, QUANTILES

EPILOG = """examples:
  fault-tolerance map panda --samples 100000
  fault-tolerance map table2-7r --failures 2 --samples 200000 --json
  fault-tolerance map panda --samples 1000000 --workers 2 --out panda_map.parquet
  fault-tolerance map panda --samples 200000 --voxel 0.1 --plot map.png --html map.html
  fault-tolerance map planar4r --task planar --voxel 0.1
  fault-tolerance map panda --samples 100000000 --scheduler tcp://10.0.0.5:8786
  fault-tolerance map panda --samples 20000 --failure-mode both \\
      --failure-probability 0.01,0.01,0.01,0.1,0.01,0.01,0.01 --rho-min 0.2 --out m.parquet

per-point optimal map (the best configuration per cell, with a fixed orientation, a tool
axis or the position alone):
{OPTIMIZE}
A cluster past one machine: run 'dask scheduler' on one host and
'dask worker tcp://HOST:8786' on each worker host (each with fault-tolerance installed and
the robot files at the same absolute paths), then pass --scheduler tcp://HOST:8786.
"""


def register(sub: Any) -> None:
    """Add the ``map`` subcommand."""
    p = sub.add_parser(
        "map",
        help="fault tolerance over the whole joint space and workspace (Sobol sampling)",
        description="Sample the joint space (scrambled Sobol within the joint limits, +-pi "
        "for unlimited revolute joints) and report, for each f <= K, the distribution of the "
        "worst-case rho against bound (9), how often each joint is critical or the worst, "
        "sigma_min(J) and w(J), and a workspace voxel map of the best worst-case rho_1. "
        "Bitwise identical in process and on any Dask cluster.",
        epilog=EPILOG.replace("{OPTIMIZE}", OPTIMIZE_EXAMPLES),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_source_arguments(p)
    p.add_argument("--samples", type=count, default=100_000, metavar="N",
                   help="configurations to sample (default 100000)")
    p.add_argument("--failures", dest="max_failures", type=count, default=1, metavar="K",
                   help="statistics for f = 1..K failed joints (default 1)")
    p.add_argument("--seed", type=count, default=0, metavar="S", help="sampling seed (default 0)")
    p.add_argument("--voxel", type=number, default=0.05, metavar="SIZE",
                   help="voxel edge in metres (squares in x, y with --task planar; default 0.05)")
    add_length_scale_argument(p)
    p.add_argument("--threshold", type=number, default=0.5, metavar="FRACTION",
                   help="workspace summary: voxels whose best rho_1 >= FRACTION x bound (9) "
                   "(default 0.5)")
    add_floor_arguments(p, "dexterity floor on w(J) for the per-voxel best above the floor "
                        f"(default {FLOOR_FRACTION:g} x the median w(J) of the first "
                        f"{PILOT_SAMPLES} samples; 0 disables)")
    add_engine_arguments(p, chunk_size=True)
    # None: not given (--optimize refuses a given one); engine_options takes the default
    p.set_defaults(chunk_size=None)
    p.add_argument("--out", metavar="FILE",
                   help="write the voxel table and statistics: .parquet (pyarrow) or .npz")
    p.add_argument("--json", action="store_true",
                   help="print the statistics (not the voxels) as one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png",
                   help="CDFs per f vs bound (9), per-joint criticality, workspace views")
    p.add_argument("--html", metavar="FILE.html",
                   help="the voxels as coloured points beside the robot (standalone meshcat)")
    add_progress_argument(p)
    add_failure_arguments(p)
    add_optimize_arguments(p)
    p.set_defaults(func=run, parameter_aliases={"cell": "voxel"})


def _check_args(args: argparse.Namespace) -> None:
    checks = [
        (args.samples >= 1, f"--samples must be >= 1, got {args.samples}"),
        (args.max_failures >= 1, f"--failures must be >= 1, got {args.max_failures}"),
        (args.seed >= 0, f"--seed must be >= 0, got {args.seed}"),
        (args.voxel > 0, f"--voxel must be a positive size in metres, got {args.voxel}"),
        (0 <= args.threshold <= 1, f"--threshold must be in [0, 1], got {args.threshold}"),
        (args.chunk_size is None or args.chunk_size >= 1,
         f"--chunk-size must be >= 1, got {args.chunk_size}"),
    ]
    require(checks)


def _check_mode(args: argparse.Namespace) -> None:
    """Refuse the per-point map's options without --optimize (the sampled map ignores them)."""
    given = [] if args.optimize else given_optimize_options(args)
    if given:
        one = len(given) == 1
        raise InputError(f"{', '.join(given)} {'is an option' if one else 'are options'} of "
                         "the per-point optimal map (map --optimize): add --optimize, or drop "
                         f"{'it' if one else 'them'} for the sampled map")


def _joints_table(res: Any) -> Any:
    """Per joint (f = 1): how often it is the worst, how often critical (rho = 0)."""
    from rich.table import Table

    joints = Table(title="per joint (f = 1)", title_justify="left", show_edge=False)
    for col in ("joint", "worst", "critical (ρ = 0)"):
        joints.add_column(col, justify="left" if col == "joint" else "right")
    for k, name in enumerate(res.joint_names):
        if name in res.cannot_fail:
            joints.add_row(markup_safe(name), "cannot fail", "")
            continue
        joints.add_row(markup_safe(name), f"{100 * res.levels[0].worst_fraction[k]:.2f} %",
                       f"{100 * res.critical_fraction[k]:.3f} %")
    return joints


def _extent(dims: int) -> str:
    """What a workspace fraction is of: a planar map's area, a spatial map's volume."""
    return "area" if dims == 2 else "volume"


def print_summary(res: Any) -> None:
    """Rich tables: per f the distribution vs the bound; per joint; the workspace."""
    from rich.table import Table

    from fault_tolerance.cli.common import console as make_console

    console = make_console()
    console.print(f"[bold]{markup_safe(res.robot)}[/bold]: {res.n} joints, task {res.task} "
                  f"(m = {res.m}), {res.samples:,} configurations (Sobol, seed {res.seed}), "
                  f"singular {100 * res.singular_fraction:.3f} %")
    if res.timed_out:
        console.print(f"time limit: the first {res.samples:,} of the {res.requested:,} "
                      "configurations asked for (a partial map)")
    console.print(markup_safe(chain_line(res)))
    table = Table(title="worst-case ρ over the sampled joint space", title_justify="left",
                  show_edge=False)
    for col in ("f", "bound (9)", "worst", "q05", "median", "mean", "q95", "best",
                f"≥ {res.threshold:g}·bound", "most often worst"):
        table.add_column(col, justify="left" if col == "most often worst" else "right")
    for lvl in res.levels:
        if lvl.structurally_zero:
            table.add_row(*_zero_row(res, lvl))
            continue
        top = int(lvl.worst_fraction.argmax())
        q = dict(zip(QUANTILES, lvl.quantile_bounds.formatted()))
        table.add_row(str(lvl.f), f"{lvl.bound:.4f}", f"{lvl.worst:.4g}", q[0.05], q[0.5],
                      f"{lvl.mean:.4g}", q[0.95], f"{lvl.best:.4g}",
                      f"{100 * lvl.fraction_at_threshold:.2f} %",
                      f"{markup_safe(', '.join(res.names(lvl.subsets[top])))} "
                      f"({100 * lvl.worst_fraction[top]:.1f} %)")
    console.print(table)
    console.print("quantiles: certified (the exact quantile of the samples lies within the "
                  "digits shown; a histogram of 0.2 % bins, docs/map.md)")
    _print_structural(console, res)
    console.print(_joints_table(res))
    s, w, lvl = res.sigma_min, res.manipulability, res.levels[0]
    console.print(f"σ_min(J): min {s.min:.3g}, mean {s.mean:.3g}, max "
                  f"{s.max:.3g}; w(J): min {w.min:.3g}, mean {w.mean:.3g}, max {w.max:.3g}; "
                  f"corr(worst ρ₁, σ_min) = {correlation_text(lvl.corr_sigma_min, lvl, s)}, "
                  f"corr(worst ρ₁, w) = {correlation_text(lvl.corr_manipulability, lvl, w)}")
    ws = res.workspace
    kind = "squares" if ws.dims == 2 else "voxels"
    (lo, hi), (flo, fhi) = res.workspace_intervals()
    console.print(f"workspace: {ws.count.size:,} {kind} of {ws.size:g} m; best ρ₁ ≥ "
                  f"{res.threshold:g} × bound in "
                  f"{_percent_interval(res.workspace_fraction, lo, hi)} of the sampled "
                  f"{_extent(ws.dims)} "
                  f"({_percent_interval(res.workspace_fraction_floor, flo, fhi)} with "
                  f"w(J) ≥ floor {res.floor:.3g}: {res.floor_rule}); "
                  f"95 % bootstrap intervals over the {kind}; samples per {kind[:-1]}: median "
                  f"{int(np.median(ws.regular)) if ws.regular.size else 0}, "
                  f"{100 * ws.undersampled_fraction:.1f} % under {MIN_VOXEL_SAMPLES}")
    print_map_failures(console, res.failure_models)


def _percent_interval(value: float, lo: float, hi: float) -> str:
    """``value`` % [lo, hi] with the decimals that show the interval (fractions in [0, 1]).

    One decimal for a wide interval, up to four for a narrow one: an estimate of 0.155 %
    in [0.085, 0.225] printed to one decimal read 0.2 % [0.1, 0.2], on its own bound.
    """
    width = 100 * (hi - lo)
    places = 1 if not width > 0 else min(4, max(1, 1 - math.floor(math.log10(width))))
    return f"{100 * value:.{places}f} % [{100 * lo:.{places}f}, {100 * hi:.{places}f}]"


def _zero_row(res: Any, lvl: Any) -> list[str]:
    """The table row of a level with structural zero sets (every worst-case rho is 0)."""
    r = res.n - res.m
    if lvl.f > r:
        why = f"every ρ = 0 (f > r = {r})"
    else:
        zs = lvl.zero_sets
        why = (f"0 at every configuration: {len(zs.zero)} of {zs.total} sets structurally "
               "zero (below)")
    return [str(lvl.f), f"{lvl.bound:.4f}", "0", "", "", "", "", f"{lvl.best:.4g}", "", why]


def _print_structural(console: Any, res: Any) -> None:
    """The structural zero sets per level (f <= r) and the structurally critical joints."""
    st = res.structural
    if st is None:
        return
    for lvl in res.levels:
        if lvl.f <= st.r and lvl.zero_sets is not None and len(lvl.zero_sets.zero):
            console.print(markup_safe(st.describe(lvl.f)))
    crit = st.critical_joints()
    console.print("structurally critical joints (ρ = 0 alone at every configuration, tested at "
                  f"{st.samples} random configurations): "
                  f"{markup_safe(', '.join(crit)) if crit else 'none'}")


def chain_line(res: Any) -> str:
    """``tip frame X; analyzed joints (n): ...`` of a map, and the joints that cannot fail."""
    text = f"analyzed joints ({res.n}): {', '.join(res.joint_names)}"
    if res.tip:
        text = f"tip frame {res.tip}; {text}"
    if res.cannot_fail:
        text += (f"; cannot fail (--exclude-failures): {', '.join(res.cannot_fail)}, left out "
                 "of every failed set")
    return text


def correlation_text(value: float, level: Any, other: Any) -> str:
    """A correlation to 3 decimals, or why it is undefined (a constant series)."""
    if np.isfinite(value):
        return f"{value:.3f}"
    if not level.std > 0:
        return "undefined: ρ₁ constant"
    return "undefined: constant" if not other.std > 0 else "undefined"


def run(args: argparse.Namespace) -> int:
    """Run ``map``."""
    from fault_tolerance.mapping.run import run_map
    from fault_tolerance.mapping.settings import MapSettings

    _check_args(args)
    _check_mode(args)
    check_failure_args(args)
    engine = engine_options(args)
    floor = dexterity_floor(args)
    _check_outputs(args)
    if args.optimize:
        return run_optimize(args)
    mech = load_from_args(args, cached=True)
    failure = failure_model_from_args(mech, args, single=True)
    settings = MapSettings(args.samples, args.max_failures, args.seed, args.voxel,
                           args.threshold)
    with progress_display("map", enabled=not args.no_progress) as progress:
        res = run_map(robot_spec(args), settings, failure=failure, floor=floor, engine=engine,
                      progress=progress)
    _write_outputs(args, res)
    for message in res.warnings:
        warn(message)
    if args.json:
        print_document(res.to_document())
    else:
        print_summary(res)
    return 0


def _check_outputs(args: argparse.Namespace) -> None:
    """--out, --plot and --html: writable paths with the right suffixes, before any work."""
    from fault_tolerance.mapping.output import check_out_path
    from fault_tolerance.viewer.export import check_html_path

    if args.out:
        check_out_path(args.out)
    if args.plot:
        check_output_path(args.plot, (".png", ".pdf", ".svg"))
    if args.html:
        check_html_path(args.html)


def _write_outputs(args: argparse.Namespace, res: Any) -> None:
    """--out, --plot and --html of a finished map."""
    if args.out:
        res.write(args.out)
    if args.plot:
        from fault_tolerance.plots.map import map_figure

        save_figure(map_figure(res), args.plot)
    if args.html:
        from fault_tolerance.viewer.workspace import write_workspace_html

        write_workspace_html(res, robot_spec(args).load(geometry=False), args.html)
