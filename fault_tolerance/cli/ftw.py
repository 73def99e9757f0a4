"""``fault-tolerance ftw``: the failure-tolerant workspace under artificial joint limits."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_source_arguments,
    add_vector_option,
    check_degrees,
    count,
    joint_name,
    number,
    parse_names,
    parse_vector,
    print_document,
    robot_spec,
)
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.errors import InputError, rename_parameter
from fault_tolerance.io.files import check_output_path, save_figure

EPILOG = """examples:
  fault-tolerance ftw planar3r --task planar-position \\
      --artificial=-0.6:0.6,0.5:1.6,0.6:1.7 --plot ftw.png
  fault-tolerance ftw planar3r --task planar-position --optimize-limits --json
  fault-tolerance ftw planar3r --task planar-position --design --standby 3 --starts 4
  printf 'x,y\\n1.5,0.5\\n0.4,1.6\\n-1.2,1.0\\n' > points.csv
  fault-tolerance ftw planar3r --task planar-position --tasks points.csv \\
      --failure-probability 0.05 --optimize-limits
  fault-tolerance ftw panda --task position --limits panda_limits.csv --resolution 0.05 \\
      --workers 2 --out panda_ftw.parquet --html ftw.html

--artificial takes one range a:b per joint (radians, degrees with --degrees; '-' keeps the
physical range, a:a holds a standby joint); --limits FILE reads joint,lower,upper rows;
--tasks FILE a header naming the task's columns (x,y or x,y,z) and a point per row.
--task pose is the spatial task (x, y, z and roll, pitch, yaw given by --orientation).
"""


def register(sub: Any) -> None:
    """Add the ``ftw`` subcommand."""
    p = sub.add_parser(
        "ftw", help="failure-tolerant workspace: where the task survives any locked joint",
        description="The failure-tolerant workspace FTW(A): the task points that a "
        "configuration inside the artificial joint limits A reaches and that stay reachable "
        "wherever any one joint locks inside its artificial range (the others released to "
        "their physical limits). Planar 3R arms use exact closed forms; other arms the "
        "self-motion manifold engine, cell by cell (in process or on Dask). Reports the "
        "FTW's area or volume with an error estimate and its convergence, the pre-failure "
        "workspace W(A), each joint's post-failure part, and which joint bounds the FTW.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_source_arguments(p)
    _pose_alias(p)
    _add_limit_options(p)
    _add_mode_options(p)
    _add_run_options(p)
    p.set_defaults(func=run)


def _add_limit_options(p: argparse.ArgumentParser) -> None:
    """--artificial / --limits, --physical-limits, --resolution, --orientation, --method."""
    limits = p.add_mutually_exclusive_group()
    add_vector_option(limits, "--artificial", metavar="A1:B1,...",
                      help="artificial limits, one a:b per joint, rad (m for a prismatic joint; "
                      "deg with --degrees; default: the physical limits)")
    limits.add_argument("--limits", dest="limits_file", metavar="FILE",
                        help="artificial limits from a joint,lower,upper CSV file (joints not "
                        "listed keep their physical limits)")
    p.add_argument("--physical-limits", dest="physical", choices=("physical", "none"),
                   default="physical", help="the joints' range after a failure (default: "
                   "their physical limits; none: unlimited)")
    p.add_argument("--resolution", type=number, metavar="H",
                   help="step in metres: the radial step of the planar 3R's quadrature, or "
                   "the cell size of the engine (default reach/600, reach/40, 0.05 m; at "
                   "most reach/8 for the quadrature, whose error compares h, 2h and 4h)")
    p.add_argument("--degrees", action="store_true",
                   help="angles in degrees: --artificial, --limits and --locked of revolute "
                   "joints, --orientation (the output stays in radians)")
    add_vector_option(p, "--orientation", metavar="R,P,Y[;R,P,Y...]",
                      help="tool orientation of the spatial task (roll,pitch,yaw; several "
                      "separated by ';': the FTW at all of them) or of the "
                      "planar task (theta), radians")
    p.add_argument("--method", choices=("auto", "closed-form", "engine"), default="auto",
                   help="closed forms where they exist (auto), or the manifold engine")


def _add_mode_options(p: argparse.ArgumentParser) -> None:
    """--optimize-limits, --design, --standby, --starts, --tasks, probabilities, --locked."""
    p.add_argument("--optimize-limits", action="store_true",
                   help="the limits that maximize the FTW area (with --tasks: the "
                   "probability of task completion), every distinct local optimum")
    p.add_argument("--design", action="store_true",
                   help="link lengths and limits together, at the source's total reach")
    p.add_argument("--standby", metavar="JOINT",
                   help="with --design (or --optimize-limits without --tasks): a joint held "
                   "at one value before a failure, a name or a number 1..n")
    p.add_argument("--starts", type=count, default=12, help="optimization starts (12)")
    p.add_argument("--tasks", metavar="POINTS.csv",
                   help="task points, a CSV file with a header naming the task's columns (x,y "
                   "or x,y,z): the probability of task completion")
    add_vector_option(p, "--failure-probability", metavar="P1,...,Pn|FILE",
                      help="with --tasks: failure probability per joint, in [0, 1] (comma "
                      "separated, one for every joint, or a file of numbers or 'joint,p' "
                      "lines; default 0.1)")
    p.add_argument("--failures", dest="max_failures", type=count, default=1, metavar="K",
                   help="at most K joints fail together (default 1): in the probability, and "
                   "with K >= 2 the FTW for any two locked joints (arms with r >= 2)")
    p.add_argument("--locked", metavar="JOINT=VALUE,...",
                   help="also the workspace with these joints (names or numbers 1..n) locked "
                   "at these values (rad, m; "
                   "deg with --degrees)")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    """--seed, --seeds, Dask, and the outputs."""
    p.add_argument("--seed", type=count, default=0, help="seed of every draw (default 0)")
    p.add_argument("--seeds", type=count, default=32, metavar="S",
                   help="inverse-kinematics seeds per cell of the engine's manifolds (default 32; "
                        "r >= 2: W(A) and the locked ends take 12 starts)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count, metavar="N",
                       help="run the engine's cells on a local Dask cluster of N processes")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="or on an existing Dask cluster, e.g. tcp://HOST:8786")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="FILE", help="the per-cell table (.parquet, .csv, .npz)")
    p.add_argument("--plot", metavar="FILE.png", help="the FTW over the pre-failure workspace")
    p.add_argument("--html", metavar="FILE.html", help="the arm and the FTW in meshcat")
    add_progress_argument(p)


def _pose_alias(p: argparse.ArgumentParser) -> None:
    """Accept ``--task pose`` as another name of the spatial task."""
    for action in p._actions:
        if action.dest == "task":
            action.choices = (*(action.choices or ()), "pose")
            action.help = (action.help or "") + "; pose: the spatial task at the tool " \
                "orientation of --orientation"


def _artificial(args: argparse.Namespace) -> Any:
    """The --artificial text, or the --limits file's path (None: the physical limits).

    With --degrees: the (n, 2) limits in radians (the revolute joints' converted; NaN rows
    keep the physical range).
    """
    from pathlib import Path

    if not args.degrees or (args.artificial is None and args.limits_file is None):
        return Path(args.limits_file) if args.limits_file is not None else args.artificial
    from fault_tolerance.core.units import revolute_mask
    from fault_tolerance.manifolds.inputs import read_limits
    from fault_tolerance.workspaces.limits import parse_limits_text

    mech = robot_spec(args).cached()
    if args.limits_file is not None:
        return read_limits(mech, args.limits_file, degrees=True)
    arr = parse_limits_text(args.artificial, mech.n, tuple(mech.joint_names))
    rot = revolute_mask(mech)
    arr[rot] = np.deg2rad(arr[rot])
    return arr


def _named(args: argparse.Namespace, text: str | None, option: str) -> str | None:
    """--standby JOINT or --locked JOINT=VALUE,... with each joint number 1..n as its name.

    The library's integer joints are 0-based columns; the command line's numbers are
    1-based in every option (:func:`~fault_tolerance.cli.common.joint_name`), so they are
    turned into names here.
    """
    if text is None:
        return None
    names = robot_spec(args).cached().joint_names
    if option == "--standby":
        return joint_name(text, names, option)
    pairs = [part.split("=", 1) for part in text.split(",")]
    return ",".join(joint_name(p[0], names, option) + "=" + p[1] if len(p) == 2 else p[0]
                    for p in pairs)


def _angles(args: argparse.Namespace) -> tuple[Any, Any]:
    """(--orientation rows, --locked) in radians (converted from degrees with --degrees)."""
    rows = None if args.orientation is None else [
        parse_vector(o, "--orientation") for o in args.orientation.split(";")]
    locked = _named(args, args.locked, "--locked")
    if not args.degrees:
        return rows, locked
    from fault_tolerance.core.units import revolute_mask
    from fault_tolerance.workspaces.locked import parse_locked

    rows = None if rows is None else [np.deg2rad(r) for r in rows]
    if locked is None:
        return rows, None
    mech = robot_spec(args).cached()
    joints, values = parse_locked(mech, locked)
    rot = revolute_mask(mech)
    return rows, {mech.joint_names[j]: float(np.deg2rad(v) if rot[j] else v)
                  for j, v in zip(joints, values)}


def _tasks(args: argparse.Namespace) -> Any:
    """The task points of --tasks (a targets file: a header naming the task's columns)."""
    from fault_tolerance.manifolds.inputs import read_targets

    return read_targets(robot_spec(args).cached(), args.tasks)


def _failure_probability(args: argparse.Namespace) -> Any:
    """(n,) --failure-probability, parsed as every command parses it (None: the default).

    Without --tasks it weighs nothing: refused by :func:`ftw` before it is parsed.
    """
    from fault_tolerance.cli.failure_options import probabilities_from_args
    from fault_tolerance.workspaces.run import check_failure_probability

    check_failure_probability(args.failure_probability, args.tasks is not None)
    if args.failure_probability is None:
        return None
    return probabilities_from_args(robot_spec(args).cached(), args.failure_probability)


def _task(args: argparse.Namespace) -> str:
    return "spatial" if args.task == "pose" else args.task


def _check_outputs(args: argparse.Namespace) -> None:
    from fault_tolerance.io.tables import check_table_output
    from fault_tolerance.viewer.export import check_html_path

    if args.out:
        check_table_output(args.out)
    if args.plot:
        check_output_path(args.plot, (".png", ".pdf", ".svg"))
    if args.html:
        check_html_path(args.html)
    if args.scheduler is not None and "://" not in args.scheduler:
        raise InputError(f"--scheduler must be an address like tcp://HOST:8786, got "
                         f"{args.scheduler!r}")


def run(args: argparse.Namespace) -> int:
    """Run ``ftw``."""
    from fault_tolerance.workspaces import ftw

    _check_outputs(args)
    check_degrees(args, {"--artificial": args.artificial, "--limits": args.limits_file,
                         "--locked": args.locked, "--orientation": args.orientation})
    if args.standby is not None and not (args.design or (args.optimize_limits
                                                         and args.tasks is None)):
        raise InputError(f"--standby (a joint held at one value before a failure) applies "
                         f"when the FTW area is optimized: with --design, or with "
                         f"--optimize-limits without --tasks; got --standby {args.standby}")
    if (args.artificial is not None or args.limits_file is not None) and (
            args.optimize_limits or args.design):
        given = "--artificial" if args.artificial is not None else "--limits"
        raise InputError(f"{given} gives the artificial limits to evaluate, which "
                         f"{'--design' if args.design else '--optimize-limits'} finds: give "
                         f"one or the other")
    args.task = _task(args)
    orientation, locked = _angles(args)
    kwargs = dict(
        task=_task(args), physical=args.physical, resolution=args.resolution,
        orientation=orientation,
        method=args.method.replace("-", " "), optimize_limits=args.optimize_limits,
        design=args.design, standby=_named(args, args.standby, "--standby"),
        starts=args.starts,
        tasks=None if args.tasks is None else _tasks(args),
        failure_probability=_failure_probability(args),
        max_failures=args.max_failures, locked=locked, seeds=args.seeds, seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler, tip=args.tip, joints=parse_names(args.joints),
        package_dirs=tuple(args.package_dirs), transpose=args.transpose)
    with progress_display("ftw", enabled=not args.no_progress) as progress, \
            _limits_file_named(args):
        res = ftw(args.source, _artificial(args), progress=progress, **kwargs)
    _write(args, res)
    if args.json:
        print_document(res.to_document())
    else:
        print_summary(res)
    return 0


@contextmanager
def _limits_file_named(args: argparse.Namespace) -> Iterator[None]:
    """Errors about the artificial limits name ``--limits FILE`` when the file gave them.

    The library's parameter is ``artificial`` whichever form the limits came in; the CLI
    would show it as ``--artificial``, an option the user did not give.
    """
    try:
        yield
    except InputError as e:
        if args.limits_file is None or e.parameter != "artificial":
            raise
        raise InputError(rename_parameter(str(e), "artificial",
                                          f"--limits {args.limits_file}")) from e


def _write(args: argparse.Namespace, res: Any) -> None:
    if args.out:
        res.write(args.out)
    if args.plot:
        from fault_tolerance.plots.ftw import ftw_figure

        save_figure(ftw_figure(res), args.plot)
    if args.html:
        from fault_tolerance.viewer.ftw import write_ftw_html

        write_ftw_html(res, robot_spec(args).load(geometry=True), args.html)


def _measure(m: Any, unit: str) -> str:
    return f"{m.value:.6g} ± {m.error:.2g} {unit}"


def _after_failure(mode: str) -> str:
    """What bounds the joints that still move after a failure (``--limits``)."""
    return ("after a failure the joints stay within their physical limits" if mode == "physical"
            else "after a failure the joints are unbounded (--physical-limits none)")


def print_summary(res: Any) -> None:
    """The text summary: limits, measures, convergence, boundary, optima, completion."""
    from fault_tolerance.cli.common import console as make_console

    out = make_console()
    unit = res.unit.replace("^2", "²").replace("^3", "³")
    held = "" if res.orientation is None else ", tool orientation " + "; ".join(
        ",".join(f"{v:.4g}" for v in row) for row in res.orientation) + " rad"
    seeds = "" if res.seeds is None else f", {res.seeds} seeds per cell (seed {res.seed})"
    out.print(f"[bold]{markup_safe(res.robot)}[/bold]: task {res.task}{held}, {res.method}"
              f"{seeds}, {_after_failure(res.physical_mode)}, {res.seconds:.2f} s")
    for name, (a, b), m in zip(res.joint_names, res.artificial, res.post):
        out.print(f"  {markup_safe(name)}: A = [{a:.4f}, {b:.4f}]  post-failure part "
                  f"{_measure(m, unit)}")
    seq = ", ".join(f"{v:.6g} (h = {s:.3g})" for s, v in res.ftw.sequence)
    out.print(f"FTW {_measure(res.ftw, unit)} [{res.ftw.lower:.6g}, {res.ftw.upper:.6g}]"
              + (f"; convergence: {seq}" if seq else ""))
    out.print(f"pre-failure workspace W(A) {_measure(res.pre, unit)}")
    bounds = ", ".join(f"{markup_safe(k)} {100 * v:.0f} %" for k, v in
                       res.boundary.fractions(res.joint_names).items())
    out.print(f"FTW boundary bound by: {bounds or 'none (the FTW is empty)'}")
    if res.optimization is not None:
        _print_optima(out, res)
    if res.multi is not None:
        out.print(f"FTW for any two locked joints {_measure(res.multi.measure, unit)} "
                  f"({markup_safe(res.multi.note)})")
    if res.locked is not None:
        lk = ", ".join(f"{markup_safe(j)} = {v:g}" for j, v in zip(res.locked.joints,
                                                                  res.locked.values))
        out.print(f"workspace with {lk} locked: {_measure(res.locked.measure, unit)}")
    if res.completion is not None:
        _print_completion(out, res.completion, res.optimization is None)
    for note in res.notes:
        out.print(f"note: {markup_safe(note)}")


def _print_completion(out: Any, c: Any, fixed_limits: bool) -> None:
    """P(completion), and the task points outside W(A) that make it 0 whatever fails."""
    out.print(f"probability of task completion {c.probability:.6g} ({len(c.points)} "
              f"points, {int(c.guaranteed.sum())} guaranteed, up to {c.max_failures} "
              "failure(s))")
    outside = np.flatnonzero(~np.asarray(c.pre, bool))
    if outside.size:
        listed = ", ".join(f"{k + 1} ({', '.join(f'{v:g}' for v in c.points[k])})"
                           for k in outside)
        advice = " (widen the artificial limits or use --optimize-limits)" if fixed_limits \
            else ""
        out.print(f"  task point{'s' if outside.size > 1 else ''} {listed} (rows of --tasks) "
                  f"{'are' if outside.size > 1 else 'is'} outside W(A): no configuration "
                  f"inside the artificial limits reaches {'them' if outside.size > 1 else 'it'}"
                  f", so the task cannot be completed whatever fails{advice}")


def _print_optima(out: Any, res: Any) -> None:
    opt = res.optimization
    out.print(f"{len(opt.optima)} distinct local optim{'um' if len(opt.optima) == 1 else 'a'}"
              f" of the {opt.objective} ({opt.starts} starts, {opt.evaluations} evaluations, "
              f"{opt.seconds:.1f} s):")
    for k, o in enumerate(opt.optima, 1):
        lim = ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in o.limits)
        links = "" if o.lengths is None else \
            f" links {', '.join(f'{v:.4f}' for v in o.lengths)};"
        out.print(f"  {k}. {o.value:.6g} ± {o.error:.2g} ({o.starts} starts):{links} {lim}")


__all__ = ["print_summary", "register", "run"]
