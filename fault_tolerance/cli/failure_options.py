"""The failure-model option group and its text output.

``--failure-mode``, ``--failure-probability``, ``--rho-min`` and ``--exclude-failures``
(:func:`add_failure_arguments`) -> one :class:`~fault_tolerance.failures.model.FailureModel`
(:func:`failure_model_from_args`), so that every command that offers them (analyze, map,
search) shares one parser, one set of checks in flag terms and one printer;
``--failure-probability`` of path and ftw is parsed by the same
:func:`probabilities_from_args`.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from fault_tolerance.cli.common import add_vector_option, number, parse_vector, warn
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.core.analysis import Report
from fault_tolerance.errors import InputError, ModelError, undecodable
from fault_tolerance.failures import RHO_MIN_FRACTION, FailureReport, failure_report
from fault_tolerance.failures.model import FailureMode, FailureModel
from fault_tolerance.failures.probabilities import single_failure_weights
from fault_tolerance.robot.loaders.table import is_number

#: The --failure-mode help of the commands that show the modes side by side (analyze, map).
MODE_HELP = ("locked joints (default, the paper), free-swinging joints (zero torque, driven by "
             "the inertia coupling; needs a URDF robot), or both side by side")
#: The --failure-probability help of the commands that weigh every failure set by it.
PROBABILITY_HELP = ("independent failure probability of each joint over a mission, in [0, 1] "
                    "(comma separated, one for every joint, or a file of numbers or 'joint,p' "
                    "lines)")


def add_failure_arguments(parser: argparse.ArgumentParser, rho_min: bool = True,
                          mode_help: str = MODE_HELP,
                          probability_help: str = PROBABILITY_HELP) -> None:
    """Add --failure-mode, --failure-probability and (unless ``rho_min`` is False) --rho-min.

    ``mode_help`` and ``probability_help``: the command's sentence on what they do there.
    """
    parser.add_argument("--failure-mode", choices=FailureMode.names(),
                        default=FailureMode.LOCKED.value, help=mode_help)
    add_exclude_argument(parser)
    add_vector_option(parser, "--failure-probability", metavar="P1,...,Pn|FILE",
                      help=probability_help)
    if not rho_min:
        return
    parser.add_argument(
        "--rho-min", type=number, metavar="RHO",
        help="threshold for the probability of keeping rho >= RHO (default "
        f"{RHO_MIN_FRACTION:g} x the bound (9) of each f)",
    )


def add_exclude_argument(parser: argparse.ArgumentParser) -> None:
    """Add --exclude-failures NAMES (joints that cannot fail)."""
    parser.add_argument(
        "--exclude-failures", metavar="JOINTS",
        help="comma-separated joints (names or numbers 1..n) that cannot fail (a brake, a "
        "joint assumed reliable): every worst case is over the failed sets without them")


def excluded_from_args(args: argparse.Namespace, names: Sequence[str] | None = None
                       ) -> tuple[str, ...]:
    """The joint names of --exclude-failures (empty without it).

    With ``names`` (the robot's joints), a joint number 1..n is turned into its name
    (:func:`~fault_tolerance.cli.common.joint_name`) and an unknown joint refused.
    """
    from fault_tolerance.cli.common import joint_names, parse_names

    text = getattr(args, "exclude_failures", None)
    if text is None:
        return ()
    try:
        given = tuple(parse_names(text) or ())
    except InputError:
        raise InputError("--exclude-failures is empty; give comma-separated joint names") \
            from None
    return given if names is None else joint_names(given, names, "--exclude-failures")


def failure_model_from_args(mech: Any, args: argparse.Namespace,
                            single: bool = False) -> FailureModel:
    """The :class:`FailureModel` of the failure options, checked against ``mech`` now.

    Free and both need link inertias; the probabilities are parsed (numbers or a file) and
    checked per joint; ``single``: the command weighs single failures, so P(exactly one
    failure) must be > 0. --rho-min counts with probabilities only (:func:`check_failure_args`
    warns otherwise). The errors name the flags.
    """
    mode = FailureMode.parse(args.failure_mode)
    p = probabilities_from_args(mech, args.failure_probability)
    if mode.free:
        try:
            mech.mass_matrix(mech.q0)
        except ModelError as e:
            raise inertia_error(mech, mode, e) from e
    if p is not None and single:
        try:
            single_failure_weights(p, mech.n, mech.joint_names)
        except InputError as e:
            raise InputError(f"--failure-probability: {e}") from e
    rho_min = getattr(args, "rho_min", None) if p is not None else None
    model = FailureModel(mode, None if p is None else tuple(p), rho_min,
                         excluded_from_args(args, mech.joint_names))
    if model.cannot_fail:
        model.check(mech, getattr(args, "max_failures", None))
    return model


def probabilities_from_args(mech: Any, text: str | None) -> np.ndarray | None:
    """Parse --failure-probability: numbers, or a file of numbers or 'joint,p' lines.

    The one parser of the option (analyze, map, search, path, ftw): one number per joint,
    or one number for every joint, comma separated or in a file; each in [0, 1]
    (:func:`~fault_tolerance.failures.probabilities.check_probabilities`). Returns (n,).
    """
    if text is None:
        return None
    if os.path.isfile(text):
        return _checked(mech, _read_probability_file(mech, text))
    if os.path.isdir(text):
        raise InputError(f"--failure-probability {text!r} is a directory; give a file of "
                         "numbers or 'joint,p' lines, or comma-separated numbers")
    try:
        values = [float(part) for part in text.replace(",", " ").split()]
    except ValueError:
        values = []
    if not values or os.sep in text:
        raise InputError(f"--failure-probability {text!r} is neither an existing file nor "
                         f"comma-separated numbers (one per joint: {', '.join(mech.joint_names)}"
                         "; or one for every joint)")
    return _checked(mech, parse_vector_allowing_nan(text))


def parse_vector_allowing_nan(text: str) -> np.ndarray:
    """Comma-separated numbers (NaN and inf parse: the range check names them)."""
    fields = text.split(",")
    if len(fields) > 1 and any(not field.strip() for field in fields):
        return parse_vector(text, "--failure-probability")  # its empty-value message
    return np.array([float(part) for part in text.replace(",", " ").split()])


def _checked(mech: Any, p: np.ndarray) -> np.ndarray:
    """Probabilities in [0, 1], one per joint, with the error in flag terms."""
    from fault_tolerance.failures import check_probabilities

    try:
        return check_probabilities(p, mech.n, mech.joint_names, one_for_all=True)
    except InputError as e:
        raise InputError(f"--failure-probability: {e}") from e


def inertia_error(mech: Any, mode: str | FailureMode, error: Exception) -> InputError:
    """The CLI error for ``--failure-mode free|both`` on a source without inertias."""
    if mech.model is None or "no link masses" in str(error):
        kind = {"dh": "a DH table without mass columns", "struts": "a strut table",
                "jacobian": "a Jacobian matrix"}.get(mech.source, f"a {mech.source} source")
        fix = ("add mass, com_x, com_y, com_z and inertia_xx .. inertia_zz columns to the "
               "table, or use a URDF robot (e.g. panda)" if mech.source == "dh"
               else "use a URDF robot (e.g. panda) or a DH table with mass columns")
        return InputError(f"--failure-mode {FailureMode.parse(mode).value} needs link masses "
                          f"and inertias, and {mech.name} is {kind}; {fix}")
    return InputError(f"--failure-mode {FailureMode.parse(mode).value}: {error}")


#: Largest --failure-probability file read (one value per joint fits in far less).
MAX_FILE_BYTES = 1 << 20


def _read_probability_file(mech: Any, path: str) -> np.ndarray:
    """The probabilities of a file: numbers, or 'joint,p' lines under an optional header.

    A byte-order mark (a spreadsheet's UTF-8) is dropped, and so is a first line of names
    alone, none of them a joint (a header such as ``joint,p``).
    """
    lines = []
    try:
        with open(path, encoding="utf-8-sig") as fh:
            text = fh.read(MAX_FILE_BYTES + 1)
    except UnicodeDecodeError as e:
        raise InputError(f"--failure-probability file {path!r} is not UTF-8 text "
                         f"({undecodable(e)}); give numbers or 'joint,p' lines") from e
    if len(text) > MAX_FILE_BYTES:
        raise InputError(f"--failure-probability file {path!r} is larger than "
                         f"{MAX_FILE_BYTES:,} characters; it holds one value per joint")
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if line:
            lines.append([p.strip() for p in line.replace(";", ",").split(",") if p.strip()])
    if lines and lines[0][0] not in mech.joint_names and not any(
            is_number(word) for cell in lines[0] for word in cell.split()):
        lines = lines[1:]  # a header (joint,p), not a joint's line nor numbers
    if not lines:
        raise InputError(f"--failure-probability file {path} has no values; give one number "
                         "per joint, or 'joint,p' lines")
    named = [row for row in lines if len(row) == 2 and not is_number(row[0])]
    if not named:
        try:
            return parse_vector_allowing_nan(" ".join(" ".join(row) for row in lines))
        except ValueError as e:
            raise InputError(f"--failure-probability file {path} must hold numbers or "
                             "'joint,p' lines") from e
    if len(named) != len(lines):
        raise InputError(f"--failure-probability file {path}: mix 'joint,p' lines and numbers")
    values: dict[str, float] = {}
    for name, value in named:
        if name not in mech.joint_names:
            raise InputError(f"--failure-probability file {path}: unknown joint {name!r}; "
                             f"valid joints: {', '.join(mech.joint_names)}")
        if not is_number(value):
            raise InputError(f"--failure-probability file {path}: {value!r} for {name} "
                             "is not a number")
        if name in values:
            raise InputError(f"--failure-probability file {path}: joint {name!r} is named "
                             f"twice ({values[name]:g} and {float(value):g}); give each "
                             "joint once")
        values[name] = float(value)
    missing = [name for name in mech.joint_names if name not in values]
    if missing:
        raise InputError(f"--failure-probability file {path}: no probability for "
                         f"{', '.join(missing)}")
    return np.array([values[name] for name in mech.joint_names])


def wants_failure_models(args: argparse.Namespace) -> bool:
    """True when any failure-model option differs from the paper's default."""
    return (FailureMode.parse(args.failure_mode) is not FailureMode.LOCKED
            or args.failure_probability is not None
            or getattr(args, "rho_min", None) is not None)


def print_map_failures(console: Any, summary: Any) -> None:
    """The map's failure-model series (distribution over the samples) and free criticality."""
    from rich.table import Table

    if summary is None:
        return
    table = Table(title=f"failure models over the sampled joint space ({summary.failure_mode})",
                  title_justify="left", show_edge=False)
    for col in ("series", "min", "q05", "median", "mean", "q95", "max"):
        table.add_column(col, justify="left" if col == "series" else "right")
    for s in summary.series:
        q = dict(zip((0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99), s.quantiles, strict=True))
        table.add_row(s.name, f"{s.min:.4f}", f"{q[0.05]:.4f}", f"{q[0.5]:.4f}",
                      f"{s.mean:.4f}", f"{q[0.95]:.4f}", f"{s.max:.4f}")
    console.print(table)
    if summary.rho_min is not None:
        console.print("keep_*: P(ρ ≥ ρ_min over the mission, more than K failures counted as lost) "
                      "with ρ_min = " + ", ".join(f"{t:.4f} (f = {f})" for f, t in
                                                   enumerate(summary.rho_min, start=1)))
    if summary.free_critical_fraction is not None:
        crit = ", ".join(f"{markup_safe(name)} {100 * c:.2f} %" for name, c in
                         zip(summary.joint_names, summary.free_critical_fraction, strict=True)
                         if c > 0)
        console.print(f"free-swinging critical (ρ = 0 when it swings alone): {crit or 'none'}")
        if summary.free_excluded_joints:
            console.print("free_worst_kept leaves out "
                          + ", ".join(map(markup_safe, summary.free_excluded_joints))
                          + " (free-swinging ρ = 0 at every pilot configuration)")


def check_failure_args(args: argparse.Namespace) -> None:
    """Reject bad values before any work."""
    if args.rho_min is not None and not (np.isfinite(args.rho_min) and 0 <= args.rho_min <= 1):
        raise InputError(f"--rho-min must be a number in [0, 1] (rho is at most 1), "
                         f"got {args.rho_min}")
    if args.rho_min is not None and args.failure_probability is None:
        warn("--rho-min only changes the --failure-probability summaries; it has no effect "
             "without --failure-probability")


def failure_report_from_args(mech: Any, q: np.ndarray, locked: Report,
                             args: argparse.Namespace) -> FailureReport:
    """The :class:`FailureReport` that the options ask for (the locked one by default)."""
    model = failure_model_from_args(mech, args)
    M = None
    if model.mode.free:
        try:
            M = mech.mass_matrix(q)
        except ModelError as e:
            raise inertia_error(mech, model.mode, e) from e
    try:
        fr = failure_report(locked, mass_matrix=M, failure_mode=model.mode,
                            probabilities=model.probabilities,
                            rho_min=None if model.probabilities is None else args.rho_min)
    except InputError as e:
        if model.probabilities is not None and "probabilit" in str(e):
            raise InputError(f"--failure-probability: {e}") from e
        raise
    if fr.free is None or not fr.free_critical_joints:
        return fr
    import dataclasses

    from fault_tolerance.failures.structural import reason
    from fault_tolerance.sampling.box import joint_box

    joints = model.excluded(mech, joint_box(mech))
    return dataclasses.replace(fr, structural_joints=tuple(mech.joint_names[i] for i in joints),
                               structural_reason=reason(mech, joints))


def print_failure_sections(console: Any, fr: FailureReport, top: int = 12) -> None:
    """Free-swinging tables (mode free: alone; both: next to locked) and probabilities."""
    if fr.free is not None:
        for lvl in fr.free:
            _print_free_level(console, fr, lvl, top)
        console.print(f"[bold]free-swinging:[/bold] {fr.free_verdict()}")
        if fr.structural_reason:
            console.print(markup_safe(fr.structural_reason))
    models = (("locked", fr.locked_probabilities), ("free-swinging", fr.free_probabilities))
    for label, pr in models:
        if pr is not None:
            _print_probabilities(console, label, pr)


def _print_free_level(console: Any, fr: FailureReport, lvl: Any, top: int) -> None:
    """The free-swinging table of one level f (beside the locked rho in mode both)."""
    from rich.table import Table

    locked = fr.locked
    both = fr.failure_mode is FailureMode.BOTH
    llvl = locked.level(lvl.f)
    if lvl.f > locked.r:
        console.print(f"free-swinging f = {lvl.f}: every ρ = 0 (f > r = {locked.r}: "
                      f"fewer working joints than task dimensions)")
        return
    head = (f"free-swinging f = {lvl.f}: worst ρ = {lvl.worst:.4f} "
            f"({', '.join(lvl.worst_joints)}), mean {lvl.mean:.4f}"
            + (f"; locked worst {llvl.worst:.4f}, mean {llvl.mean:.4f}" if both else "")
            + f" (locked bound (9) {lvl.bound:.4f})")
    table = Table(title=head, title_justify="left", show_edge=False)
    table.add_column("#", justify="right")
    table.add_column("failed " + ("joint" if lvl.f == 1 else "joints"))
    if both:
        table.add_column("ρ locked", justify="right")
    table.add_column("ρ free", justify="right")
    if both:
        table.add_column("free / locked", justify="right")
    order = lvl.order()
    shown = order if top <= 0 else order[:top]
    for rank, k in enumerate(shown, start=1):
        rf, rl = float(lvl.rho[k]), float(llvl.rho[k])
        row = [str(rank), markup_safe(", ".join(lvl.names(k)))]
        if both:
            row.append(f"{rl:.4f}")
        row.append(f"{rf:.4f}")
        if both:
            row.append(f"{rf / rl:.3f}" if rl > 0 else "-")
        table.add_row(*row, style="red" if rf <= 1e-9 else None)
    if len(shown) < len(order):
        table.add_row("", f"... {len(order) - len(shown)} more (--top 0 shows all)",
                      *[""] * (3 if both else 1))
    console.print(table)


def _print_probabilities(console: Any, label: str, pr: Any) -> None:
    """The failure-probability table, the mission summary and the joint importance."""
    from rich.table import Table

    table = Table(title=f"failure probabilities ({label}): P(no failure) = "
                  f"{pr.none_probability:.4g}, P(more than K = {len(pr.levels)}) = "
                  f"{pr.beyond_probability:.3g}", title_justify="left", show_edge=False)
    for col in ("f", "P(exactly f)", "E[ρ | f]", "ρ_min", "P(f, ρ ≥ ρ_min)"):
        table.add_column(col, justify="right")
    for lvl in pr.levels:
        e = "-" if np.isnan(lvl.expected_rho) else f"{lvl.expected_rho:.4f}"
        table.add_row(str(lvl.f), f"{lvl.probability:.4g}", e, f"{lvl.rho_min:.4f}",
                      f"{lvl.kept_probability:.4g}")
    console.print(table)
    console.print(f"P(ρ ≥ ρ_min over the mission) = {pr.keep_probability:.6g} (more than "
                  f"K failures count as lost); E[ρ] = {pr.expected_rho:.6g}")
    imp = Table(title=f"joint importance ({label}): drop in E[ρ] if p_i doubles",
                title_justify="left", show_edge=False)
    for col in ("joint", "p", "drop in E[ρ]", "dE/dp"):
        imp.add_column(col, justify="right" if col != "joint" else "left")
    for i in np.argsort(-pr.importance, kind="stable"):
        imp.add_row(markup_safe(pr.joint_names[i]), f"{pr.probabilities[i]:.4g}",
                    f"{pr.importance[i]:.4g}", f"{pr.gradient[i]:.4g}")
    console.print(imp)
