"""``fault-tolerance search``: find optimally fault-tolerant configurations."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_length_scale_argument,
    add_source_arguments,
    add_vector_option,
    console,
    count,
    finish_outputs,
    load_from_args,
    number,
    parse_vector,
    print_document,
    q_from_args,
)
from fault_tolerance.cli.failure_options import add_failure_arguments, failure_model_from_args
from fault_tolerance.cli.options import (
    add_budget_arguments,
    add_floor_arguments,
    budget,
    dexterity_floor,
)
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.cli.terminal import for_stdout, markup_safe, visible
from fault_tolerance.configsearch.driver import DEFAULT_STARTS, LEVEL_TOL, run_search
from fault_tolerance.configsearch.objective import OBJECTIVES, objective_class, objectives_for
from fault_tolerance.configsearch.options import search_options
from fault_tolerance.configsearch.result import SearchResult
from fault_tolerance.configsearch.robust import DEFAULT_RADIUS, DEFAULT_SAMPLES
from fault_tolerance.configsearch.screen import DEFAULT_SCREEN
from fault_tolerance.configsearch.tradeoff import (
    DEFAULT_FRACTIONS,
    TRADEOFF_STARTS,
    TradeoffCurve,
    tradeoff,
)
from fault_tolerance.core.floor import SEARCH_FLOOR_FRACTION
from fault_tolerance.errors import InputError
from fault_tolerance.failures.model import FailureMode, FailureModel
from fault_tolerance.io.files import FIGURE_SUFFIXES, OutputBatch
from fault_tolerance.manifolds.inputs import target_values

EPILOG = f"""examples:
  fault-tolerance search panda
  fault-tolerance search panda --min-manipulability 0 --failures 1
  fault-tolerance search panda --tradeoff --plot panda_tradeoff.png
  fault-tolerance search panda --objective post-failure --json
  fault-tolerance search panda --objective expected --failure-probability p.csv
  fault-tolerance search xarm7 --failures 1 --failure-mode both
  fault-tolerance search tiago_no_hand --failures 1 --length-scale 0.5
  fault-tolerance search table4-8r --failures 2 --json
  fault-tolerance search panda --pose "0.4 0.1 0.5 3.1416 0 0" --html found.html
  fault-tolerance search panda --q 0,-0.5,0,-2,0,1.6,0.8 --starts 1e9 --time-limit 10

The objective is lexicographic (Section V of the paper): maximize the worst-case rho for
single failures, then, keeping it within --level-tolerance (default {LEVEL_TOL:g}) of its best
value, the worst case for pairs, and so on up to --failures K. --screen (default
{DEFAULT_SCREEN}) configurations are evaluated with the batch kernel, the best are improved
by a batched hill climb, and the best --starts (default {DEFAULT_STARTS}) are refined in order
by SLSQP with analytic gradients (multi-level searches also screen with differential
evolution, --explore). A dexterity floor keeps w(J) >= --min-manipulability (default
{SEARCH_FLOOR_FRACTION:g} x the largest w(J) of the screening sample, the robot's own best
dexterity; the output then also gives the optimum without a floor; 0 = the paper's
unconstrained problem, which sends real arms next to singularities) and sigma_min(J) >=
--min-sigma. Every result reports sigma_min(J), w(J), the condition number and the sampled
worst case over joint perturbations of +-{DEFAULT_RADIUS:g} rad (--robust-radius).
--pose holds the tip at a pose in the base frame while searching: x y z (m) roll pitch yaw
(rad), or the other forms of smm --target (7 numbers with a quaternion, 16 for a 4x4 matrix;
x y z alone with --task position).
"""


#: --failure-mode in a search: the failure model of the optimized worst case.
MODE_HELP = ("failure model of the worst case: locked joints (default, the paper), "
             "free-swinging joints (zero torque; needs a URDF robot; joints that are "
             "free-critical everywhere, a free last joint, are left out and named) or both "
             "(each failed joint locked or free: the worse counts)")
#: --failure-probability in a search: the weights of the expected objective.
PROBABILITY_HELP = ("per-joint failure probabilities in [0, 1] for --objective expected "
                    "(comma separated, or a file of numbers or 'joint,p' lines)")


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
    p.add_argument("--failures", dest="max_failures", type=count, metavar="K",
                   help="optimize f = 1..K failures lexicographically (default min(r, 3))")
    add_budget_arguments(
        p, starts_help=f"number of refined starts, the nominal one included (default "
        f"{DEFAULT_STARTS}; {TRADEOFF_STARTS} per point with --tradeoff)",
        screen_help=f"configurations screened with the batch kernel before refining "
        f"(default {DEFAULT_SCREEN}; 0 = quasi-random starts without screening)",
        time_help="stop after SEC seconds with the best found so far")
    add_floor_arguments(p, f"keep w(J) >= W (task units; default {SEARCH_FLOOR_FRACTION:g} x "
                        "the largest w(J) of the screening sample; 0 = no floor)", sigma=True)
    p.add_argument("--objective", choices=OBJECTIVES, default="rho",
                   help="rho: worst-case rho (the paper); post-failure: worst w(J without the "
                   "failed columns) = rho w(J); robust: maximize the sampled worst case over the "
                   "perturbation box (scenario refinement of the best optima); expected: the "
                   "expected rho given one failure under --failure-probability (default rho)")
    add_failure_arguments(p, rho_min=False, mode_help=MODE_HELP,
                          probability_help=PROBABILITY_HELP)
    p.add_argument("--robust-radius", type=number, default=DEFAULT_RADIUS, metavar="RAD",
                   help=f"half-width of the joint perturbation box of the reported robust "
                   f"worst case (default {DEFAULT_RADIUS:g} rad; 0 = skip)")
    p.add_argument("--robust-samples", type=count, default=DEFAULT_SAMPLES, metavar="N",
                   help=f"sampled perturbations (default {DEFAULT_SAMPLES})")
    add_length_scale_argument(p)
    _add_search_arguments(p)
    _add_output_arguments(p)
    p.set_defaults(func=run)


def _add_search_arguments(p: argparse.ArgumentParser) -> None:
    """--tradeoff, --seed, --q, --pose, --no-limits, --no-nominal, --level-tolerance, ..."""
    p.add_argument("--tradeoff", action="store_true",
                   help="compute the best worst-case rho1 for floors on w(J) of "
                   + ", ".join(f"{c:g}" for c in DEFAULT_FRACTIONS)
                   + " x the best w(J) (with --plot: the curve)")
    p.add_argument("--seed", type=count, default=0,
                   help="seed of the start points, a whole number >= 0 (default 0)")
    add_vector_option(p, "--q", metavar="Q1,...,Qn",
                      help="the first start instead of the nominal configuration (radians and "
                      "metres; degrees with --degrees)")
    add_vector_option(p, "--pose", metavar='"X Y Z ROLL PITCH YAW"',
                      help="hold the tip at this pose (base frame) while searching, in a form "
                      "of smm --target: 6 numbers x y z (m) roll pitch yaw (rad, deg with "
                      "--degrees), 7 x y z qx qy qz qw, or a 4x4 matrix (16, row by row); "
                      "3 numbers x y z with --task position")
    p.add_argument("--no-limits", action="store_true",
                   help="ignore joint limits (every revolute joint becomes periodic)")
    p.add_argument("--no-nominal", action="store_true",
                   help="do not start from the nominal configuration (random starts only)")
    p.add_argument("--level-tolerance", type=number, default=LEVEL_TOL, metavar="TOL",
                   help=f"lexicographic tolerance on rho of the lower levels (default "
                   f"{LEVEL_TOL:g})")
    p.add_argument("--explore", type=count, metavar="GEN",
                   help="differential-evolution generations before the local starts "
                   "(default 300 for multi-level searches, else 0; 0 disables)")
    p.add_argument("--degrees", action="store_true",
                   help="angles in degrees: --q, the roll, pitch and yaw of --pose, and the "
                   "printed configuration")


def _add_output_arguments(p: argparse.ArgumentParser) -> None:
    """--json, --plot, --quiet, --view and --html."""
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png",
                   help="save a figure: rho before (nominal) and after, convergence")
    add_progress_argument(p)
    p.add_argument("--view", action="store_true",
                   help="show the found configuration in the browser (meshcat)")
    p.add_argument("--html", metavar="FILE.html",
                   help="write the found configuration as a standalone viewer page")


def print_result(mech: Any, result: SearchResult, degrees: bool = False) -> None:
    """Human output: configuration table, worst case per f with the bound, verdict."""
    out = console()
    out.print(f"[bold]{markup_safe(mech.describe())}[/bold]")
    out.print(visible(mech.describe_chain()), markup=False)
    stop = " (time limit reached)" if result.timed_out else ""
    out.print(
        f"{result.starts} of {result.requested_starts:,} starts{stop}, "
        f"{result.evaluations} evaluations, {result.seconds:.2f} s, seed {result.seed}"
    )
    out.print(_configuration_table(mech, result, degrees))
    out.print(_levels_table(mech, result))
    if result.excluded_joints:
        out.print(f"cannot fail (--exclude-failures, left out of every worst case): "
                  f"{markup_safe(', '.join(result.excluded_joints))}")
    out.print(result.null_space.describe())
    _print_details(out, result)
    label = "verdict" if result.fault_tolerant else "[red]not fault tolerant[/red]"
    out.print(f"[bold]{label}:[/bold] {markup_safe(result.message)}")


def _configuration_table(mech: Any, result: SearchResult, degrees: bool) -> Any:
    """The found configuration with the joint limits (degrees for revolute joints)."""
    from rich.table import Table

    unit = "deg" if degrees else "rad / m"
    table = Table(title="configuration", title_justify="left", show_edge=False)
    table.add_column("joint")
    table.add_column(f"q ({unit})", justify="right")
    table.add_column("lower", justify="right")
    table.add_column("upper", justify="right")
    table.add_column("limit")
    rot = [t in ("revolute", "continuous") for t in mech.joint_types]
    for i, name in enumerate(result.joint_names):
        conv = np.rad2deg if (degrees and rot[i]) else (lambda v: v)
        lo = f"{conv(mech.lower[i]):.4f}" if np.isfinite(mech.lower[i]) else "-"
        hi = f"{conv(mech.upper[i]):.4f}" if np.isfinite(mech.upper[i]) else "-"
        mark = "at limit" if name in result.at_limits else ""
        table.add_row(markup_safe(name), f"{conv(result.q[i]):.6f}", lo, hi, mark)
    return table


def _levels_table(mech: Any, result: SearchResult) -> Any:
    """The worst case per number of failures, with the bound (9) and the gap."""
    from rich.table import Table

    levels = Table(title="worst case per number of failures", title_justify="left",
                   show_edge=False)
    for col in ("f", "worst ρ", "failed joints", "bound (9)", "gap", "level"):
        levels.add_column(for_stdout(col), justify="right"
                          if col in ("f", "worst ρ", "bound (9)", "gap") else "left")
    for lvl in result.levels:
        note = "optimized" if lvl.optimized else (
            for_stdout("f > r: ρ = 0") if lvl.f > mech.r else
            for_stdout("structural: ρ = 0 everywhere") if lvl.structural_zero else "")
        tied = f" ({lvl.worst_ties} sets tie)" if lvl.worst_ties > 1 else ""
        levels.add_row(str(lvl.f), f"{lvl.worst:.5f}",
                       markup_safe(", ".join(lvl.worst_joints)) + tied,
                       f"{lvl.bound:.5f}", f"{lvl.gap:.5f}", note)
    return levels


def _print_details(out: Any, result: SearchResult) -> None:
    """Dexterity, floor, robust worst case, free-swinging side and the held pose."""
    d = result.dexterity
    if d is not None:
        out.print(
            f"dexterity: sigma_min(J) = {d.sigma_min:.4g}, w(J) = {d.manipulability:.4g}, "
            f"condition number {d.condition:.4g}"
            + (" [red](singular)[/red]" if d.singular else "")
            + f"; worst post-failure w = rho1 w(J) = {d.post_failure[0]:.4g}"
        )
    if result.floor is not None:
        out.print(result.floor.describe())
    if result.unconstrained is not None:
        out.print(unconstrained_line(result.unconstrained))
    elif result.timed_out and result.floor is not None and result.floor.defaulted:
        out.print("without a floor: not searched (the time limit passed first)")
    if result.robust is not None:
        rob = result.robust
        vals = ", ".join(f"rho{f + 1} {v:.4f}" for f, v in enumerate(rob.worst)
                         if result.levels[f].optimized)
        cut = (f" of the {rob.requested} asked for: the time limit stopped the sampling"
               if rob.samples < rob.requested else "")
        out.print(
            f"robust: sampled worst case over |dq_i| <= {rob.radius:g} ({rob.samples} "
            f"samples{cut}): {vals} (median rho1 {rob.median[0]:.4f})"
        )
    if result.free is not None:
        _print_free(out, result.free)
    if result.pose_errors is not None:
        dp, dr = result.pose_errors
        out.print(f"pose held: position error {dp:.2e} m, orientation error {dr:.2e} rad")


def unconstrained_line(u: Any) -> str:
    """The optimum without a floor, beside a result whose floor the default rule chose."""
    d = u.dexterity
    worst = ", ".join(f"rho{f} = {v:.4f}" for f, v in enumerate(u.worst, start=1))
    where = (f"a {u.starts}-start search" if u.starts else "the floored result")
    return (f"without a floor (the paper's problem, --min-manipulability 0; best of {where}, "
            f"a lower bound on its optimum): worst {worst} at "
            f"w(J) = {d.manipulability:.4g}, sigma_min(J) = {d.sigma_min:.4g}, condition "
            f"number {d.condition:.4g}, post-failure w = {d.post_failure[0]:.4g}")


def _print_free(out: Any, free: Any) -> None:
    """The free-swinging side of a ``--failure-mode free|both`` search."""
    for lvl in free.levels:
        out.print(for_stdout(
            f"free-swinging f = {lvl['f']}: worst ρ = {lvl['worst']:.5f} at "
            f"{markup_safe(', '.join(lvl['worst_joints']))}"
            + (f" (with every joint: {lvl['worst_all']:.5f})" if free.excluded_joints else "")
            + f"; maximized ({free.failure_mode}): {free.objective[lvl['f'] - 1]:.5f}"))
    if free.reason:
        out.print(markup_safe(free.reason + "; left out of the free-swinging worst case"))


def print_tradeoff(mech: Any, curve: TradeoffCurve) -> None:
    """Human output of ``--tradeoff``: one row per floor."""
    from rich.table import Table

    out = console()
    out.print(f"[bold]{markup_safe(mech.describe())}[/bold]")
    out.print(f"best w(J) found: w_max = {curve.w_max:.4g}; {curve.seconds:.2f} s")
    table = Table(title="best worst-case ρ1 against a floor on w(J)", title_justify="left",
                  show_edge=False)
    for col in ("floor / w_max", "floor W", "worst ρ1", "w(J) / w_max", "σ_min(J)",
                f"robust ρ1 (±{curve.radius:g})"):
        table.add_column(col, justify="right")
    for i, c in enumerate(curve.fractions):
        table.add_row(f"{c:.2f}", f"{curve.floors[i]:.4g}", f"{curve.worst[i, 0]:.5f}",
                      f"{curve.manipulability[i] / curve.w_max:.4f}",
                      f"{curve.sigma_min[i]:.4g}", f"{curve.robust[i]:.4f}")
    out.print(table)


def _run_tradeoff(args: argparse.Namespace, mech: Any, outputs: Any) -> int:
    work = budget(args, TRADEOFF_STARTS)
    curve = tradeoff(
        mech, max_failures=args.max_failures or 1, seed=args.seed, starts=work.starts,
        use_limits=not args.no_limits, robust_radius=args.robust_radius, screen=work.screen,
        min_sigma=args.min_sigma, objective=args.objective,
        level_tolerance=args.level_tolerance, time_limit=work.time_limit,
        include_nominal=not args.no_nominal, explore=args.explore,
        robust_samples=args.robust_samples,
    )
    if "--plot" in outputs:
        from fault_tolerance.plots.search import tradeoff_figure

        outputs.figure("--plot", tradeoff_figure(curve))
    outputs.commit()  # renamed into place once stdout has taken the output (main)
    if args.json:
        print_document(curve.to_document(mech))
    else:
        print_tradeoff(mech, curve)
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``search``."""
    outputs = OutputBatch([("--plot", args.plot, FIGURE_SUFFIXES),
                           ("--html", args.html, (".html", ".htm"))])
    pose = None if args.pose is None else parse_vector(args.pose, "--pose")
    _check_combinations(args)
    mech = load_from_args(args, geometry=bool(args.html or args.view))
    if pose is not None:  # smm's --target forms; roll, pitch, yaw in degrees with --degrees
        pose = target_values(mech, pose, args.degrees)
    if args.q is not None:
        mech = mech.with_nominal(q_from_args(mech, args))
    failure = failure_model_from_args(mech, args,
                                      single=objective_class(args.objective).probabilities)
    _check_failure_model(mech, failure, args)
    mech = failure.apply(mech)  # the joints that cannot fail (--exclude-failures)
    if args.tradeoff:
        return _run_tradeoff(args, mech, outputs)
    options = search_options(
        mech, budget=budget(args, DEFAULT_STARTS), floor=dexterity_floor(args),
        failure=failure, max_failures=args.max_failures, seed=args.seed,
        pose=pose, use_limits=not args.no_limits, include_nominal=not args.no_nominal,
        level_tolerance=args.level_tolerance, explore=args.explore, objective=args.objective,
        robust_radius=args.robust_radius, robust_samples=args.robust_samples,
    )
    with progress_display(f"search {mech.name}", enabled=not args.no_progress) as progress:
        result = run_search(mech, options, progress)
    _write_outputs(args, mech, result, outputs)
    if args.json:
        print_document(result.to_document(mech))
    else:
        print_result(mech, result, degrees=args.degrees)
    if args.view:
        from fault_tolerance.viewer import view

        finish_outputs()  # the files are in place while the page is served
        view(mech, q=result.q, failed=_failed(result), open_browser=True)
    return 0


def _failed(result: SearchResult) -> tuple[str, ...]:
    """The worst single failure of the result (drawn in the viewer)."""
    return tuple(result.levels[0].worst_joints) if result.levels else ()


def _write_outputs(args: argparse.Namespace, mech: Any, result: SearchResult,
                   outputs: OutputBatch) -> None:
    """--plot and --html, staged (renamed into place once stdout has taken the output)."""
    if "--plot" in outputs:
        from fault_tolerance.plots.search import search_figure

        outputs.figure("--plot", search_figure(mech, result))
    if "--html" in outputs:
        from fault_tolerance.viewer.view import scene

        outputs.text("--html", scene(mech, result.q, failed=_failed(result)).html)
    outputs.commit()


def _check_combinations(args: argparse.Namespace) -> None:
    """Refuse options that exclude each other (before the robot is loaded)."""
    if args.q is not None and args.no_nominal:
        raise InputError("--q gives the first start; it cannot be combined with --no-nominal")
    if args.tradeoff and args.pose is not None:
        raise InputError("--tradeoff cannot be combined with --pose")
    if args.tradeoff and args.min_manipulability is not None:
        raise InputError("--tradeoff chooses the floors itself; drop --min-manipulability")
    shown = [flag for flag, given in (("--html", args.html), ("--view", args.view)) if given]
    if args.tradeoff and shown:
        raise InputError(f"--tradeoff finds a curve of configurations, not one to show: drop "
                         f"{' and '.join(shown)} (show a point of the curve with "
                         "'fault-tolerance view ROBOT --q Q1,...,Qn', its q from --json)")


def _check_failure_model(mech: Any, failure: FailureModel, args: argparse.Namespace) -> None:
    """The failure model against --objective and --tradeoff, in flag terms."""
    objective = objective_class(args.objective)
    if objective.probabilities and failure.probabilities is None:
        raise InputError(f"--objective {objective.name} needs --failure-probability "
                         f"P1,...,Pn (one per joint: {', '.join(mech.joint_names)})")
    if failure.probabilities is not None and not objective.probabilities:
        raise InputError("--failure-probability is used by --objective "
                         + " or ".join(n for n in OBJECTIVES if objective_class(n).probabilities)
                         + " only")
    mode = failure.mode
    if mode not in objective.modes:
        allowed = objectives_for(mode)
        raise InputError(f"--failure-mode {mode.value} works with --objective "
                         f"{' or '.join(allowed)}; it cannot be combined with --objective "
                         f"{objective.name}")
    if args.tradeoff and mode is not FailureMode.LOCKED:
        raise InputError("--tradeoff does not take --failure-mode free or both")
    if args.tradeoff and failure.probabilities is not None:
        raise InputError("--tradeoff does not take --objective expected; use rho or "
                         "post-failure")
