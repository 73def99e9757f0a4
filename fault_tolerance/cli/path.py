"""``fault-tolerance path``: plan the redundancy along a task path for locked joints."""

from __future__ import annotations

import argparse
import re
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_length_scale_argument,
    add_source_arguments,
    check_output_args,
    count,
    joint_name,
    load_from_args,
    number,
    parse_vector,
    print_document,
)
from fault_tolerance.cli.options import add_engine_arguments, engine_options
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.errors import InputError
from fault_tolerance.io.files import save_figure

EPILOG = """examples:
  fault-tolerance path planar3r --task planar-position --line -1.2,0.55 1.75,0.55 --stations 61
  fault-tolerance path planar3r --task planar-position --line -1.2,0.55 1.75,0.55 \\
      --stations 61 --objective tradeoff --plot path.png --html path.html --fail 1@30
  fault-tolerance path panda --line 0.45,-0.2,0.5,3.1416,0,0 0.45,0.2,0.5,3.1416,0,0 \\
      --stations 50 --json
  fault-tolerance path table2-7r --path poses.csv --out plan.parquet
  fault-tolerance path planar3r --task planar-position --arc 1.5,0 0,1.5 -1.5,0 \\
      --failure-probability 0.1,0.01,0.01 --margin 0.05

A path file has a header naming the columns of one target form (as smm --targets): x,y
(planar-position), x,y,theta (planar), x,y,z (position), x,y,z,roll,pitch,yaw or
x,y,z,qx,qy,qz,qw (spatial); one station per row. A limits file: joint,lower,upper.
--line A B and --arc A M B take targets in the same forms, comma separated. The path is
traversed in unit time: speeds are per unit of the path parameter s in [0, 1].
--fail JOINT@STATION (a joint name or number 1..n, a station 0..K) replays one failure:
the recovery of the remaining joints (Pinocchio's buildReducedModel).
"""


def register(sub: Any) -> None:
    """Add the ``path`` subcommand."""
    p = sub.add_parser(
        "path",
        help="plan a task path so that any locked joint still lets the robot finish it",
        description="Plan the redundancy along a task path (r = 1) so that a joint locking "
        "at any station still lets the others finish the path (Paredis and Khosla 1996; "
        "Jamisola, Maciejewski and Roberts 2003): dynamic programming over samples of every "
        "station's self-motion manifold, with pseudoinverse tracking and the null-space "
        "gradient of the worst-case rho from the best single start as baselines, the event "
        "table of each, and the velocity jump of each failure (Abdi et al. 2012).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    # "-1.2,0.55" after --line is a value, not an option (argparse's own test is a plain
    # negative number): the values of --line, --arc and --start start with a digit
    p._negative_number_matcher = re.compile(r"^-\.?\d")
    add_source_arguments(p)
    add_length_scale_argument(p)
    _add_path_arguments(p)
    _add_plan_arguments(p)
    add_engine_arguments(p, time_limit="give up after SEC seconds: a plan not finished is no "
                         "plan, so it is an error and nothing is written (no work estimate "
                         "is refused then)")
    _add_output_arguments(p)
    p.set_defaults(func=run)


def _add_path_arguments(p: argparse.ArgumentParser) -> None:
    """--path | --line | --arc, and --stations."""
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--path", dest="path_file", metavar="FILE.csv",
                       help="the stations, one task target per row (see below)")
    where.add_argument("--line", nargs=2, metavar=("A", "B"),
                       help="a straight line from target A to target B")
    where.add_argument("--arc", nargs=3, metavar=("A", "M", "B"),
                       help="the circular arc from A through M to B (positions; the "
                       "orientation turns from A's to B's)")
    p.add_argument("--stations", type=count, default=51, metavar="K",
                   help="stations of --line and --arc, both ends included (default 51)")


def _add_plan_arguments(p: argparse.ArgumentParser) -> None:
    """The planner's options."""
    p.add_argument("--objective", choices=("tolerated", "min-rho", "tradeoff"),
                   default="tolerated",
                   help="tolerated: the most tolerated events, then the largest minimum "
                   "worst-case rho; min-rho: the reverse; tradeoff: the front between them")
    p.add_argument("--margin", type=number, default=0.0, metavar="M",
                   help="a tolerated failure keeps sigma_min of the reduced Jacobian >= M "
                   "along its recovery (task units; default 0)")
    p.add_argument("--max-step", type=number, default=0.2, metavar="RAD",
                   help="largest joint step between stations, rad (m for a prismatic joint; "
                   "default 0.2)")
    p.add_argument("--start", default="auto", metavar="auto|Q1,...,Qn",
                   help="the configuration at the first station (default auto: the planner "
                   "chooses)")
    p.add_argument("--limits", default="physical", metavar="physical|none|FILE",
                   help="joint limits every motion respects: physical (default), none, or a "
                   "joint,lower,upper CSV file (artificial limits)")
    p.add_argument("--failure-probability", metavar="P1,...,Pn|FILE",
                   help="failure probabilities in [0, 1] (comma separated, one for every "
                   "joint, or a file of numbers or 'joint,p' lines): the planner maximizes "
                   "the probability-weighted tolerated fraction")
    p.add_argument("--fail", metavar="JOINT@STATION",
                   help="the failure to replay: the recovery of the remaining joints")
    p.add_argument("--spacing", type=number, metavar="RAD",
                   help="arc length between the planner's manifold samples, in joint units "
                   "(rad, m; default max-step / 4)")
    p.add_argument("--seeds", type=count, default=64, metavar="N",
                   help="inverse-kinematics seeds per station (default 64)")
    p.add_argument("--seed", type=count, default=0, help="seed of those seeds (default 0)")


def _add_output_arguments(p: argparse.ArgumentParser) -> None:
    """--json, --out, --plot, --html, --no-progress."""
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", metavar="FILE",
                   help="the trajectories (.parquet, .csv or .npz) and the event table "
                   "beside it (FILE's stem + .events + suffix)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="the tolerance maps (stations x joints), rho and sigma_min along the "
                   "path, of the plan and the baselines")
    p.add_argument("--html", metavar="FILE.html",
                   help="a replay: the planned motion, then the --fail event's recovery")
    add_progress_argument(p)


def _path(mech: Any, args: argparse.Namespace) -> Any:
    """The task path of --path, --line or --arc."""
    from fault_tolerance.manifolds.inputs import read_targets
    from fault_tolerance.paths.path import arc_path, line_path, values_path

    if args.path_file is not None:
        if args.stations != 51:
            raise InputError("--stations applies to --line and --arc; the rows of --path "
                             "are the stations")
        return values_path(mech, read_targets(mech, args.path_file), "file",
                           f"{args.path_file}")
    if args.line is not None:
        a, b = (parse_vector(v, "--line") for v in args.line)
        return line_path(mech, a, b, args.stations)
    a, m, b = (parse_vector(v, "--arc") for v in args.arc)
    return arc_path(mech, a, m, b, args.stations)


def _fail(mech: Any, text: str | None, stations: int) -> tuple[int, int] | None:
    """(joint index, station) of --fail JOINT@STATION."""
    if text is None:
        return None
    joint, sep, station = text.rpartition("@")
    if not sep or not joint or not station.strip().isdigit():
        raise InputError(f"--fail must be JOINT@STATION (a joint name or number 1..{mech.n} "
                         f"and a station 0..{stations - 1}), got {text!r}")
    joint = joint_name(joint, mech.joint_names, "--fail")  # a number 1..n: its name
    if joint not in mech.joint_names:
        raise InputError(f"--fail: unknown joint {joint!r}; joints: "
                         f"{', '.join(mech.joint_names)} (or 1..{mech.n})")
    j = mech.joint_names.index(joint)
    k = int(station)
    if k >= stations:
        raise InputError(f"--fail: station {k} is past the last station {stations - 1}")
    return j, k


def run(args: argparse.Namespace) -> int:
    """Run ``path``."""
    from fault_tolerance.cli.failure_options import probabilities_from_args
    from fault_tolerance.paths.output import check_outputs
    from fault_tolerance.paths.plan import plan_path

    check_output_args(args, table=check_outputs)
    mech = load_from_args(args, geometry=bool(args.html))
    path = _path(mech, args)
    start = None if args.start == "auto" else parse_vector(args.start, "--start")
    limits = args.limits
    if limits not in ("physical", "none"):
        from fault_tolerance.manifolds.inputs import read_limits

        limits = read_limits(mech, limits)
    fail = _fail(mech, args.fail, path.stations)
    engine = engine_options(args)
    with progress_display("path", enabled=not args.no_progress) as progress:
        res = plan_path(mech, path, objective=args.objective, max_step=args.max_step,
                        margin=args.margin, limits=limits, start=start,
                        failure_probability=probabilities_from_args(
                            mech, args.failure_probability),
                        fail=fail, spacing=args.spacing, seeds=args.seeds, seed=args.seed,
                        workers=engine.workers, scheduler=engine.scheduler,
                        progress=progress, time_limit=engine.time_limit,
                        max_work=engine.max_work)
    _write(res, mech, args)
    if args.json:
        print_document(res.to_document())
    else:
        print_summary(res)
    return 0


def _write(res: Any, mech: Any, args: argparse.Namespace) -> None:
    """The --out tables, the --plot figure and the --html replay."""
    if args.out:
        res.write(args.out)
    if args.plot:
        from fault_tolerance.plots.path import path_figure

        save_figure(path_figure(res), args.plot)
    if args.html:
        from fault_tolerance.viewer.replay import write_replay

        write_replay(res, mech, args.html)


def print_summary(res: Any) -> None:
    """The methods side by side, the plan's worst events, the front and the recovery."""
    from rich.table import Table

    from fault_tolerance.cli.common import console as make_console

    console = make_console()
    p = res.path
    console.print(f"[bold]{markup_safe(res.mechanism)}[/bold]: {res.n} joints, task {p.task}; "
                  f"{markup_safe(p.description)}; objective {res.objective}, joint step <= "
                  f"{res.max_step:g} rad, {res.nodes:,} manifold samples")
    table = Table(title=f"failure events tolerated ({res.n} joints x {p.stations} stations)",
                  title_justify="left", show_edge=False)
    cols = ["method", "tolerated", "events"] + (["weighted"] if res.probabilities is not None
                                                 else [])
    for col in cols + ["min worst ρ", "reached", "largest step", "max |Δẋ|", "max |Δq̇|"]:
        table.add_column(col, justify="left" if col == "method" else "right")
    for mo in res.motions:
        ev = mo.events
        row = [mo.method, f"{100 * ev.fraction():.1f} %",
               f"{int(ev.tolerated.sum())}/{ev.tolerated.size}"]
        if res.probabilities is not None:
            row.append(f"{100 * res.weighted_fraction(mo):.1f} %")
        reached = str(mo.reached) + (f" ({mo.stopped})" if mo.stopped else "")
        row += [f"{mo.min_rho:.4f}", reached, f"{mo.largest_step:.3f}",
                _fmt(ev.tip_jump), _fmt(ev.speed_jump)]
        table.add_row(*row)
    console.print(table)
    _print_events(console, res)
    if res.front:
        console.print("tradeoff front (tolerated fraction vs minimum worst-case ρ): " + ", ".join(
            f"{100 * f.tolerated:.1f} % at ρ ≥ {f.min_rho:.4f}" for f in res.front))
    if res.recovery is not None:
        _print_recovery(console, res)
    console.print("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in res.timings.items()))


def _fmt(a: np.ndarray) -> str:
    return f"{np.nanmax(a):.3g}" if np.isfinite(a).any() else "-"


def _print_events(console: Any, res: Any) -> None:
    worst = res.plan.worst_events(res.joint_names)
    if not worst:
        console.print("plan: every failure event is tolerated")
        return
    console.print("plan's events that fail soonest: " + "; ".join(
        f"{markup_safe(e['joint'])} at station {e['station']} -> stops after station "
        f"{e['reached']} ({e['reason']}"
        + (f" of {markup_safe(e['limit_joint'])}" if e["limit_joint"] else "") + ")"
        for e in worst))


def _print_recovery(console: Any, res: Any) -> None:
    r = res.recovery
    name = markup_safe(res.joint_names[r.joint])
    head = f"recovery from {name} locked at {r.value:.4f} at station {r.station}: "
    if r.finished:
        text = "the remaining joints finish the path"
    else:
        text = (f"impossible after station {r.reached} (s = {r.s:.4f}): {r.reason}"
                + (f" of {markup_safe(res.joint_names[r.limit_joint])}"
                   if r.limit_joint >= 0 else ""))
    jump = np.abs(r.qdot_recovery - r.qdot_planned)
    console.print(head + text + f"; tip velocity jump |Δẋ| = {np.linalg.norm(r.tip_jump):.3g}, "
                  f"joint-speed jump max |Δq̇| = {np.nanmax(jump):.3g} (per unit s)")
