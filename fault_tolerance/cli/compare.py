"""``fault-tolerance compare``: robots side by side on the same measures, one table."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_vector_option,
    check_orientation_degrees,
    count,
    number,
    parse_vector,
    print_document,
)
from fault_tolerance.cli.options import add_engine_arguments, engine_options
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.errors import InputError
from fault_tolerance.io.files import check_output_path, save_figure

EPILOG = """examples:
  fault-tolerance compare panda xarm7 pr2-left-arm
  fault-tolerance compare panda xarm7 pr2-left-arm --plot cdf.png --json
  fault-tolerance compare panda xarm7 --samples 100000 --cell 0.1 --workers 2
  fault-tolerance compare panda xarm7 --orientation 0,1.5708,0 --out cells.parquet

Arm spellings: pr2-left-arm, pr2-right-arm (the PR2's arm from the shoulder pan to the wrist
roll, 7 joints, tip l_/r_gripper_tool_frame; the torso lift is held at its nominal value).
"""


def register(sub: Any) -> None:
    """Add the ``compare`` subcommand."""
    p = sub.add_parser(
        "compare", help="robots side by side: CDFs, per-point maps, weak joints (one table)",
        description="For each robot: the CDF of the worst-case ρ₁ over its sampled joint "
        "space (certified quantiles), the best post-failure manipulability ρ₁ w(J), the "
        "joint most often the worst, the structurally critical joints, and a per-point "
        "optimal map with the same tool orientation in each base frame and the same cells: "
        "the volume where the best configuration keeps ρ₁ ≥ --level.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("robots", nargs="+", metavar="ROBOT",
                   help="robot names, files or arm spellings (two or more)")
    p.add_argument("--samples", type=count, default=20_000, metavar="N",
                   help="joint-space samples per robot (default 20000)")
    p.add_argument("--cell", type=number, default=0.2, metavar="SIZE",
                   help="per-point map cell edge in metres (default 0.2)")
    add_vector_option(p, "--orientation", default=None, metavar="R,P,Y",
                      help="tool orientation of the per-point maps (rad, deg with --degrees; "
                      "default pointing down)")
    p.add_argument("--degrees", action="store_true",
                   help="--orientation in degrees (the output stays in radians)")
    p.add_argument("--level", type=number, default=0.1, metavar="RHO",
                   help="the worst-case ρ₁ counted by the fractions and volumes, the same for "
                   "every robot (default 0.1)")
    p.add_argument("--seed", type=count, default=0, metavar="S", help="sampling seed (default 0)")
    add_engine_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png", help="the CDFs overlaid and the volumes")
    p.add_argument("--out", metavar="FILE",
                   help="the per-point cells of every robot: .parquet or .npz")
    add_progress_argument(p)
    p.set_defaults(func=run)


def print_comparison(cmp: Any) -> None:
    """The table and the verdict."""
    from rich.table import Table

    from fault_tolerance.cli.common import console

    out = console()
    table = Table(title=f"worst single failure, {cmp.samples:,} samples each; per-point maps "
                  f"at {cmp.cell:g} m cells", title_justify="left", show_edge=False)
    for col in ("robot", "n", "bound", "mean ρ₁", "q05", "median", f"ρ₁ ≥ {cmp.level:g}",
                "best ρ₁·w", "cell median", "region", "volume m³", "weak joint", "structural"):
        table.add_column(col, justify="left" if col in ("robot", "weak joint", "structural")
                         else "right")
    for r in cmp.robots:
        name = markup_safe(r.name) + (" (partial)" if r.timed_out else "")
        table.add_row(name, str(r.n), f"{r.bound:.3f}", f"{r.mean:.4f}",
                      f"{r.q05:.3g}", f"{r.median:.3g}", f"{100 * r.joint_fraction:.1f} %",
                      f"{r.best_post_failure:.3g}", f"{r.region_median:.3f}",
                      f"{100 * r.region_fraction:.0f} ± {100 * r.region_error:.0f} %",
                      f"{r.region_volume:.3f} ± {r.region_volume_error:.3f}",
                      f"{markup_safe(r.weak_joint)} ({100 * r.weak_share:.0f} %)",
                      markup_safe(", ".join(r.structural)) or "none")
    out.print(table)
    out.print("columns 4-8: the sampled joint space (median, q05: certified quantiles); cell "
              "median: the best ρ₁ per reachable cell (tool orientation "
              f"{', '.join(f'{v:.3g}' for v in cmp.orientation)}), its median; region: the "
              f"fraction of reachable cells whose best configuration keeps ρ₁ ≥ {cmp.level:g}, "
              "± the stated error; volume: those cells, ± the same error")
    if cmp.timed_out:
        left = [n for n in cmp.requested if n not in {r.name for r in cmp.robots}]
        out.print("time limit (timed_out): the rows marked partial are the finished part of "
                  "their maps" + (f"; not started: {markup_safe(', '.join(left))}" if left
                                  else ""))
    out.print(f"[bold]verdict:[/bold] {markup_safe(cmp.verdict())}")


def _cells_table(cmp: Any) -> dict[str, np.ndarray]:
    """One table of every robot's cells (robot, x, y, z, best_rho1, sigma_min, q_0..)."""
    parts = []
    for name, t in cmp.cells.items():
        size = len(t["x"])
        base = {"robot": np.array([name] * size), **{k: t[k] for k in ("x", "y", "z",
                "reachable", "best_rho1", "sigma_min", "manipulability")}}
        joints = [k for k in t if k.startswith("q_")]
        base.update({f"q_{j}": t[k] for j, k in enumerate(joints)})
        parts.append((size, base))
    width = max(sum(k.startswith("q_") for k in b) for _, b in parts)
    keys = [k for k in parts[0][1] if not k.startswith("q_")] + [f"q_{j}" for j in range(width)]
    # a robot with fewer joints has NaN in the columns of the joints it lacks
    return {k: np.concatenate([b[k] if k in b else np.full(size, np.nan) for size, b in parts])
            for k in keys}


def run(args: argparse.Namespace) -> int:
    """Run ``compare``."""
    from fault_tolerance.comparison.run import compare

    if args.plot:
        check_output_path(args.plot, (".png", ".pdf", ".svg"))
    if args.out:
        from fault_tolerance.mapping.output import check_out_path

        check_out_path(args.out)
    if len(args.robots) < 2:
        raise InputError(f"compare needs two or more robots, got {len(args.robots)}")
    check_orientation_degrees(args)
    engine = engine_options(args)
    with progress_display("compare", enabled=not args.no_progress) as progress:
        cmp = compare(args.robots, samples=args.samples, cell=args.cell,
                      orientation=_orientation(args),
                      level=args.level, seed=args.seed, workers=engine.workers,
                      scheduler=engine.scheduler, time_limit=engine.time_limit,
                      max_work=engine.max_work, progress=progress)
    if args.plot:
        from fault_tolerance.plots.compare import compare_figure

        save_figure(compare_figure(cmp), args.plot)
    if args.out:
        from fault_tolerance.io.documents import to_json
        from fault_tolerance.io.tables import table_format, write_table
        from fault_tolerance.mapping.output import METADATA_KEYS

        write_table(args.out, _cells_table(cmp),
                    {METADATA_KEYS[table_format(args.out)]: to_json(cmp.to_document())})
    if args.json:
        print_document(cmp.to_document())
    else:
        print_comparison(cmp)
    return 0


def _orientation(args: argparse.Namespace) -> Any:
    """--orientation in radians (given in degrees with --degrees; default pointing down).

    The default is the library's, in radians, whatever --degrees says (stop 37's review:
    a default given as text was converted too, to a roll of 3.14 degrees).
    """
    from fault_tolerance.comparison.run import DOWN

    if args.orientation is None:
        return np.array(DOWN)
    rpy = parse_vector(args.orientation, "--orientation")
    return np.deg2rad(rpy) if args.degrees else rpy
