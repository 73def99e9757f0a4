"""The ``fault-tolerance`` command line: subcommands, error handling, negative values."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from ..errors import FaultToleranceError
from .common import VECTOR_OPTIONS, Parser

#: Subcommand modules in this package; each has ``register(subparsers)``.
COMMANDS: tuple[str, ...] = (
    "analyze", "robots", "view", "design", "search", "map", "rank", "theory"
)

EPILOG = """examples:
  fault-tolerance analyze table2-7r
  fault-tolerance analyze panda --q 0,-0.5,0,-2,0,1.6,0.8 --failures 2
  fault-tolerance robots
"""


def build_parser() -> Parser:
    """The top-level parser with every subcommand registered."""
    import argparse

    parser = Parser(
        prog="fault-tolerance",
        description="Locked-joint fault tolerance of redundant robots "
        "(relative manipulability index, Roberts, Yu & Maciejewski, IEEE T-RO 2008).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def _join_negative_values(argv: list[str]) -> list[str]:
    """Rewrite ``--q -0.5,1`` as ``--q=-0.5,1`` so argparse takes the negative value."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in VECTOR_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            nxt = argv[i + 1]
            if len(nxt) > 1 and (nxt[1].isdigit() or nxt[1] in ".,"):
                out.append(f"{tok}={nxt}")
                i += 2
                continue
        out.append(tok)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 bad input, 1 other failure)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
        args = parser.parse_args(_join_negative_values(args_list))
        return int(args.func(args) or 0)
    except FaultToleranceError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
