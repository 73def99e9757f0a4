"""The ``fault-tolerance`` command line: subcommands, error handling, negative values.

Every failure ends as one ``error: ...`` line on stderr and exit code 2 (130 for Ctrl-C),
never a traceback, and leaves every output file as it was: a command's files are staged
and renamed into place only after its stdout has been written and flushed
(:func:`~fault_tolerance.io.files.deferred_outputs`). Library errors speak Python
(``max_failures must be <= 7``); here the parameter names become the flags of the command
(``--failures must be <= 7``).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import re
import sys
import warnings
from collections.abc import Sequence
from collections.abc import Set as AbstractSet

from fault_tolerance import _version
from fault_tolerance.batch import compiled
from fault_tolerance.cli.common import (
    VECTOR_OPTIONS,
    Parser,
    UsageError,
    check_distinct_files,
    finish_outputs,
    flag_names,
    option_hint,
)
from fault_tolerance.cli.interrupts import Terminated, keep_interrupts, terminate_as_interrupt
from fault_tolerance.cli.terminal import cli_streams, error_line, stdout_closed, visible
from fault_tolerance.errors import FaultToleranceError, rename_parameter
from fault_tolerance.io.files import PendingOutputs, deferred_outputs

#: Subcommand modules in this package; each has ``register(subparsers)``.
COMMANDS: tuple[str, ...] = (
    "analyze", "robots", "view", "design", "search", "map", "rank", "theory", "smm", "path",
    "ftw", "compare",
)

EPILOG = """examples:
  fault-tolerance analyze table2-7r
  fault-tolerance analyze panda --q 0,-0.5,0,-2,0,1.6,0.8 --failures 2
  fault-tolerance robots
"""


def build_parser() -> Parser:
    """The top-level parser with every subcommand registered."""
    parser = Parser(
        prog="fault-tolerance",
        description="Locked-joint fault tolerance of redundant robots "
        "(relative manipulability index, Roberts, Yu & Maciejewski, IEEE T-RO 2008).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version",
                        version=f"fault-tolerance {_version.__version__}",
                        help="print the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    parser.set_defaults(_commands=sub.choices)
    return parser


_NUMBER = re.compile(r"^-(\d|\.\d|inf|nan|infinity)", re.IGNORECASE)
#: A negative number as one value (argparse takes ``-1`` and ``-.5`` but not ``-1e6``).
_NEGATIVE = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$|^-(inf|infinity|nan)$",
                       re.IGNORECASE)
#: Numbers separated by commas or colons (``-0.5,0.3``, ``-0.6:0.6``): a value, not a name.
_NUMBER_LIST = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+|inf|nan)(e[-+]?\d+)?"
                          r"([,:][-+]?((\d+\.?\d*|\.\d+|inf|nan)(e[-+]?\d+)?)?)*$",
                          re.IGNORECASE)


def value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string of the parser's subcommands that takes one value."""
    out: set[str] = set()
    for sub in parser._actions:
        if isinstance(sub, argparse._SubParsersAction):
            for command in sub.choices.values():
                for action in command._actions:
                    if action.option_strings and action.nargs is None:
                        out.update(action.option_strings)
    return out


def _join_negative_values(
    argv: list[str], takes_value: AbstractSet[str] = frozenset()
) -> list[str]:
    """Rewrite ``--q -0.5,1`` (or ``--q -inf``, ``--tip-length -1e6``) as ``--q=-0.5,1``.

    argparse reads a value that starts with ``-`` as an option unless it looks like a
    plain negative number; vector options (``VECTOR_OPTIONS``) take any value starting
    with a negative number, the other options in ``takes_value`` a negative number.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if (tok in VECTOR_OPTIONS and _NUMBER.match(nxt)) or (
                tok in takes_value and _NEGATIVE.match(nxt)):
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        if tok == "--":
            out.extend(argv[i:])
            break
        out.append(tok)
        i += 1
    return out


_KWARG = re.compile(r"(?<![\w-])([a-z_]+)=('[^']*'|[^\s,;)]+)")
#: Library functions a message may point to -> the command that does the same.
_COMMANDS = {"analyze": "analyze", "search": "search", "map": "map", "rank": "rank",
             "design_robot": "design", "view": "view"}
_FUNCTION = re.compile(rf"(?<![\w.])ft\.({'|'.join(_COMMANDS)})(?![\w.(])")


def cli_message(error: BaseException, flags: dict[str, str]) -> str:
    """The error's message with Python parameter names replaced by the command's flags.

    ``name=value`` becomes ``--flag value`` for every known name, and the error's own
    :attr:`~fault_tolerance.errors.FaultToleranceError.parameter` becomes its flag wherever
    it appears as a word; ``ft.analyze`` (a library function) becomes
    ``'fault-tolerance analyze'`` (its command).
    """
    message = _FUNCTION.sub(lambda m: f"'fault-tolerance {_COMMANDS[m.group(1)]}'", str(error))

    def kwarg(m: re.Match) -> str:
        flag = flags.get(m.group(1))
        return f"{flag} {m.group(2).strip(chr(39))}" if flag else m.group(0)

    message = _KWARG.sub(kwarg, message)
    parameter = getattr(error, "parameter", None)
    if parameter and parameter in flags:
        message = rename_parameter(message, parameter, flags[parameter])
    return message


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _show_warning(message: Warning | str, category: type, filename: str, lineno: int,
                  file: object = None, line: str | None = None) -> None:
    """Library warnings as one ``warning: ...`` line on stderr (no file name, no source)."""
    print(f"warning: {visible(str(message))}", file=sys.stderr)


def _quiet_finalizers() -> None:
    """After an interrupt, drop what finalizers raise until the process ends.

    Objects the interrupted work left half-built (a Dask future whose constructor the
    signal cut short) raise in their ``__del__`` at exit ("Exception ignored in ...",
    a traceback after the command's one ``error:`` line). The process is ending anyway;
    the hook is set at exit, so a caller of :func:`main` in its own process keeps its own.
    """
    import atexit

    def quiet() -> None:
        sys.unraisablehook = lambda unraisable: None

    atexit.register(quiet)


def _say(message: str) -> None:
    """One progress line on stderr (the compiled kernel's "compiling..." on a cold start)."""
    with contextlib.suppress(OSError, ValueError):
        print(message, file=sys.stderr, flush=True)


def _fail(message: str, code: int = 2) -> int:
    if "distributed" in sys.modules:  # a closing Dask client logs its lost connection late
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
    with contextlib.suppress(OSError, ValueError):
        print(error_line(message), file=sys.stderr, flush=True)
    return code


#: Import name -> the PyPI requirement that provides it (pyproject's dependencies and extras).
PYPI_NAMES = {
    "pinocchio": "pin",
    "example_robot_data": "example-robot-data-loaders",
    "meshcat": "meshcat>=0.3.2,<0.4",
    "matplotlib": "matplotlib",
    "scipy": "scipy",
    "rich": "rich",
    "numpy": "numpy",
    "dask": "fault-tolerance[distributed]",
    "distributed": "fault-tolerance[distributed]",
    "xacro": "fault-tolerance[xacro]",
}


def missing_package_message(e: ModuleNotFoundError) -> str:
    """One line for a dependency that is not importable: which package, and how to install it."""
    top = (e.name or "").split(".")[0]
    if top not in PYPI_NAMES:
        return f"internal error: {e}"
    return (f"this command needs the Python package {top!r}, which is not installed in "
            f"{sys.prefix}; install it with: pip install '{PYPI_NAMES[top]}'")


def unrecognized_message(command: str, extras: Sequence[str],
                         parser: argparse.ArgumentParser | None = None) -> str:
    """``unrecognized arguments`` naming the command's help, with a hint for old spellings.

    With the command's ``parser``, a misspelled option gets the closest one
    (:func:`~fault_tolerance.cli.common.option_hint`).
    """
    message = f"unrecognized arguments: {' '.join(extras)}"
    if command == "design" and len(extras) == 1 and extras[0].isdigit():
        message += f"; the number of joints is an option: --n {extras[0]}"
    elif parser is not None:
        message += option_hint(parser, list(extras))
    return f"{message} (see 'fault-tolerance {command} --help')"


def dash_hint(argv: Sequence[str]) -> str:
    """A hint for a name that starts with ``-`` (argparse reads it as an option).

    Every option of the command line is spelled ``--name`` (``-h`` aside), so a longer
    single-dash word is a file or robot name.
    """
    for k, tok in enumerate(argv):
        if tok == "--":
            return ""
        if tok.startswith("-") and not tok.startswith("--") and len(tok) > 2 \
                and not _NEGATIVE.match(tok) and not _NUMBER_LIST.match(tok):
            before = " ".join(argv[:k])
            return (f"; {tok!r} starts with '-' and is read as an option: give the file as "
                    f"./{tok} (or after --: 'fault-tolerance {before} -- {tok}')")
    return ""


def check_stdout(args: argparse.Namespace) -> None:
    """Refuse, before any work, a command whose output would go to a closed stdout (``>&-``).

    A command that writes nothing on stdout in this call (``view --html``) says so with
    ``set_defaults(needs_stdout=lambda args: ...)``.
    """
    needs = getattr(args, "needs_stdout", None)
    if stdout_closed() and (needs is None or needs(args)):
        raise UsageError(
            f"stdout is not writable (it is closed), so the output of '{args.command}' has "
            "nowhere to go; redirect it instead (> FILE, or > /dev/null to discard it)"
        )


def _not_written(pending: PendingOutputs | None) -> str:
    """``; not written: a.csv`` when staged files were dropped (their targets kept as they were)."""
    if pending is None or not pending.not_written:
        return ""
    names = ", ".join(repr(n) for n in pending.not_written)
    return f"; not written (left as it was): {names}"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    0 ok, 2 bad input, 130 interrupted (Ctrl-C), 128 + N for signal N (SIGTERM 143,
    SIGHUP 129).
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    with cli_streams(), terminate_as_interrupt():
        return _main(args_list)


def parse_command_line(args_list: Sequence[str],
                       parser: argparse.ArgumentParser | None = None) -> argparse.Namespace:
    """The command line parsed as :func:`main` parses it, without running the command.

    A negative value is joined to its option (``--q -0.3,1``), and an argument no option
    takes is refused: :class:`UsageError` (with a hint where a dash went missing).
    """
    parser = parser or build_parser()
    args_list = list(args_list)
    try:
        args, extras = parser.parse_known_args(
            _join_negative_values(args_list, value_options(parser)))
        if extras:
            raise UsageError(unrecognized_message(args.command, extras,
                                                  args._commands[args.command]))
    except UsageError as e:
        raise UsageError(str(e) + dash_hint(args_list)) from e
    return args


def _main(args_list: list[str]) -> int:
    flags: dict[str, str] = {}
    pending: PendingOutputs | None = None
    try:
        with warnings.catch_warnings(), deferred_outputs() as pending:
            # numerical warnings (overflow, invalid value) never reach the user's terminal;
            # results that they would flag are NaN/inf and reported as errors or nulls
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = _show_warning
            compiled.set_notice(_say)  # a cold first compilation says so on stderr
            args = parse_command_line(args_list)
            flags = flag_names(args._commands[args.command])
            # a library parameter under another name in this command (map --optimize's cell
            # is --voxel): set_defaults(parameter_aliases={"cell": "voxel"})
            flags.update({k: flags[v] for k, v in
                          getattr(args, "parameter_aliases", {}).items() if v in flags})
            check_stdout(args)
            check_distinct_files(args)
            with keep_interrupts():  # the command's work: a Ctrl-C in a finalizer stops it
                code = int(args.func(args) or 0)
            finish_outputs()  # stdout first: files are replaced only if it took the output
        return code
    except FaultToleranceError as e:
        return _fail(cli_message(e, flags) + _not_written(pending))
    except Terminated as e:
        _quiet_finalizers()
        return _fail(f"terminated by {e}" + _not_written(pending), e.exit_code)
    except KeyboardInterrupt:
        _quiet_finalizers()
        return _fail("interrupted" + _not_written(pending), 130)
    except BrokenPipeError:
        _silence_stdout()
        return _fail("stdout was closed before the output was complete (broken pipe)"
                     + _not_written(pending))
    except OSError as e:
        if e.filename is None:  # writing stdout failed (a full device)
            _silence_stdout()
            return _fail(f"cannot write the output to stdout: {e.strerror or e}"
                         + _not_written(pending))
        return _fail(f"{e.strerror or e}: {e.filename!r}" + _not_written(pending))
    except ModuleNotFoundError as e:
        return _fail(missing_package_message(e))
    except MemoryError:
        return _fail("out of memory; ask for less (fewer failures, starts or joints)"
                     + _not_written(pending))
