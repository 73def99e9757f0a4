"""The one progress renderer of the command line: a bar on a terminal, log lines elsewhere.

The library reports ``progress(done, total, **info)`` (:mod:`fault_tolerance.engine.progress`);
:class:`ProgressDisplay` draws those calls on stderr:

* stderr is a terminal: a rich bar per stage (``info["stage"]``) with the count, the unit,
  the rate, the elapsed and remaining time and the other info (``best rho1=...``); it is
  started at the first call (a command that fails before any work draws nothing) and
  removed when the command ends.
* otherwise (a pipe, a log file, a CI job): one plain line at most every :data:`PERIOD`
  seconds, such as ``map: 40,960/100,000 configurations (41 %), 3.2 s``, the last state of
  a stage when the next stage starts, and the final state when the command succeeds (a
  failed command prints only its ``error:`` line), so a long run piped to a log is never
  silent.

``--no-progress`` (or its alias ``--quiet``, one option of every command that reports
progress: :func:`add_progress_argument`) passes ``enabled=False``: the library gets
``progress=None``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from fault_tolerance.cli.common import console, info
from fault_tolerance.cli.terminal import markup_safe
from fault_tolerance.core.printable import visible
from fault_tolerance.core.validate import short_int

#: Seconds between two plain progress lines (stderr not a terminal).
PERIOD = 5.0
#: What a search's ``best`` values are, per objective (``objective=`` of its reports).
OBJECTIVE_LABELS = {"rho": "rho", "robust": "robust rho", "post-failure": "post-failure w",
                    "expected": "expected rho"}


def add_progress_argument(parser: argparse.ArgumentParser | Any) -> None:
    """``--no-progress`` and its alias ``--quiet`` (``args.no_progress``): no progress on stderr.

    The one definition, so every command that reports progress takes both spellings.
    """
    parser.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true",
                        help="no progress on stderr (--quiet is the same)")


def describe(info: dict[str, Any]) -> str:
    """The info of a call other than stage and unit, as text: ``best rho1=0.4123, ...``."""
    parts = []
    label = OBJECTIVE_LABELS.get(str(info.get("objective", "rho")), "rho")
    for key, value in info.items():
        if key in ("stage", "unit", "chunk", "objective"):
            continue
        if key == "best":
            if value:
                parts.append("best " + " ".join(
                    f"{label}{f}={v:.4f}" for f, v in enumerate(value, start=1)))
        elif isinstance(value, int):
            parts.append(f"{key} {value:,}")
        else:
            parts.append(f"{key} {visible(value)}")
    return ", ".join(parts)


def plain_line(label: str, done: int, total: int, elapsed: float, info: dict[str, Any]) -> str:
    """One progress line: ``label: [stage ]done/total unit (pct %), elapsed s[, info]``."""
    stage = f"{info['stage']} " if info.get("stage") else ""
    unit = f" {info['unit']}" if info.get("unit") else ""
    pct = f" ({100 * done / total:.0f} %)" if total > 0 else ""  # ints: total may be 10^400
    extra = describe(info)
    return (f"{label}: {stage}{done:,}/{short_int(total, commas=True)}{unit}{pct}, "
            f"{elapsed:.1f} s"
            + (f", {extra}" if extra else ""))


class ProgressDisplay:
    """A progress callback that draws on stderr (see the module docstring).

    Args:
        label: what runs (``"map"``, ``"search panda"``); shown literally.
        terminal: draw a bar (True) or lines (False); default: whether stderr is a terminal.
        period: seconds between two plain lines.
        clock: the time source (seconds).
        out: the rich console of the bar (default: stderr's).
    """

    def __init__(self, label: str, terminal: bool | None = None, period: float = PERIOD,
                 clock: Callable[[], float] = time.monotonic, out: Any = None):
        """Nothing is drawn before the first call."""
        self.label = visible(label)
        self.console = console(stderr=True) if out is None else out
        self.terminal = self.console.is_terminal if terminal is None else bool(terminal)
        self.period, self.clock = float(period), clock
        self.started = self.last_line = clock()
        self.bar: Any = None
        self.tasks: dict[Any, Any] = {}
        self.latest: tuple[int, int, dict[str, Any]] | None = None  # not yet printed

    def __call__(self, done: int, total: int, **info: Any) -> None:
        """Report ``done`` of ``total`` (the :class:`~fault_tolerance.engine.progress.Progress`)."""
        if self.terminal:
            self._draw(int(done), int(total), info)
            return
        if self.latest is not None and self.latest[2].get("stage") != info.get("stage"):
            self._line(*self.latest)  # the previous stage's last state, before the next
        self.latest = (int(done), int(total), info)
        if self.clock() - self.last_line >= self.period:
            self._line(*self.latest)

    def close(self, success: bool = True) -> None:
        """Remove the bar; after a success, print the final state as a line (no terminal)."""
        if self.bar is not None:
            self.bar.stop()
            self.bar = None
        if success and self.latest is not None:
            self._line(*self.latest)

    def _line(self, done: int, total: int, info: dict[str, Any]) -> None:
        now = self.clock()
        info_line = plain_line(self.label, done, total, now - self.started, info)
        self.last_line, self.latest = now, None
        _print(info_line)

    def _draw(self, done: int, total: int, info: dict[str, Any]) -> None:
        total = min(total, 10**300)  # rich's estimates are floats (--synthesis-starts 1e400)
        if self.bar is None:
            self.bar = _rich_bar(self.console)
            self.bar.start()
        stage = info.get("stage")
        fields = {"unit": markup_safe(info.get("unit", "")), "extra": markup_safe(describe(info))}
        if stage not in self.tasks:
            name = self.label + (f" {stage}" if stage else "")
            self.tasks[stage] = self.bar.add_task(markup_safe(name), total=total, **fields)
        self.bar.update(self.tasks[stage], completed=done, total=total, **fields)


def _print(line: str) -> None:
    info(line)
    sys.stderr.flush()


def _rich_bar(out: Any) -> Any:
    """The rich bar: label, bar, done/total unit, rate, elapsed, remaining, info."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class Rate(ProgressColumn):
        # the average since the start (rich's windowed speed read 8 M/s for chunks landing
        # in bursts), without the unit, which the column before names (stop 37's audit:
        # the line wrapped on 80 columns)
        def render(self, task: Any) -> Text:
            elapsed = task.finished_time or task.elapsed
            speed = task.completed / elapsed if elapsed else None
            return Text("" if not speed else f"{speed:,.0f}/s")

    return Progress(
        TextColumn("{task.description}"), BarColumn(bar_width=20), MofNCompleteColumn(),
        TextColumn("{task.fields[unit]}"), Rate(), TimeElapsedColumn(), TimeRemainingColumn(),
        TextColumn("{task.fields[extra]}"), console=out, transient=True,
    )


@contextmanager
def progress_display(label: str, enabled: bool = True) -> Iterator[ProgressDisplay | None]:
    """A :class:`ProgressDisplay` for the duration of a command, or None when disabled."""
    if not enabled:
        yield None
        return
    display = ProgressDisplay(label)
    try:
        yield display
    except BaseException:
        display.close(success=False)
        raise
    display.close()


__all__ = ["PERIOD", "ProgressDisplay", "describe", "plain_line", "progress_display"]
