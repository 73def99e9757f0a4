"""``fault-tolerance smm``: the self-motion manifold of task targets (every configuration)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    UsageError,
    add_length_scale_argument,
    add_source_arguments,
    add_vector_option,
    check_output_args,
    count,
    load_from_args,
    number,
    parse_vector,
    print_document,
    require,
)
from fault_tolerance.cli.progress import add_progress_argument

EPILOG = """examples:
  fault-tolerance smm panda --target 0.4,0.1,0.5,3.1416,0,0
  fault-tolerance smm panda --target 0.4,0.1,0.5,180,0,0 --degrees --failures 2
  fault-tolerance smm panda --target 0.4,0.1,0.5,3.1416,0,0 --refine
  fault-tolerance smm panda --target 0.4,0.1,0.5,1,0,0,0 --json
  fault-tolerance smm panda --target 1,0,0,0.4,0,-1,0,0.1,0,0,-1,0.5,0,0,0,1
  fault-tolerance smm panda --task position --target 0.4,0.1,0.5 --limits none
  fault-tolerance smm planar4r --task planar --target 1.2,0.8,0.5 --plot smm.png
  fault-tolerance smm table2-7r --targets targets.csv --out stations.parquet
  fault-tolerance smm panda --target 0.4,0.1,0.5,3.1416,0,0 --limits limits.csv \\
      --plot smm.png --html smm.html

--target forms (the number of values says which; angles in rad, or deg with --degrees):
  spatial (pose)      6: x,y,z,roll,pitch,yaw (m; R = Rz(yaw) Ry(pitch) Rx(roll))
                      7: x,y,z,qx,qy,qz,qw (m; unit quaternion, scalar last)
                     16: a 4x4 homogeneous matrix, row by row
  position            3: x,y,z (m)
  orientation         3: roll,pitch,yaw   4: qx,qy,qz,qw   9: a 3x3 rotation, row by row
  planar              3: x,y,theta (m, rad)
  planar-position     2: x,y (m)
--targets FILE: a CSV file with one target per row under a header naming the columns of
one form, e.g. x,y,z,roll,pitch,yaw or x,y,z,qx,qy,qz,qw (m11,...,m44 for the 4x4 form).
--limits FILE: a CSV file with the header joint,lower,upper and one row per joint to limit
(the others keep their physical limits; an empty cell is no limit on that side, for a
revolute joint on both sides or neither).
"""

#: Targets traced per library call (the progress is reported between calls).
CHUNK_TARGETS = 64


def register(sub: Any) -> None:
    """Add the ``smm`` subcommand."""
    from fault_tolerance.manifolds.continuation import DEFAULT_STEP
    from fault_tolerance.manifolds.engine import DEFAULT_SEEDS

    p = sub.add_parser(
        "smm",
        help="the self-motion manifold of a task target: every configuration that reaches it",
        description="Every configuration that reaches a task target (a pose, a position or a "
        "planar position): the components of its self-motion manifold (inverse kinematics "
        "from many seeds, continuation along the null vector for r = 1, sampling for r >= 2), "
        "whether each closes, its length, the range of each joint with its critical points "
        "(rho_i = 0, where the joint turns back), the runs inside the joint limits, and "
        "where along the manifold the worst-case rho is best.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_source_arguments(p)
    add_length_scale_argument(p)
    where = p.add_mutually_exclusive_group(required=True)
    add_vector_option(where, "--target", metavar="X1,...,Xk",
                      help="the target's numbers, comma separated (the forms are listed below)")
    where.add_argument("--targets", metavar="FILE",
                       help="a CSV file of targets, one per row, under a header naming columns")
    p.add_argument("--limits", default="physical", metavar="physical|none|FILE",
                   help="the joint limits of the runs: physical (default; from the URDF or DH "
                   "table), none, or a joint,lower,upper CSV file")
    p.add_argument("--step", type=number, default=DEFAULT_STEP, metavar="S",
                   help=f"largest continuation step (rad, m; default {DEFAULT_STEP:g})")
    p.add_argument("--seeds", type=count, default=DEFAULT_SEEDS, metavar="N",
                   help=f"inverse-kinematics seeds per target (default {DEFAULT_SEEDS}); a "
                        "target where they are thin gets more rounds, up to 15x (r = 1)")
    p.add_argument("--seed", type=count, default=0, metavar="S",
                   help="seed of the inverse-kinematics seeds (default 0)")
    p.add_argument("--failures", dest="max_failures", type=count, default=1, metavar="K",
                   help="the worst-case rho along the manifold for f = 1..K (default 1)")
    p.add_argument("--refine", action="store_true",
                   help="also the most fault-tolerant configuration within the limits, "
                   "refined along the components (golden section between the stations; the "
                   "optimum search --pose finds; r = 1)")
    p.add_argument("--degrees", action="store_true",
                   help="angles in degrees: the target's roll, pitch, yaw (theta), a limits "
                   "file, and the printed joint values")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="FILE",
                   help="the stations, one row per station: .parquet (pyarrow), .csv or .npz")
    p.add_argument("--plot", metavar="FILE.png",
                   help="joint values and rho along each component, joint-angle projections "
                   "(of the first target)")
    p.add_argument("--html", metavar="FILE.html",
                   help="an animation of the arm along its self-motion (standalone meshcat; "
                   "the first target's component with the best worst-case rho_1)")
    add_progress_argument(p)
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace) -> None:
    from fault_tolerance.manifolds.inputs import check_trace_options

    check_trace_options(args.seeds, args.step, args.seed)
    require([(args.max_failures >= 1, f"--failures must be >= 1, got {args.max_failures}")])


def targets_from_args(mech: Any, args: argparse.Namespace) -> np.ndarray:
    """The targets (B, k) of --target or --targets, angles in radians."""
    from fault_tolerance.manifolds.inputs import read_targets, target_values
    from fault_tolerance.robot.task import task_targets

    if args.targets is not None:
        values = read_targets(mech, args.targets, degrees=args.degrees)
    else:
        values = target_values(mech, parse_vector(args.target, "--target"), args.degrees)
    task_targets(mech, values)  # the form and the values, before any work
    return values


def limits_from_args(mech: Any, args: argparse.Namespace) -> Any:
    """``"physical"``, ``"none"`` or the (n, 2) limits of a --limits file."""
    from fault_tolerance.manifolds.inputs import read_limits

    if args.limits in ("physical", "none"):
        return args.limits
    return read_limits(mech, args.limits, degrees=args.degrees)


def trace_targets(mech: Any, values: np.ndarray, limits: Any, args: argparse.Namespace
                  ) -> tuple[Any, ...]:
    """:func:`~fault_tolerance.manifolds.engine.self_motions` of every target, in chunks."""
    from fault_tolerance.cli.progress import progress_display
    from fault_tolerance.manifolds.engine import self_motions
    from fault_tolerance.manifolds.reach import SingularTarget, UnreachableTarget

    out: list[Any] = []
    B = values.shape[0]
    with progress_display(f"smm {mech.name}", enabled=not args.no_progress and B > 1) as progress:
        for lo in range(0, B, CHUNK_TARGETS):
            chunk = values[lo:lo + CHUNK_TARGETS]
            try:
                out += self_motions(mech, chunk, limits=limits, seeds=args.seeds,
                                    step=args.step, max_failures=args.max_failures,
                                    seed=args.seed)
            except (UnreachableTarget, SingularTarget) as e:
                if args.targets is None:
                    raise
                raise _file_target_error(args.targets, lo, e) from e
            if progress is not None:
                progress(len(out), B, unit="targets",
                         components=sum(len(sm.components) for sm in out))
    return tuple(out)


def _file_target_error(path: str, lo: int, error: Any) -> Exception:
    """The engine's error about a target of a --targets file, naming the file and its line.

    ``error.index``: the target's row in the call that raised, whose first target is row
    ``lo`` of the file.
    """
    from fault_tolerance.errors import TableFormatError
    from fault_tolerance.robot.loaders.table import read_csv

    text = str(error)
    if error.index is None:  # pragma: no cover - the engine's check names the row
        return TableFormatError(path, text)
    row = lo + error.index
    return TableFormatError(path, f"target {row + 1} {text.removeprefix('target ')}",
                            line=read_csv(path).rows[row][0])


def run(args: argparse.Namespace) -> int:
    """Run ``smm``."""
    from fault_tolerance.cli.smm_summary import print_summary
    from fault_tolerance.io.files import save_figure
    from fault_tolerance.io.tables import write_table
    from fault_tolerance.manifolds.result import motions_document, station_columns

    _check_args(args)
    check_output_args(args)
    mech = load_from_args(args, geometry=args.html is not None)
    values = targets_from_args(mech, args)
    if args.refine and mech.r != 1:
        raise UsageError(f"--refine refines along traced components (r = 1); the "
                         f"{mech.task} task of {mech.name} has r = {mech.r}")
    motions = trace_targets(mech, values, limits_from_args(mech, args), args)
    doc = motions_document(motions, mech)
    refined = refine_targets(mech, motions, args.max_failures) if args.refine else None
    if refined is not None:
        for b, (overall, within) in enumerate(refined):
            for key, levels in (("refined", overall), ("refined_within_limits", within)):
                doc["targets"][b][key] = [_refined_dict(f, found[0], found[1],
                                                        motions[b].sheet)
                                          for f, found in enumerate(levels, start=1)
                                          if found is not None]
    if args.out:
        write_table(args.out, station_columns(motions),
                    {"schema": doc["schema"], "robot": str(mech.name), "task": mech.task,
                     "limits": motions[0].limits, "joints": ",".join(mech.joint_names)})
    if args.plot:
        from fault_tolerance.plots.smm import smm_figure

        save_figure(smm_figure(motions[0], degrees=args.degrees), args.plot)
    if args.html:
        from fault_tolerance.viewer.animation import write_self_motion_html

        write_self_motion_html(motions[0], mech, args.html)
    if args.json:
        print_document(doc)
    else:
        print_summary(mech, motions, degrees=args.degrees, refined=refined)
    return 0


def _refined_dict(f: int, component: int, best: Any, sheet: Any) -> dict:
    """One f's ``refined`` or ``refined_within_limits`` entry (docs/schema.md).

    ``q`` on the target's limits sheet (:class:`~fault_tolerance.manifolds.result.Sheet`).
    """
    return {"f": f, "worst": best.value, "q": sheet.q(best.q).tolist(),
            "component": component, "manipulability": best.manipulability}


def refine_targets(mech: Any, motions: tuple[Any, ...],
                   max_failures: int) -> list[tuple[list[Any], list[Any]]]:
    """Per target the refined bests (overall, within the limits).

    Each per f = 1..K: (component, refined :class:`~.best.Best`) or None.
    """
    from fault_tolerance.manifolds.best import refined_bests

    out = []
    for within in (False, True):
        per_f = [refined_bests(mech, motions, f, within_limits=within)
                 for f in range(1, max_failures + 1)]
        out.append([[per_f[f][b] for f in range(max_failures)] for b in range(len(motions))])
    return list(zip(out[0], out[1]))
