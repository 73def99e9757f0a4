"""``fault-tolerance rank``: the n! robots of one optimal Jacobian, ranked by global measures."""

from __future__ import annotations

import argparse
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

from fault_tolerance.cli.common import console, count, number, print_document
from fault_tolerance.cli.failure_options import excluded_from_args
from fault_tolerance.cli.options import add_engine_arguments, engine_options
from fault_tolerance.cli.progress import add_progress_argument, progress_display
from fault_tolerance.errors import InputError
from fault_tolerance.io.files import (
    check_distinct,
    check_output_path,
    make_output_directory,
    same_file_key,
    save_figure,
    write_text,
)
from fault_tolerance.ranking.settings import DEFAULT_PARETO, DEFAULT_SCORE, RankSettings

EPILOG = """examples:
  fault-tolerance rank eq11-jacobian --orders all --samples 2000 --workers 2 --out rank7.csv
  fault-tolerance rank --n 7 --orders 120 --samples 200 --plot front.png --top 5
  fault-tolerance rank design7.json --signs --json
  fault-tolerance rank eq26-jacobian --orders 50 --failures 2 --dh-out-dir best8/
  fault-tolerance rank eq11-jacobian --orders 120 --view-index 0 --html cand0.html
  fault-tolerance view best8/rank01-cand0004.csv --html best.html   # the best one above

SOURCE is an optimal line Jacobian: a design result (*.json from 'design --json'), a
Jacobian CSV, a built-in (eq11-jacobian, eq26-jacobian), or a spatial serial arm (its
joint axes at q = 0, e.g. table2-7r); --n N designs one inline. Candidate k turns joint
j about column order[j]; indices are stable for given --orders/--seed/--signs.
"""


def register(sub: Any) -> None:
    """Add the ``rank`` subcommand."""
    p = sub.add_parser(
        "rank",
        help="rank the robots realizing the column orders of an optimal Jacobian",
        description="Realize every column order (and, with --signs, sign pattern) of an "
        "optimal Jacobian as a standard DH arm, check that each keeps the design's rho at "
        "q = 0, and measure each over the same joint-space samples: pre- and post-failure "
        "dexterity, worst-case rho per f <= K, singular fraction. Sorts by a score and "
        "gives the Pareto front of (pre-failure, post-failure) dexterity.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("source", nargs="?", metavar="SOURCE",
                   help="design JSON, Jacobian CSV, built-in Jacobian or serial arm")
    p.add_argument("--n", type=count, metavar="N", help="design an optimal N-joint robot inline")
    p.add_argument("--orders", default="all", metavar="all|N",
                   help="all n! column orders (default) or N seeded random ones")
    p.add_argument("--signs", action="store_true",
                   help="also the 2^(n-1) column sign patterns (provably equivalent: removed)")
    p.add_argument("--no-dedupe", action="store_true",
                   help="keep candidates that are provably equivalent to an earlier one")
    p.add_argument("--samples", type=count, default=2000, metavar="S",
                   help="joint-space samples per candidate (default 2000)")
    p.add_argument("--failures", dest="max_failures", type=count, default=1, metavar="K",
                   help="worst-case rho for f = 1..K (default 1)")
    p.add_argument("--seed", type=count, default=0, help="seed of samples and orders (default 0)")
    p.add_argument("--exclude-failures", metavar="JOINTS",
                   help="comma-separated joints that cannot fail, joint1..jointN: jointC "
                   "turns about column C of the Jacobian in every candidate (its name in "
                   "the --dh-out-dir tables)")
    add_engine_arguments(p)
    add_progress_argument(p)
    p.add_argument("--score", default=None, metavar="MEASURE",
                   help=f"measure to sort by (default {DEFAULT_SCORE}; a w- or rho-based "
                   "measure ranks each reversed pair as one group)")
    p.add_argument("--pareto", default=None, metavar="X,Y",
                   help=f"two measures of the Pareto front (default {','.join(DEFAULT_PARETO)})")
    p.add_argument("--tip-length", type=number, default=0.0, metavar="L",
                   help="tip offset along the last axis of every arm, m (default 0)")
    p.add_argument("--out", metavar="FILE", help="write all candidates (.csv or .parquet)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="FILE.png", help="save the Pareto plot")
    p.add_argument("--top", type=count, default=10, metavar="T",
                   help="candidates printed, labelled and written by --dh-out-dir (default 10)")
    p.add_argument("--dh-out-dir", metavar="DIR", help="write the DH tables of the top T")
    p.add_argument("--view-index", type=count, metavar="K", help="candidate to export with --html")
    p.add_argument("--html", metavar="FILE.html", help="write candidate K's viewer page")
    p.set_defaults(func=run)


def _parse_orders(text: str) -> str | int:
    if text == "all":
        return "all"
    try:
        value = count(text)  # 1e3 as for --samples
    except argparse.ArgumentTypeError as e:
        raise InputError(f"--orders must be 'all' or a number >= 1, got {text!r}") from e
    if value < 1:
        raise InputError(f"--orders must be 'all' or a number >= 1, got {text!r}")
    return value


def _excluded(args: argparse.Namespace) -> tuple[str, ...]:
    """--exclude-failures as jointC names: a number C is jointC, the joint about column C.

    The candidates' joints are joint1..jointN (N is known once the source is), so a number
    becomes its name as every joint option's number does (1-based).
    """
    return tuple(f"joint{int(name)}" if name.isdigit() else name
                 for name in excluded_from_args(args))


def run(args: argparse.Namespace) -> int:
    """Run ``rank``."""
    from fault_tolerance.ranking.run import run_rank

    if (args.source is None) == (args.n is None):
        raise InputError("give SOURCE (a design JSON, Jacobian CSV or built-in) or --n N, "
                         "not both or neither")
    orders = _parse_orders(args.orders)
    if args.samples < 1:
        raise InputError(f"--samples must be >= 1, got {args.samples}")
    if args.top < 0:
        raise InputError(f"--top must be >= 0, got {args.top}")
    engine = engine_options(args)
    if (args.view_index is None) != (args.html is None):
        raise InputError("--view-index K and --html FILE.html go together")
    _check_outputs(args)
    settings = RankSettings(orders=orders, signs=args.signs, samples=args.samples,
                            max_failures=args.max_failures, seed=args.seed,
                            dedupe=not args.no_dedupe, tip_length=args.tip_length,
                            score=DEFAULT_SCORE if args.score is None else args.score,
                            pareto=_parse_pareto(args.pareto),
                            exclude_failures=_excluded(args))
    with progress_display("rank", enabled=not args.no_progress) as progress:
        result = run_rank(args.n if args.n is not None else args.source, settings,
                          engine=replace(engine, chunk_size=min(engine.chunk_size, args.samples)),
                          progress=progress)
        if args.view_index is not None:  # inside: a refused index prints no progress line
            result.check_index(args.view_index, "view_index")
    written = _write_outputs(args, result)
    if args.json:
        print_document(result.to_document(top=args.top, written=written))
    else:
        print_rank(result, args.top)
    return 0


def _parse_pareto(text: str | None) -> tuple[str, str]:
    """--pareto X,Y as two measure names (default :data:`DEFAULT_PARETO`; '' is refused)."""
    if text is None:
        return DEFAULT_PARETO
    pareto = [s.strip() for s in text.split(",")]
    if len(pareto) != 2:
        raise InputError(f"--pareto needs two measures X,Y, got {text!r}")
    return pareto[0], pareto[1]


def _check_outputs(args: argparse.Namespace) -> None:
    """--out, --plot, --html and --dh-out-dir: writable, with the right suffixes."""
    from fault_tolerance.io.tables import check_table_output
    from fault_tolerance.ranking.result import TABLE_SUFFIXES

    if args.out:
        check_table_output(args.out, TABLE_SUFFIXES)
    if args.plot:
        check_output_path(args.plot, (".png", ".pdf", ".svg"))
    if args.html:
        from fault_tolerance.viewer.export import check_html_path

        check_html_path(args.html)  # .html or .htm, as every --html
    files = {"--out": args.out, "--plot": args.plot, "--html": args.html}
    check_distinct(list(files.items()))
    if args.dh_out_dir:
        _check_dh_out_dir(Path(args.dh_out_dir), files)


def _write_outputs(args: argparse.Namespace, result: Any) -> list[str]:
    """Write --out, --dh-out-dir, --plot and --html (checked before the ranking); their names."""
    written = []
    if args.out:
        result.write(args.out)
        written.append(args.out)
    if args.dh_out_dir:
        make_output_directory(args.dh_out_dir)  # removed again if the command fails
        for row in result.rows(args.top):  # the table's rank (a reversed pair shares one)
            r, c = row["rank"] - 1, row["index"]
            pair = (" (a reversed pair shares its rank, by the mean of its two values)"
                    if result.grouped else "")
            path = Path(args.dh_out_dir) / dh_table_name(r, c)
            text = result.table(c).to_csv(
                name=f"{result.source}-cand{c}",
                comments=[f"rank {r + 1} of {len(result)} by {result.score_name} "
                          f"({float(result.score[c])!r}){pair}; column order "
                          f"{result.order_text(c)}"],
            )
            write_text(path, text)
            written.append(str(path))
    if args.plot:
        from fault_tolerance.plots.rank import rank_figure

        save_figure(rank_figure(result, top=min(args.top, 5)), args.plot)
        written.append(args.plot)
    if args.html:
        from fault_tolerance.viewer import view

        mech = result.mechanism(args.view_index)
        view(mech, mech.q0, html=args.html)
        written.append(args.html)
    return written


def print_rank(result: Any, top: int) -> None:
    """The top candidates as a table, then the design check and the Pareto front."""
    from rich.table import Table

    from fault_tolerance.cli.terminal import markup_safe

    out = console()
    K = result.max_failures
    cols = ["pre_smin_mean", "post_smin_mean", "pre_w_mean", "post_w_mean"] + [
        f"rho{f}_mean" for f in range(1, K + 1)]
    table = Table(title=f"rank {markup_safe(result.source)}: {len(result)} candidates "
                  f"({result.generated} generated), {result.samples} samples, "
                  f"by {result.score_name}")
    for c in ("rank", "index", "order", "twin", "pareto", *cols):
        table.add_column(c, justify="left" if c == "order" else "right")
    for row in result.rows(top):
        table.add_row(str(row["rank"]), str(row["index"]), row["order"],
                      "-" if row["twin"] < 0 else str(row["twin"]),
                      "*" if row["pareto"] else "", *(f"{row[c]:.4g}" for c in cols))
    out.print(table)
    if result.timed_out:
        out.print(f"time limit: the first {len(result):,} of the {result.requested:,} "
                  "candidates were measured (a partial ranking)")
    if result.grouped:
        out.print(f"{result.score_name} has the same distribution on an arm and its reversed "
                  "arm (twin): each pair is ranked as one, by the mean of its two values")
    if result.cannot_fail:
        out.print(f"cannot fail (--exclude-failures): {', '.join(result.cannot_fail)}")
    out.print(
        f"design point: every candidate keeps the design's rho to "
        f"{float(result.design_error.max()):.1e} (worst rho "
        + ", ".join(f"f={f + 1}: {result.design_rho[:, f].min():.6f}" for f in range(K))
        + ")"
    )
    front = [int(c) for c in result.ranking if result.pareto[c]]
    out.print(f"Pareto front ({', '.join(result.pareto_axes)}): candidates "
                  + ", ".join(f"{c} ({result.order_text(c)})" for c in front))


#: The DH tables --dh-out-dir writes: rank r + 1 and candidate index c.
DH_TABLE = re.compile(r"rank\d{2,}-cand\d{4,}\.csv")


def dh_table_name(r: int, c: int) -> str:
    """The file name of the DH table of rank ``r + 1``, candidate ``c``."""
    return f"rank{r + 1:02d}-cand{c:04d}.csv"


def _check_dh_out_dir(d: Path, others: dict[str, str | None]) -> None:
    """--dh-out-dir: an existing directory, or a new one in an existing directory; writable.

    ``others``: the other output options; one naming a file that --dh-out-dir may write
    (``rankNN-candCCCC.csv`` in it) is refused, before any work.
    """
    if d.exists() and not d.is_dir():
        raise InputError(f"--dh-out-dir {str(d)!r} exists and is not a directory")
    where = d if d.is_dir() else d.parent
    if not where.is_dir():
        raise InputError(f"--dh-out-dir {str(d)!r}: its parent directory {str(where)!r} does "
                         "not exist (only the last directory is created)")
    try:  # a probe file: the message names the directory asked for, not the probe
        check_output_path(where / "rank01-cand0000.csv", (".csv",))
    except InputError as e:
        raise InputError(f"--dh-out-dir {str(d)!r} cannot be written"
                         + ("" if where == d else f" (it would be made in {str(where)!r})")
                         + f": {str(e).split(': ', 1)[-1]}") from e
    for flag, path in others.items():
        if path and same_file_key(Path(path)) == same_file_key(d):
            raise InputError(f"{flag} and --dh-out-dir name the same path {str(d)!r}; give "
                             "--dh-out-dir a directory of its own")
        if path and same_file_key(Path(path).parent) == same_file_key(d) \
                and DH_TABLE.fullmatch(Path(path).name):
            raise InputError(f"{flag} {path!r} is in --dh-out-dir {str(d)!r} under a DH "
                             "table's name (rankNN-candCCCC.csv), which it may replace; give "
                             f"{flag} another name")
