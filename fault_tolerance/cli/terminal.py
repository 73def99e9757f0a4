"""Text that reaches the terminal: names literal, control characters visible, ASCII fallback.

Names from files (``[/red]``, escape sequences) are printed as written; streams that
cannot encode Unicode (``LANG=C``, ``PYTHONIOENCODING=ascii``) get ASCII spellings.
"""

from __future__ import annotations

import codecs
import contextlib
import errno
import io
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from fault_tolerance.core.printable import visible

#: ASCII spellings of the non-ASCII characters the output uses.
ASCII_NAMES = {
    "ρ": "rho", "σ": "sigma", "Σ": "sum ", "π": "pi", "²": "^2", "≤": "<=", "≥": ">=",
    "×": "x", "…": "...", "–": "-", "—": "-", "→": "->", "·": "*", "°": "deg", "≈": "~",
    "√": "sqrt", "━": "-", "─": "-", "│": "|", "•": "*", "✓": "ok", "✗": "x",
    "₀": "0", "₁": "1", "₂": "2", "₃": "3", "₄": "4", "₅": "5", "₆": "6", "₇": "7", "₈": "8",
    "₉": "9", "ₖ": "k", "₋": "-", "¹": "^1", "³": "^3", "⁻": "^-", "ᵀ": "^T", "∞": "inf",
    "±": "+-", "≠": "!=", "⋅": "*", "∑": "sum ", "δ": "delta", "θ": "theta", "λ": "lambda",
    "μ": "mu", "τ": "tau", "ω": "omega", "ε": "eps",
}

_HANDLER = "fault-tolerance-ascii"


def markup_safe(text: Any) -> str:
    """``text`` to insert into rich markup: shown literally (``[/red]`` stays ``[/red]``)."""
    from rich.markup import escape

    return escape(visible(text))


def _ascii_replace(error: UnicodeError) -> tuple[str, int]:
    if not isinstance(error, UnicodeEncodeError):
        raise error
    chunk = error.object[error.start : error.end]
    return "".join(ASCII_NAMES.get(c, "?") for c in chunk), error.end


def _register() -> None:
    try:
        codecs.lookup_error(_HANDLER)
    except LookupError:
        codecs.register_error(_HANDLER, _ascii_replace)


def degrade_to_ascii(stream: Any) -> None:
    """Make ``stream`` write ``rho`` for ``ρ`` (and ``?`` for others) if it cannot encode them."""
    encoding = getattr(stream, "encoding", None) or "ascii"
    try:
        "ρσΣ≤".encode(encoding)
        return
    except (UnicodeEncodeError, LookupError):
        pass
    _register()
    with contextlib.suppress(AttributeError, ValueError):  # not a TextIOWrapper (a capture)
        stream.reconfigure(errors=_HANDLER)


class ClosedStdout(io.TextIOBase):
    """``sys.stdout`` of a process started with stdout closed (``>&-``): writing raises."""

    encoding = "utf-8"

    def writable(self) -> bool:  # noqa: D102
        return True

    def write(self, text: str) -> int:  # noqa: D102
        raise OSError(errno.EBADF, "stdout is closed")

    def flush(self) -> None:  # noqa: D102
        pass


def stdout_closed() -> bool:
    """True when the process was started with stdout closed (see :func:`cli_streams`)."""
    return isinstance(sys.stdout, ClosedStdout)


def _hold_fd(fd: int) -> None:
    """Open /dev/null as the closed descriptor ``fd``, so no file opened later gets it.

    (A temporary output file opened as descriptor 1 or 2 would receive what a C library
    prints to stdout or stderr.)
    """
    try:
        os.fstat(fd)
        return
    except OSError:
        pass
    try:
        new = os.open(os.devnull, os.O_RDWR)
    except OSError:
        return
    if new != fd:
        os.dup2(new, fd)
        os.close(new)


@contextmanager
def cli_streams() -> Iterator[None]:
    """The standard streams for one run of the command line; restored afterwards.

    A closed stderr (``2>&-``) becomes /dev/null: messages are dropped, and never reach
    stdout (``print(file=None)`` would print there). A closed stdout (``>&-``) becomes a
    :class:`ClosedStdout`, whose writes raise. Streams that cannot encode Unicode get ASCII
    spellings (:func:`degrade_to_ascii`).
    """
    saved = sys.stdout, sys.stderr
    sink = None
    try:
        if sys.stderr is None:
            _hold_fd(2)
            sink = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115
            sys.stderr = sink
        if sys.stdout is None:
            _hold_fd(1)
            sys.stdout = ClosedStdout()
        degrade_to_ascii(sys.stdout)
        degrade_to_ascii(sys.stderr)
        yield
    finally:
        sys.stdout, sys.stderr = saved
        if sink is not None:
            sink.close()


def error_line(message: str) -> str:
    """One ``error: ...`` line: newlines and control characters made visible."""
    return "error: " + visible(message)


def plain_title(text: Any) -> str:
    """``text`` for a matplotlib title: ``$`` shown literally (no math mode), controls visible."""
    return visible(text).replace("$", r"\$")


def for_stdout(text: str) -> str:
    """``text`` with ASCII spellings (``rho``) when stdout cannot encode it.

    Applied before rich measures the text, so that table columns stay aligned.
    """
    return for_stream(text, sys.stdout)


def for_stream(text: str, stream: Any) -> str:
    """``text`` with ASCII spellings (``rho``) when ``stream`` cannot encode it."""
    encoding = getattr(stream, "encoding", None) or "ascii"
    try:
        text.encode(encoding)
        return text
    except (UnicodeEncodeError, LookupError):
        return "".join(c if ord(c) < 128 else ASCII_NAMES.get(c, "?") for c in text)
