"""Exceptions raised by fault-tolerance.

Every error the library raises derives from :class:`FaultToleranceError`. The CLI turns
any of them into one ``error: ...`` line on stderr and exit code 2. Subclasses carry the
data that helps debugging (the valid names, the singular values, ...).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any


def _listing(names: Iterable[str], limit: int = 40) -> str:
    """Format a list of names for an error message, shortened when long."""
    names = list(names)
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``choices`` to a misspelled word, or "".

    The candidates of :func:`difflib.get_close_matches` (cutoff 0.6, case-insensitive) that
    score within 0.02 of the best one, at most three.
    """
    import difflib

    choices = [str(c) for c in choices]
    lower = {c.lower(): c for c in choices}
    key = str(word).lower()
    close = difflib.get_close_matches(key, list(lower), n=3, cutoff=0.6)
    if not close:
        return ""
    score = [difflib.SequenceMatcher(None, key, c).ratio() for c in close]
    names = [repr(lower[c]) for c, s in zip(close, score) if s >= score[0] - 0.02]
    return "; did you mean " + (names[0] if len(names) == 1 else
                                ", ".join(names[:-1]) + " or " + names[-1]) + "?"


def undecodable(error: UnicodeDecodeError) -> str:
    """Where a file stops being UTF-8 text, for a message.

    ``"byte 3 is 0xb1: binary data or another encoding"``: the one wording of the readers of
    tables, URDFs and design JSON files.
    """
    return (f"byte {error.start} is {error.object[error.start]:#04x}: binary data or another "
            "encoding")


def rename_parameter(message: str, parameter: str, name: str) -> str:
    """``message`` with the word ``parameter`` replaced by ``name`` (not inside other words).

    The rule by which the CLI shows a Python parameter as its flag (``max_failures`` ->
    ``--failures``), and by which a function reports a parameter of a function it calls
    under its own name (``compare``'s ``cell`` for the map's ``voxel``).
    """
    import re

    return re.sub(rf"(?<![\w-]){re.escape(parameter)}(?![\w-])", name, message)


class FaultToleranceError(Exception):
    """Root of every exception raised by fault-tolerance.

    Messages use Python names (``max_failures``, ``time_limit``); the CLI rewrites the
    name in :attr:`parameter` to its flag (``--failures``, ``--time-limit``).

    Attributes:
        parameter: the Python argument the error is about, when there is one.
    """

    def __init__(self, *args: object, parameter: str | None = None):
        super().__init__(*args)
        self.parameter = parameter

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle as (class, message args, attributes), not through ``__init__``.

        The default reduction calls ``cls(*self.args)``, which fails for every subclass
        whose ``__init__`` takes other arguments than its message (``FrameNotFound(name,
        frames)``): such an error raised in a Dask worker would reach the driver as a
        ``TypeError`` about unpickling instead of itself.
        """
        return _rebuild, (type(self), self.args, dict(self.__dict__))


def _rebuild(cls: type[FaultToleranceError], args: tuple[object, ...],
             state: dict[str, Any]) -> FaultToleranceError:
    """The error of class ``cls`` with message ``args`` and attributes ``state`` (unpickling)."""
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


class InputError(FaultToleranceError, ValueError):
    """An argument or a file has a wrong value or format."""


class ProblemTooLarge(InputError):
    """A request would need more memory than is supported (too many failure subsets).

    Attributes:
        count: what the request needs (subsets, or matrix entries).
        limit: the supported maximum.
    """

    def __init__(self, message: str, count: int, limit: int, parameter: str | None = None):
        self.count = int(count)
        self.limit = int(limit)
        super().__init__(message, parameter=parameter)


class SourceNotFound(InputError):
    """A robot source is neither a file, a built-in robot nor an example-robot-data name.

    Attributes:
        source: what the user gave.
        choices: the valid robot names.
    """

    def __init__(self, source: str, choices: Sequence[str], reason: str | None = None):
        self.source = source
        self.choices = tuple(choices)
        message = reason or f"unknown robot or missing file {source!r}"
        hint = did_you_mean(source, self.choices) if reason is None else ""
        super().__init__(f"{message}{hint}; valid robot names: {_listing(self.choices)}")


class FrameNotFound(InputError):
    """A frame name is not in the model.

    Attributes:
        name: the requested frame.
        frames: the frames of the model.
    """

    def __init__(self, name: str, frames: Sequence[str]):
        self.name = name
        self.frames = tuple(frames)
        super().__init__(f"unknown frame {name!r}{did_you_mean(name, self.frames)}; valid "
                         f"frames: {_listing(self.frames)}")


class JointNotFound(InputError):
    """A joint name is not among the joints that can be analyzed.

    Attributes:
        name: the requested joint.
        joints: the valid joint names.
    """

    def __init__(self, name: str, joints: Sequence[str]):
        self.name = name
        self.joints = tuple(joints)
        super().__init__(f"unknown joint {name!r}{did_you_mean(name, self.joints)}; valid "
                         f"joints: {_listing(self.joints)}")


class TableFormatError(InputError):
    """A DH, strut or Jacobian CSV file is malformed.

    Attributes:
        path: the file.
        line: the 1-based line number, when known.
    """

    def __init__(self, path: str, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class ModelError(InputError):
    """A URDF or robot model could not be built."""


class ConfigurationError(InputError):
    """A joint configuration has the wrong length or non-finite values.

    Attributes:
        expected: the joint names in order.
    """

    def __init__(self, message: str, expected: Sequence[str] = ()):
        self.expected = tuple(expected)
        super().__init__(message)


class SingularConfigurationError(FaultToleranceError):
    """The Jacobian loses rank at the configuration, so rho is undefined.

    Attributes:
        rank: the numerical rank of the Jacobian.
        rows: the task dimension m.
        singular_values: the smallest singular values, ascending.
    """

    def __init__(self, rank: int, rows: int, singular_values: Iterable[float], hint: str = ""):
        self.rank = rank
        self.rows = rows
        self.singular_values = tuple(float(s) for s in singular_values)
        values = ", ".join(f"{s:.3g}" for s in self.singular_values)
        message = (
            f"singular configuration: the Jacobian has rank {rank} < {rows} "
            f"(smallest singular values: {values})"
        )
        if hint:
            message += f"; {hint}"
        super().__init__(message)


class NotRedundantError(FaultToleranceError):
    """The robot has no more joints than task dimensions (n <= m).

    Attributes:
        n: number of joints.
        m: task dimension.
    """

    def __init__(self, n: int, m: int, hint: str = ""):
        self.n = n
        self.m = m
        message = (
            f"not redundant: {n} joint{'s' if n != 1 else ''} for a {m}-dimensional task "
            "(need n > m); "
            "rho is 0 for any failure"
        )
        if hint:
            message += f"; {hint}"
        super().__init__(message)


class SearchError(FaultToleranceError):
    """A configuration search could not be carried out (for example, an unreachable pose)."""


class DesignError(InputError):
    """A design request is impossible or the optimizer found no solution.

    An :class:`InputError` (a ``ValueError``): nearly every one is a request whose values
    cannot be met (``ft.theory(7, 0)``, an unknown method); stop 37's audit found
    ``except ValueError`` code written from docs/api.md missing them.
    """


class ViewerError(FaultToleranceError):
    """The viewer could not start or export (for example, a port in use)."""


class FaultToleranceWarning(UserWarning):
    """Something works but is probably not what was meant (the CLI prints ``warning: ...``)."""
