"""``fault-tolerance analyze``: the locked-joint failure analysis at one configuration."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from fault_tolerance.cli.common import (
    add_length_scale_argument,
    add_q_arguments,
    add_source_arguments,
    console,
    count,
    load_from_args,
    number,
    print_document,
    q_from_args,
)
from fault_tolerance.cli.failure_options import (
    add_failure_arguments,
    check_failure_args,
    failure_report_from_args,
    print_failure_sections,
    wants_failure_models,
)
from fault_tolerance.cli.terminal import for_stdout, markup_safe, plain_title, visible
from fault_tolerance.core.analysis import Report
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
        "the identity (8), speed retained.",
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


def print_report(mech: Any, q: np.ndarray, report: Report, top: int = 12,
                 failures: Any = None) -> None:
    """Rich tables per f, worst first, with the bound and a verdict line.

    With a :class:`~fault_tolerance.failures.FailureReport` also the free-swinging tables
    (instead of the locked ones in mode free) and the failure probabilities.
    """
    from rich.table import Table

    out = console()
    out.print(f"[bold]{markup_safe(mech.describe())}[/bold]")
    out.print(visible(mech.describe_chain()), markup=False)
    if mech.has_kinematics:
        out.print("q = [" + ", ".join(f"{v:.4f}" for v in q) + "]")
    out.print(f"manipulability w(J) = {report.manipulability:.6g}")
    if failures is not None and failures.failure_mode is FailureMode.FREE:
        print_failure_sections(out, failures, top)
        return
    for lvl in report.levels:
        if lvl.f > report.r:
            out.print(for_stdout(
                f"f = {lvl.f}: every ρ = 0 (f > r = {report.r}: any {lvl.f} failed "
                f"joints lose full motion; {len(lvl.rho)} combinations)"))
            continue
        head = (
            f"f = {lvl.f}: worst ρ = {lvl.worst:.4f} "
            f"({markup_safe(', '.join(lvl.worst_joints))}), "
            f"mean {lvl.mean:.4f}, bound (9) {lvl.bound:.4f}, "
            f"Σρ² = {lvl.sum_squares:.6f} (eq. 8: C({report.r},{lvl.f}) = "
            f"{lvl.expected_sum_squares}), speed retained {100 * lvl.speed_retained:.2f} %, "
            f"σ_min of worst reduced J = {lvl.min_singular_value:.4g}"
        )
        table = Table(title=for_stdout(head), title_justify="left", show_edge=False)
        table.add_column("#", justify="right")
        table.add_column("failed " + ("joint" if lvl.f == 1 else "joints"))
        table.add_column(for_stdout("ρ"), justify="right")
        table.add_column(for_stdout("ρ / bound"), justify="right")
        table.add_column("speed retained", justify="right")
        order = lvl.order()
        shown = order if top <= 0 else order[:top]
        m = report.m
        for rank, k in enumerate(shown, start=1):
            rho = float(lvl.rho[k])
            ratio = f"{rho / lvl.bound:.3f}" if lvl.bound > 0 else "-"
            style = "red" if rho <= 1e-9 else None
            table.add_row(str(rank), markup_safe(", ".join(lvl.names(k))), f"{rho:.4f}", ratio,
                          f"{100 * rho ** (1 / m):.1f} %", style=style)
        if len(shown) < len(order):
            table.add_row("", f"... {len(order) - len(shown)} more (--top 0 shows all)", "", "", "")
        out.print(table)
    out.print(f"[bold]verdict:[/bold] {markup_safe(report.verdict())}")
    if failures is not None:
        print_failure_sections(out, failures, top)


def run(args: argparse.Namespace) -> int:
    """Run ``analyze``."""
    check_failure_args(args)
    outputs = OutputBatch([("--plot", args.plot, FIGURE_SUFFIXES)])
    mech = load_from_args(args, geometry=False)
    q = q_from_args(mech, args)
    report = analyze_mechanism(mech, q, max_failures=args.max_failures,
                               tolerance=args.tolerance)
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
    if args.json:
        analyzed = failure_report(report) if failures is None else failures
        # the per-subset indices are streamed (800,000 of them at n = 40, K = 5)
        print_document(analyzed.to_document(mech, q, indices=False), analyzed.json_levels)
    else:
        print_report(mech, q, report, top=args.top, failures=failures)
    return 0
