"""Option groups that several commands share, each defined once with the value it gives.

- :func:`add_engine_arguments` -> :func:`engine_options`: ``--workers`` / ``--scheduler``,
  ``--time-limit`` and ``--max-work`` (and ``--chunk-size``) ->
  :class:`~fault_tolerance.engine.options.EngineOptions` (map, rank).
- :func:`add_floor_arguments` -> :func:`dexterity_floor`: ``--min-manipulability`` (and
  ``--min-sigma``) -> :class:`~fault_tolerance.core.floor.DexterityFloor` (map, search).
- :func:`add_budget_arguments` -> :func:`budget`: ``--starts`` (and ``--screen``) and
  ``--time-limit`` -> :class:`~fault_tolerance.optimize.budget.Budget` (search, design).

The robot source group is :func:`fault_tolerance.cli.common.add_source_arguments` ->
:func:`~fault_tolerance.cli.common.robot_spec`, and the failure-model group
:func:`fault_tolerance.cli.failure_options.add_failure_arguments` ->
:func:`~fault_tolerance.cli.failure_options.failure_model_from_args`. A command passes the
sentence that is its own (what its floor or its starts mean); flags, types, defaults and the
checks are the group's.
"""

from __future__ import annotations

import argparse

from fault_tolerance.cli.common import count, number
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.engine.budget import MAX_WORK
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.errors import FaultToleranceError, InputError
from fault_tolerance.optimize.budget import Budget
from fault_tolerance.sampling.points import CHUNK_SIZE

__all__ = [
    "add_budget_arguments",
    "add_engine_arguments",
    "add_floor_arguments",
    "budget",
    "dexterity_floor",
    "engine_options",
]


#: --time-limit's help where the result of what finished is reported.
TIME_LIMIT_HELP = ("stop taking new work after SEC seconds and report what finished (labelled "
                   "timed_out; no work estimate is refused then)")


def add_engine_arguments(parser: argparse.ArgumentParser, chunk_size: bool = False,
                         time_limit: str = TIME_LIMIT_HELP) -> None:
    """Add --workers and --scheduler (mutually exclusive), --time-limit and --max-work.

    With ``chunk_size``, also --chunk-size; ``time_limit``: the help of --time-limit.
    """
    parser.add_argument(
        "--time-limit", type=number, default=None, metavar="SEC", help=time_limit)
    parser.add_argument(
        "--max-work", type=number, default=None, metavar="SEC",
        help="largest estimated work, in CPU seconds, started without --time-limit (default "
        f"{MAX_WORK:g} = {MAX_WORK / 3600:g} h; the estimate times a pilot of the work)")
    if chunk_size:
        parser.add_argument("--chunk-size", type=count, default=CHUNK_SIZE, metavar="B",
                            help=f"configurations per task (default {CHUNK_SIZE}; it fixes the "
                            "samples with --seed)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count, metavar="N",
                       help="start a local Dask cluster with N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="submit to an existing Dask cluster, e.g. tcp://HOST:8786")


def engine_options(args: argparse.Namespace, chunk_size: int | None = None) -> EngineOptions:
    """The :class:`EngineOptions` of the engine options.

    ``chunk_size``: the size for a command without --chunk-size (default the engine's).

    Raises:
        InputError: --workers < 1, a --scheduler that is not an address, a bad --chunk-size.
    """
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler is not None and "://" not in args.scheduler:
        raise InputError(f"--scheduler must be an address like tcp://HOST:8786, got "
                         f"{args.scheduler!r}")
    size = getattr(args, "chunk_size", None) if chunk_size is None else chunk_size
    return EngineOptions(args.workers, args.scheduler, CHUNK_SIZE if size is None else size,
                         args.time_limit, args.max_work)


def add_floor_arguments(parser: argparse.ArgumentParser, manipulability_help: str,
                        sigma: bool = False) -> None:
    """Add --min-manipulability W (the command's help: what its default is) and --min-sigma S."""
    parser.add_argument("--min-manipulability", type=number, metavar="W",
                        help=manipulability_help)
    if sigma:
        parser.add_argument("--min-sigma", type=number, default=0.0, metavar="S",
                            help="keep sigma_min(J) >= S (task units; default 0 = no floor)")


def dexterity_floor(args: argparse.Namespace) -> DexterityFloor:
    """The :class:`DexterityFloor` of the floor options (W pending without --min-manipulability).

    Raises:
        InputError: a negative floor (the message names the flag).
    """
    return DexterityFloor(args.min_manipulability, getattr(args, "min_sigma", 0.0))


def add_budget_arguments(parser: argparse.ArgumentParser, starts_help: str,
                         time_help: str, starts: int | None = None,
                         screen_help: str | None = None) -> None:
    """Add --starts N (default ``starts``), --screen N (with ``screen_help``), --time-limit SEC."""
    parser.add_argument("--starts", type=count, default=starts, metavar="N", help=starts_help)
    if screen_help is not None:
        parser.add_argument("--screen", type=count, default=None, metavar="N", help=screen_help)
    parser.add_argument("--time-limit", type=number, metavar="SEC", help=time_help)


def budget(args: argparse.Namespace, starts: int,
           error: type[FaultToleranceError] = InputError) -> Budget:
    """The :class:`Budget` of the budget options (``starts`` without --starts).

    Raises:
        InputError (or ``error``): --starts < 1, --screen < 0, a --time-limit that is not
            a positive number of seconds.
    """
    return Budget.of(starts if args.starts is None else args.starts,
                     getattr(args, "screen", None), args.time_limit, error=error)
