"""``fault-tolerance analyze``: the locked-joint failure analysis at one configuration."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_length_scale_argument,
    add_q_arguments,
    add_source_arguments,
    check_degrees,
    console,
    count,
    load_from_args,
    number,
    print_document,
    q_from_args,
    warn,
)
from fault_tolerance.cli.failure_options import (
    add_failure_arguments,
    check_failure_args,
    failure_model_from_args,
    failure_report_from_args,
    print_failure_sections,
    wants_failure_models,
)
from fault_tolerance.cli.terminal import for_stdout, markup_safe, plain_title, visible
from fault_tolerance.core.analysis import Report
from fault_tolerance.core.numerics import TIE_TOL
from fault_tolerance.errors import InputError
from fault_tolerance.failures import failure_report
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.io.files import FIGURE_SUFFIXES, OutputBatch
from fault_tolerance.robot.evaluate import analyze_mechanism

EPILOG = """examples:
  fault-tolerance analyze table2-7r
  fault-tolerance analyze table4-8r --failures 2 --json
  fault-tolerance analyze panda --q 0.3,-0.5,0.2,-2.0,0.1,1.8,0.6 --plot panda.png
  fault-tolerance analyze panda --q -30,20,10,-100,0,90,45 --degrees
  fault-tolerance analyze my_platform.csv
  fault-tolerance analyze my_arm.urdf --tip tool0 --package-dir ./meshes
  fault-tolerance analyze panda --failure-mode both --q 0.3,-0.5,0.2,-2.0,0.1,1.8,0.6
  fault-tolerance analyze panda --failure-probability 0.01,0.01,0.01,0.1,0.01,0.01,0.01
"""


def register(sub: Any) -> None:
    """Add the ``analyze`` subcommand."""
    p = sub.add_parser(
        "analyze",
        help="rho for every combination of up to K failed joints at a configuration",
        description="Relative manipulability index rho for every combination of up to K "
        "locked joints (or failed struts) at one configuration: worst case, mean, bound (9), "
        "the identity (8), the paper's speed ratio rho^(1/m) (a geometric mean over the task "
        "directions) and the worst direction's speed ratio sigma_min(reduced J)/sigma_min(J).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_source_arguments(p)
    add_q_arguments(p)
    p.add_argument("--failures", dest="max_failures", type=count, metavar="K",
                   help="analyze f = 1..K failed joints (default min(r, 3))")
    p.add_argument("--tolerance", type=number, default=1e-3,
                   help="tolerance on rho for 'equally fault tolerant' (default 1e-3)")
    p.add_argument("--top", type=count, default=12, metavar="N",
                   help="rows per table in the human output, worst first (default 12; 0 = all)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png", help="save a bar chart (and pair heatmap)")
    add_failure_arguments(p)
    add_length_scale_argument(p)
    p.set_defaults(func=run)


_POWERS = "⁰¹²³⁴⁵⁶"


def _w_unit(mech: Any) -> str:
    """The unit of w(J) of an all-revolute arm: m^k, k its task's linear rows (m/rad each).

    w is the product of the singular values, so it scales as L^k with the length unit L;
    sigma_min has no single unit (the rows mix m/rad and rad/rad). Nothing for a constant
    Jacobian (the table's units) or a chain with prismatic joints (mixed units).
    """
    from fault_tolerance.robot.mechanism import TASK_ROWS

    if not mech.has_kinematics or any(t == "prismatic" for t in mech.joint_types):
        return ""
    k = sum(1 for row in TASK_ROWS[mech.task] if row < 3)
    if k == 0:
        return " (dimensionless: angular rows only)"
    return (f" m{_POWERS[k] if k > 1 else ''} (the task's {k} linear rows in m/rad: w scales "
            f"as L{_POWERS[k] if k > 1 else ''} with the length unit L)")


def print_report(mech: Any, q: np.ndarray, report: Report, top: int = 12,
                 failures: Any = None) -> None:
    """Rich tables per f, worst first, with the bound and a verdict line.

    With a :class:`~fault_tolerance.failures.FailureReport` also the free-swinging tables
    (instead of the locked ones in mode free) and the failure probabilities.
    """
    out = console()
    out.print(f"[bold]{markup_safe(mech.describe())}[/bold]")
    out.print(visible(mech.describe_chain()), markup=False)
    if mech.has_kinematics:
        out.print("q = [" + ", ".join(f"{v:.4f}" for v in q) + "]"
                  + (f" ({mech.nominal_note})" if mech.nominal_note and np.array_equal(
                      q, mech.q0) else ""), markup=False)
    out.print(f"manipulability w(J) = {report.manipulability:.6g}{_w_unit(mech)}, "
              f"σ_min(J) = {report.sigma_min:.4g}")
    if report.excluded:
        out.print(f"cannot fail (--exclude-failures): "
                  f"{markup_safe(', '.join(report.excluded))}; every level is over the "
                  "failed sets without them")
    if failures is not None and failures.failure_mode is FailureMode.FREE:
        print_failure_sections(out, failures, top)
        return
    for lvl in report.levels:
        if lvl.f > report.r:
            out.print(for_stdout(
                f"f = {lvl.f}: every ρ = 0 (f > r = {report.r}: any {lvl.f} failed "
                f"joints lose full motion; {len(lvl.rho)} combinations)"))
            continue
        out.print(_level_table(report, lvl, top))
    out.print(f"[bold]verdict:[/bold] {markup_safe(report.verdict())}")
    if failures is not None:
        print_failure_sections(out, failures, top)


def level_head(report: Report, lvl: Any) -> str:
    """The title line of one level: worst case, mean, bound, identity (8), speed ratios."""
    identity = (f"Σρ² = {lvl.sum_squares:.6f} (eq. 8: C({report.r},{lvl.f}) = "
                f"{lvl.expected_sum_squares})")
    if report.excluded:
        identity = (f"Σρ² over these sets = {lvl.sum_squares:.6f} (eq. 8 sums all "
                    f"C({report.n},{lvl.f}) to {lvl.expected_sum_squares})")
    return (
        f"f = {lvl.f}: worst ρ = {lvl.worst:.4f} "
        f"({markup_safe(', '.join(lvl.worst_joints))}{_ties(lvl)}), "
        f"mean {lvl.mean:.4f}, bound (9) {lvl.bound:.4f}{_optimum(report, lvl)}, {identity}, "
        f"speed ratio ρ^(1/m) {100 * lvl.mean_speed_ratio:.2f} % (geometric mean over "
        f"directions), worst direction σ_min {report.sigma_min:.4g} → "
        f"{lvl.min_singular_value:.4g} ({_percent(lvl.min_speed_ratio)})"
    )


def _unattainable(report: Report, lvl: Any) -> float | None:
    """The proven optimum of the level where it is below the bound (9), else None."""
    best = report.optimum(lvl.f)
    return best if best is not None and best < lvl.bound - TIE_TOL else None


def _optimum(report: Report, lvl: Any) -> str:
    """``", proven optimum 0.0957 (the bound is unattainable)"`` where it applies."""
    best = _unattainable(report, lvl)
    return "" if best is None else (f", proven optimum {best:.4f} (the bound is unattainable "
                                    f"for n = {report.n}, m = {report.m})")


def _ties(lvl: Any) -> str:
    """``"; 4 sets tie"`` when several failure sets share the worst rho (to 1e-12)."""
    ties = getattr(lvl, "worst_ties", 1)
    return f"; {ties} sets tie" if ties > 1 else ""


def _percent(ratio: float) -> str:
    """A ratio as a percentage with enough digits to show a small one."""
    if not np.isfinite(ratio):
        return "-"
    return f"{100 * ratio:.2f} %" if ratio >= 1e-3 or ratio == 0 else f"{100 * ratio:.2g} %"


def _level_table(report: Report, lvl: Any, top: int) -> Any:
    """The table of one level f, worst first (``top`` rows; 0 = all)."""
    from rich.table import Table

    from fault_tolerance.core.analysis import reduced_sigma_min

    table = Table(title=for_stdout(level_head(report, lvl)), title_justify="left",
                  show_edge=False)
    table.add_column("#", justify="right")
    table.add_column("failed " + ("joint" if lvl.f == 1 else "joints"))
    best = _unattainable(report, lvl)
    ref = lvl.bound if best is None else best
    for col in ("ρ", "ρ / bound" if best is None else "ρ / optimum", "ρ^(1/m)",
                "σ_min after / before"):
        table.add_column(for_stdout(col), justify="right")
    order = lvl.order()
    shown = order if top <= 0 else order[:top]
    for rank, k in enumerate(shown, start=1):
        rho = float(lvl.rho[k])
        ratio = f"{rho / ref:.3f}" if ref > 0 else "-"
        # rho = 0 (the reporting rule) is a rank-deficient reduced Jacobian: sigma_min 0, as
        # in the level's line, not an SVD's rounding noise (1e-14 %)
        smin = 0.0 if rho == 0.0 else (
            reduced_sigma_min(report.jacobian, lvl.subsets[k]) / report.sigma_min)
        table.add_row(str(rank), markup_safe(", ".join(lvl.names(k))), f"{rho:.4f}", ratio,
                      f"{100 * rho ** (1 / report.m):.1f} %", _percent(smin),
                      style="red" if rho <= 1e-9 else None)
    if len(shown) < len(order):
        table.add_row("", f"... {len(order) - len(shown)} more (--top 0 shows all)", "", "", "",
                      "")
    return table


def run(args: argparse.Namespace) -> int:
    """Run ``analyze``."""
    check_failure_args(args)
    check_degrees(args, {"--q Q1,...,Qn": args.q})
    if args.top < 0:
        raise InputError(f"--top must be >= 0 (0: every row), got {args.top}")
    outputs = OutputBatch([("--plot", args.plot, FIGURE_SUFFIXES)])
    mech = load_from_args(args, geometry=False)
    if args.exclude_failures is not None:  # joints that cannot fail, applied to the robot
        mech = failure_model_from_args(mech, args).apply(mech)
    q = q_from_args(mech, args)
    report = analyze_mechanism(mech, q, max_failures=args.max_failures,
                               tolerance=args.tolerance)
    accuracy = report.accuracy_warning()
    if accuracy:
        warn(accuracy)
    failures = failure_report_from_args(mech, q, report, args) if wants_failure_models(
        args) else None
    if "--plot" in outputs:
        from fault_tolerance.plots.analysis import report_figure

        if failures is not None:
            from fault_tolerance.plots.failures import failure_figure

            figure = failure_figure(failures, title=plain_title(mech.name))
        else:
            figure = report_figure(report, title=plain_title(mech.name))
        outputs.figure("--plot", figure)
    outputs.commit()  # renamed into place once stdout has taken the output (main)
    structural = _structural(mech, report)
    if args.json:
        analyzed = failure_report(report) if failures is None else failures
        # the per-subset indices are streamed (800,000 of them at n = 40, K = 5)
        doc = analyzed.to_document(mech, q, indices=False)
        doc["structural_zeros"] = None if structural is None else structural.to_dict()
        print_document(doc, analyzed.json_levels)
    else:
        print_report(mech, q, report, top=args.top, failures=failures)
        if structural is not None:
            notes = [structural.describe(f) for f in range(1, min(report.r,
                                                                  len(report.levels)) + 1)]
            for note in filter(None, notes):
                console().print(markup_safe(note))
    return 0


def _structural(mech: Any, report: Report) -> Any:
    """The structural zero sets of the analyzed levels (None without kinematics)."""
    if not mech.has_kinematics:
        return None
    from fault_tolerance.failures.zero_sets import structural_zeros

    return structural_zeros(mech, len(report.levels))
