"""Argument helpers shared by the subcommands: the robot source group, vectors, output.

The robot source group: :func:`add_source_arguments` (and :func:`add_length_scale_argument`)
-> :func:`robot_spec` / :func:`load_from_args`. The other shared groups are in
:mod:`fault_tolerance.cli.options`.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from fault_tolerance.errors import InputError
from fault_tolerance.robot.spec import RobotSpec

#: Options whose value may start with "-" (a negative first number): main() rewrites
#: ``--q -0.5,1`` into ``--q=-0.5,1`` before argparse sees it.
VECTOR_OPTIONS: set[str] = set()


class UsageError(InputError):
    """Bad command-line usage (raised instead of argparse's exit)."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser that raises :class:`UsageError` instead of printing usage and exiting.

    Abbreviations are off (``search --q`` must not silently mean ``--quiet``).
    """

    def __init__(self, *args: Any, **kwargs: Any):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:  # noqa: D102
        raise UsageError(f"{message}{choice_hint(message)} (see '{self.prog} --help')")

    def _print_message(self, message: str, file: Any = None) -> None:
        # argparse drops a failed write; here a stdout that cannot take --help raises
        if message:
            (file or sys.stderr).write(message)

    def exit(self, status: int = 0, message: str | None = None) -> NoReturn:  # noqa: D102
        if message:
            self._print_message(message, sys.stderr)
        flush_stdout()  # --help on a full device or a closed pipe is an error, not exit 0
        raise SystemExit(status)


_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)$")


def choice_hint(message: str) -> str:
    """``"; did you mean 'x'?"`` for argparse's ``invalid choice`` message (else "")."""
    from fault_tolerance.errors import did_you_mean

    m = _CHOICE.search(message)
    if not m:
        return ""
    return did_you_mean(m.group(1), re.findall(r"'([^']*)'", m.group(2)) or
                        [c.strip() for c in m.group(2).split(",")])


def option_hint(parser: argparse.ArgumentParser, extras: list[str]) -> str:
    """``"; did you mean '--x'?"`` for the first unknown ``--option`` of ``extras`` (else "")."""
    from fault_tolerance.errors import did_you_mean

    options = [s for a in parser._actions for s in a.option_strings if s.startswith("--")]
    for word in extras:
        if word.startswith("--"):
            hint = did_you_mean(word.split("=", 1)[0], options)
            if hint:
                return hint
    return ""


def flag_names(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Python parameter name (the option's ``dest``) -> its flag, for error messages."""
    out = {}
    for action in parser._actions:
        longs = [s for s in action.option_strings if s.startswith("--")]
        if longs and action.dest not in ("help",):
            out[action.dest] = longs[0]
    return out


#: Digits a count may have (Python's own limit on converting text to int is 4,300).
MAX_DIGITS = 4000


def shown(text: str, width: int = 40) -> str:
    """``repr(text)``, or its start and its length when it is longer than ``width``."""
    if len(text) <= width:
        return repr(text)
    return f"{text[:width // 2]!r}... ({len(text):,} characters)"


def count(text: str) -> int:
    """Parse a count: an integer, also written as ``1e9`` (exactly: ``1e30`` is 10^30).

    Fractions are refused, and so are counts of more than :data:`MAX_DIGITS` digits.
    """
    from decimal import Decimal, InvalidOperation

    try:
        value = Decimal(text.strip().replace("_", ""))
    except InvalidOperation:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {shown(text)}") from None
    if not value.is_finite() or value != value.to_integral_value():
        raise argparse.ArgumentTypeError(f"expected a whole number, got {shown(text)}")
    if value.adjusted() >= MAX_DIGITS:
        raise argparse.ArgumentTypeError(
            f"the number {shown(text)} has more than {MAX_DIGITS:,} digits")
    return int(value)


def check_degrees(args: argparse.Namespace, converted: dict[str, Any]) -> None:
    """Refuse ``--degrees`` when none of the values it converts is given.

    ``converted``: each option it converts (its usage, ``"--q Q1,...,Qn"``) and its value
    (None: not given). Alone, ``--degrees`` would be dropped without a word (every default
    is in radians): map --optimize and compare (--orientation), analyze and view (--q), ftw
    (--artificial, --limits, --locked, --orientation).

    Raises:
        InputError: ``args.degrees`` set and every value None.
    """
    if not args.degrees or any(v is not None for v in converted.values()):
        return
    usages = list(converted)
    if len(usages) == 1:
        flag = usages[0].split()[0]
        raise InputError(f"--degrees applies to {flag}; give {usages[0]} or drop --degrees")
    flags = [u.split()[0] for u in usages]
    raise InputError(f"--degrees applies to {', '.join(flags[:-1])} or {flags[-1]}; give one "
                     "of them or drop --degrees")


def check_orientation_degrees(args: argparse.Namespace) -> None:
    """Refuse ``--degrees`` without ``--orientation``, the one value it converts.

    map --optimize and compare: ``--degrees`` means "--orientation in degrees"
    (:func:`check_degrees`).
    """
    check_degrees(args, {"--orientation R,P,Y": args.orientation})


def require(checks: Sequence[tuple[bool, str]]) -> None:
    """Raise :class:`InputError` with the message of the first ``(ok, message)`` not ok."""
    for ok, message in checks:
        if not ok:
            raise InputError(message)


def number(text: str) -> float:
    """Parse a real number (range checks are the library's)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {shown(text)}") from None


def print_document(document: dict, levels: Any = None) -> None:
    """Print a command's document (a result's ``to_document()``) as one JSON line on stdout.

    ``levels``: the subset levels whose ``indices`` are streamed (see
    :func:`fault_tolerance.io.documents.write_json`).
    """
    from fault_tolerance.io.documents import write_json

    write_json(document, sys.stdout, levels)


def flush_stdout() -> None:
    """Write out everything printed on stdout; raises OSError when stdout cannot take it.

    A regular file is also synced (a full disk may accept a write and fail later).
    """
    import os
    import stat

    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a test capture, or closed
        return
    if stat.S_ISREG(os.fstat(fd).st_mode):
        os.fsync(fd)


def finish_outputs() -> None:
    """Flush stdout, then rename the command's staged output files into place.

    main() calls it when a command has returned; a command that then blocks (``search
    --view`` serving the page) calls it before. stdout that cannot take the output (a closed
    pipe, a full device) raises here, before any file is replaced: every output file of the
    command is written only when all of its output could be.
    """
    from fault_tolerance.io.files import pending_outputs

    flush_stdout()
    pending = pending_outputs()
    if pending is not None:
        for name in pending.commit():
            info(f"wrote {name}")


def console(stderr: bool = False) -> Any:
    """A rich console on stdout (or stderr) that keeps long lines whole.

    A closed pipe raises BrokenPipeError (main() reports it) instead of rich's exit(1).
    """
    from rich.console import Console

    from fault_tolerance.cli.terminal import ASCII_NAMES, for_stream

    stream = sys.stderr if stderr else sys.stdout
    try:  # decided once: a UTF-8 stream needs no per-string check
        "".join(ASCII_NAMES).encode(getattr(stream, "encoding", None) or "ascii")
        spell_ascii = False
    except (UnicodeEncodeError, LookupError):
        spell_ascii = True

    class _Console(Console):
        def on_broken_pipe(self) -> None:
            raise BrokenPipeError

        def render_str(self, text: str, **kwargs: Any) -> Any:
            # ASCII spellings before rich measures the text: table columns stay aligned
            # on a stream that cannot encode Unicode (LANG=C)
            if spell_ascii:
                text = for_stream(text, stream)
            return super().render_str(text, **kwargs)

    out = _Console(file=stream, highlight=False, soft_wrap=True)
    if not out.is_terminal:
        out.width = max(out.width, 200)  # a pipe or a file: wide tables are not cut at 80
    return out


def add_vector_option(parser: argparse._ActionsContainer, flag: str, **kwargs: Any) -> None:
    """Add an option taking a list of numbers; a negative first value works.

    ``parser``: a parser or one of its (mutually exclusive) argument groups.
    """
    VECTOR_OPTIONS.add(flag)
    parser.add_argument(flag, **kwargs)


def add_source_arguments(parser: argparse.ArgumentParser) -> None:
    """Add SOURCE and the options that choose the robot and its analyzed chain."""
    parser.add_argument(
        "source",
        metavar="SOURCE",
        help="a built-in robot (see 'fault-tolerance robots'), an example-robot-data name, "
        "or a file: *.urdf, *.xacro (the xacro extra), a DH table, strut table or Jacobian "
        "*.csv",
    )
    parser.add_argument("--tip", metavar="FRAME", help="tip frame of a URDF arm")
    parser.add_argument(
        "--joints",
        metavar="NAMES",
        help="comma-separated joints to analyze (default: the tip chain)",
    )
    parser.add_argument(
        "--package-dir",
        dest="package_dirs",
        metavar="DIR",
        action="append",
        default=[],
        help="package directory: meshes of package:// URIs, and $(find PKG) of a xacro "
        "file (DIR/PKG, or DIR itself when it is called PKG; repeatable)",
    )
    parser.add_argument(
        "--task",
        default="spatial",
        choices=("spatial", "position", "orientation", "planar", "planar-position"),
        help="task space: spatial (6), position (3), orientation (3), planar (x, y, yaw), "
        "planar-position (x, y; an arm whose axes are all parallel to z)",
    )
    parser.add_argument(
        "--transpose", action="store_true", help="a Jacobian CSV is stored as J^T (n rows)"
    )


def add_q_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --q and --degrees."""
    add_vector_option(
        parser,
        "--q",
        metavar="Q1,...,Qn",
        help="joint values, comma separated (radians and metres; default: nominal)",
    )
    parser.add_argument("--degrees", action="store_true", help="--q angles are in degrees")


def parse_vector(text: str, what: str = "--q") -> np.ndarray:
    """Parse '0.1,-2,3' (commas and/or spaces) into a float array; reject NaN and junk."""
    parts = [p for p in text.replace(",", " ").split() if p]
    if not parts:
        raise InputError(f"{what} is empty; give comma-separated numbers")
    fields = text.split(",")
    if len(fields) > 1:
        empty = [k + 1 for k, field in enumerate(fields) if not field.strip()]
        if empty:
            raise InputError(
                f"{what} has an empty value (position {empty[0]} of {len(fields)}) in {text!r}; "
                "give one number between each pair of commas"
            )
    try:
        values = np.array([float(p) for p in parts])
    except ValueError as e:
        raise InputError(f"{what} must be comma-separated numbers, got {text!r}") from e
    if not np.all(np.isfinite(values)):
        raise InputError(f"{what} must be finite numbers, got {text!r}")
    return values


def parse_names(text: str | None) -> list[str] | None:
    """Split 'a,b,c' into names (None stays None), as ``ft.load`` splits one string."""
    from fault_tolerance.robot.loaders import name_list

    if text is None:
        return None
    names = list(name_list(text, "names"))
    if not names:
        raise InputError("a list of joint names is empty")
    return names


def joint_name(text: str, names: Sequence[str], option: str) -> str:
    """A joint of a command-line option: its name, or its 1-based number 1..n as its name.

    The one rule of every option naming joints (``--exclude-failures``, ``--failed``,
    ``--fail``, ``--standby``, ``--locked``): ``3`` is the third joint, ``joint3`` for the
    default names (the library's integers are 0-based column indices; the command line
    turns its numbers into names before calling it). A name wins over a number; other text
    is returned as given, for the library to check as a name.

    Raises:
        InputError: a number outside 1..n (the message lists the joints).
    """
    text = text.strip()
    if text in names or not text.isdigit():
        return text
    if 1 <= int(text) <= len(names):
        return names[int(text) - 1]
    raise InputError(f"{option}: joint number {shown(text)} is not in 1..{len(names)} (joints "
                     f"are numbered from 1); joints: {', '.join(names)}")


def joint_names(items: Sequence[str], names: Sequence[str], option: str) -> tuple[str, ...]:
    """:func:`joint_name` of each of ``items``."""
    return tuple(joint_name(item, names, option) for item in items)


def robot_spec(args: argparse.Namespace) -> RobotSpec:
    """The :class:`~fault_tolerance.robot.spec.RobotSpec` of the source options.

    With --length-scale (:func:`add_length_scale_argument`) when the command has it.
    """
    return RobotSpec.of(args.source, tip=args.tip, joints=parse_names(args.joints),
                        task=args.task, package_dirs=tuple(args.package_dirs),
                        transpose=args.transpose,
                        length_scale=getattr(args, "length_scale", None))


def load_from_args(args: argparse.Namespace, geometry: bool = True,
                   cached: bool = False) -> Any:
    """Load the mechanism that the source options describe.

    Meshes only with ``geometry``; ``cached``: the per-process copy that the engine's tasks
    share (:meth:`~fault_tolerance.robot.spec.RobotSpec.cached`, no meshes). The loader's
    warnings become ``warning:`` lines, and so does the unit warning of a mixed
    revolute/prismatic chain when the command takes --length-scale.
    """
    import warnings

    from fault_tolerance.errors import FaultToleranceWarning

    spec = robot_spec(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FaultToleranceWarning)
        mech = spec.cached() if cached else spec.load(geometry=geometry)
    for w in caught:
        if issubclass(w.category, FaultToleranceWarning):
            warn(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    unit = mech.unit_warning() if hasattr(args, "length_scale") else None
    if unit and getattr(args, "length_scale", None) is None:
        warn(unit + "; choose it with --length-scale L")
    elif unit:  # chosen: say so once, as a note, not as advice to choose it
        info(unit.replace("here ", "the given --length-scale: ", 1))
    return mech


def q_from_args(mech: Any, args: argparse.Namespace) -> np.ndarray:
    """The configuration from --q/--degrees (nominal when absent), with a limit warning."""
    from fault_tolerance.core.units import q_from_degrees

    if args.q is None:
        q = mech.check_q(None)
    elif not mech.has_kinematics:
        raise InputError(f"--q: {mech.name} ({mech.source}) is a constant Jacobian with no "
                         f"configuration; its rho does not depend on q: drop --q",
                         parameter="q")
    else:
        q = parse_vector(args.q)
        q = q_from_degrees(mech, q) if args.degrees else mech.check_q(q)
    if mech.has_kinematics:
        outside = mech.outside_limits(q)
        if outside:
            warn(f"outside joint limits: {', '.join(outside)}")
    return q


def check_output_args(args: argparse.Namespace, table: Any = None) -> None:
    """Check the targets of --out, --plot and --html before any work (those a command has).

    ``table(path)`` checks --out (default
    :func:`~fault_tolerance.io.tables.check_table_output`).
    """
    from fault_tolerance.io.files import FIGURE_SUFFIXES, check_output_path
    from fault_tolerance.io.tables import check_table_output
    from fault_tolerance.viewer.export import check_html_path

    if getattr(args, "out", None):
        (table or check_table_output)(args.out)
    if getattr(args, "plot", None):
        check_output_path(args.plot, FIGURE_SUFFIXES)
    if getattr(args, "html", None):
        check_html_path(args.html)


#: The options naming a file a command writes, and those naming one it reads.
OUTPUT_OPTIONS = ("out", "plot", "html", "dh_out", "struts_out")
INPUT_OPTIONS = ("source", "robots", "targets", "limits", "limits_file", "tasks", "path_file",
                 "null_space", "failure_probability")


def check_distinct_files(args: argparse.Namespace) -> None:
    """Refuse an output that is an input file of the command, or another output.

    Raises:
        InputError: e.g. ``--out targets.csv`` with ``--targets targets.csv`` (the input
            would be replaced by the output), or two outputs naming one file.
    """
    from fault_tolerance.io.files import check_distinct, same_file_key

    def flag(dest: str) -> str:
        if dest in ("source", "robots"):
            return dest.upper()
        return "--" + dest.replace("_file", "").replace("_", "-")

    inputs: dict[Any, str] = {}
    for dest in INPUT_OPTIONS:
        value = getattr(args, dest, None)
        for v in value if isinstance(value, list) else [value]:
            if isinstance(v, str) and v and os.path.isfile(v):
                inputs.setdefault(same_file_key(v), flag(dest))
    outputs = [(flag(dest), getattr(args, dest, None)) for dest in OUTPUT_OPTIONS]
    for name, value in outputs:
        if isinstance(value, str) and value and same_file_key(value) in inputs:
            raise InputError(f"{name} {value} is the file the command reads as "
                             f"{inputs[same_file_key(value)]}: choose another output file")
    check_distinct([(n, v) for n, v in outputs if isinstance(v, str)])


def warn(message: str) -> None:
    """Print a warning line on stderr (control characters made visible)."""
    from fault_tolerance.cli.terminal import visible

    print(f"warning: {visible(message)}", file=sys.stderr)


def info(message: str) -> None:
    """Print an informational line on stderr (control characters made visible)."""
    from fault_tolerance.cli.terminal import visible

    print(visible(message), file=sys.stderr)


def add_length_scale_argument(parser: argparse.ArgumentParser) -> None:
    """Add --length-scale L (metres per radian of the prismatic joints)."""
    parser.add_argument(
        "--length-scale", type=number, default=None, metavar="L",
        help="metres per radian of prismatic joints: their Jacobian columns are multiplied "
        "by L (default 1; rho of a mixed revolute/prismatic chain depends on it)",
    )
