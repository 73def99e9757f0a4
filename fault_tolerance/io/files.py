"""Writing output files safely: check every target first, stage, then rename all at once.

A failed command never leaves a half-written file behind, and a command with several
outputs (``design --dh-out A --struts-out B --plot C``) replaces none of them unless all
of them could be written: :class:`OutputBatch` writes each to a temporary file next to its
target and renames them only when every one succeeded. An existing file keeps its mode.

Inside :func:`deferred_outputs` (the CLI runs every command in it) nothing is renamed until
the caller commits the :class:`PendingOutputs`: the command line first writes and flushes
stdout, so that a closed pipe or a full device on stdout leaves every file as it was.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from contextvars import ContextVar
from pathlib import Path
from typing import Any

from fault_tolerance.errors import InputError

#: Suffixes of the figure formats matplotlib writes.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


class OutputError(InputError):
    """An output file cannot be written (missing or read-only directory, device, full disk).

    Attributes:
        path: the target.
    """

    def __init__(self, path: str | os.PathLike, reason: str, parameter: str | None = None):
        self.path = str(path)
        super().__init__(f"cannot write {self.path!r}: {reason}", parameter=parameter)


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


def _resolve(path: str | os.PathLike) -> Path:
    """The path to write: a symlink's target (so the link survives), else the path."""
    p = Path(path).expanduser()
    try:
        if p.is_symlink():
            return Path(os.path.realpath(p))
    except OSError:
        return p
    return p


def check_output_path(
    path: str | os.PathLike, suffixes: tuple[str, ...] = (), probe: bool = True
) -> Path:
    """Check that ``path`` can be written, before any long work starts.

    The directory must exist and accept a new file (``probe`` creates and removes an empty
    temporary file there: this catches read-only directories and file systems, /proc and
    /sys), an existing target must be a regular file (not a directory, a device such as
    /dev/full, or a symlink loop) that this user may write (a write-protected file is not
    replaced), and the suffix must be one of ``suffixes``.

    Returns:
        The path that will be written (a symlink's target).

    Raises:
        OutputError: the path cannot be written; the message says why.
    """
    p = _resolve(path)
    parent = p.parent if str(p.parent) else Path(".")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise OutputError(path, "it is a symlink loop") from e
        if e.errno != errno.ENOTDIR:
            raise OutputError(path, _reason(e)) from e
        st = None
    # what the target is comes before its name: a symlink full.png -> /dev/full is a device
    link = f"it is a symlink to {str(p)!r}, which " if p != Path(path).expanduser() else "it "
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(path, f"{link}is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(path, f"{link}is not a regular file ({_kind(st.st_mode)})")
    if st is not None and not os.access(p, os.W_OK):
        # the atomic rename would replace it although it is write-protected (as mv does);
        # a program opening it for writing (cp, savefig) would be refused: refuse too
        raise OutputError(path, f"{link}is a write-protected file (mode "
                                f"{stat.S_IMODE(st.st_mode):04o}); make it writable "
                                "(chmod u+w) or remove it to replace it")
    if suffixes and p.suffix.lower() not in suffixes:
        raise OutputError(path, f"the name must end with {' or '.join(suffixes)}")
    if not parent.is_dir():
        what = "is not a directory" if parent.exists() else "does not exist"
        raise OutputError(path, f"directory {str(parent)!r} {what}")
    if probe:
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=parent)
        except OSError as e:
            why = "a virtual file system" if e.errno == errno.ENOENT else _reason(e)
            raise OutputError(path, f"directory {str(parent)!r} does not accept new files "
                                    f"({why})") from e
        os.close(fd)
        os.remove(tmp)
    return p


def _kind(mode: int) -> str:
    """What a non-regular, non-directory file is, for a message."""
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device, pipe or socket"


def _file_mode(target: Path) -> int:
    """The mode for a new version of ``target``: its current one, else 0666 & ~umask."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _stage(target: Path, write: Callable[[str], object]) -> str:
    """Write a temporary file next to ``target`` with ``write(tmp)``; return its path."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix,
                                   dir=target.parent)
    except OSError as e:
        raise OutputError(target, _reason(e)) from e
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:  # flush to the device: a full disk fails here
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(target))
    except OSError as e:
        _remove(tmp)
        raise OutputError(target, _reason(e)) from e
    except BaseException:
        _remove(tmp)
        raise
    return tmp


def _remove(tmp: str) -> None:
    with suppress(OSError):
        os.remove(tmp)


class PendingOutputs:
    """Staged files of one command, renamed onto their targets together by :meth:`commit`.

    Attributes:
        not_written: names (as given) of the staged files that :meth:`abort` removed.
    """

    def __init__(self) -> None:
        self._staged: dict[Path, tuple[str, str]] = {}  # target -> (temporary file, name)
        self._created: list[Path] = []  # directories made for the outputs, newest last
        self.not_written: list[str] = []

    def add(self, target: Path, tmp: str, name: str) -> None:
        """Take over the staged ``tmp`` for ``target``.

        A second write under the same name replaces the first (an output written again).

        Raises:
            InputError: an output staged under another name has the same target (a
                symlink, ``./a`` and ``a``, or a file the command names itself): one of
                them would be lost without a word.
        """
        target = same_file_key(target)
        previous = self._staged.get(target)
        if previous is not None and os.path.abspath(previous[1]) != os.path.abspath(name):
            _remove(tmp)
            raise InputError(f"{previous[1]!r} and {name!r} are the same file; one output "
                             "would replace the other: give each its own file")
        if previous is not None:
            _remove(previous[0])
        self._staged[target] = (tmp, name)

    def created(self, directory: Path) -> None:
        """Remember a directory made for the outputs: :meth:`abort` removes it if empty."""
        self._created.append(directory)

    def commit(self) -> list[str]:
        """Rename every staged file onto its target; returns the written names (as given)."""
        written = []
        try:
            for target, (tmp, name) in list(self._staged.items()):
                os.replace(tmp, target)
                del self._staged[target]
                written.append(name)
        except OSError as e:
            self.abort()
            raise OutputError(target, _reason(e)) from e
        self._created.clear()  # committed: the directories stay
        return written

    def abort(self) -> None:
        """Remove the staged files and the directories made for them (when empty)."""
        for tmp, name in self._staged.values():
            _remove(tmp)
            self.not_written.append(name)
        self._staged.clear()
        for directory in reversed(self._created):
            with suppress(OSError):
                directory.rmdir()
        self._created.clear()


def same_file_key(path: str | os.PathLike) -> Path:
    """A key equal for two paths of one file.

    Symlinks are resolved, and case is folded where the file system folds it
    (``os.path.normcase``).
    """
    return Path(os.path.normcase(os.path.realpath(os.path.abspath(Path(path).expanduser()))))


def check_distinct(paths: Sequence[tuple[str, str | os.PathLike | None]]) -> None:
    """Refuse two options naming one file (``(option, path)`` pairs; None paths skipped).

    Raises:
        InputError: names both options and the file.
    """
    seen: dict[Path, str] = {}
    for key, path in paths:
        if path is None or str(path) == "":
            continue
        ident = same_file_key(path)
        if ident in seen:
            raise InputError(f"{seen[ident]} and {key} name the same file {str(path)!r}; "
                             "give each output its own file")
        seen[ident] = key


def make_output_directory(path: str | os.PathLike) -> Path:
    """Create the directory ``path`` for a command's outputs (its parent must exist).

    Inside :func:`deferred_outputs` a directory made here is removed again (when empty) if
    the command fails: nothing is left behind, not even the directory.
    """
    p = Path(path).expanduser()
    if p.is_dir():
        return p
    try:
        p.mkdir()
    except OSError as e:
        raise OutputError(p, _reason(e)) from e
    pending = _PENDING.get()
    if pending is not None:
        pending.created(p)
    return p


_PENDING: ContextVar[PendingOutputs | None] = ContextVar("fault_tolerance_outputs",
                                                         default=None)


@contextmanager
def deferred_outputs() -> Iterator[PendingOutputs]:
    """Within this block every output file is staged, not renamed, until it is committed.

    :meth:`OutputBatch.commit`, :func:`atomic_write` (and so :func:`write_text` and
    :func:`save_figure`) hand their staged files to the yielded :class:`PendingOutputs`;
    the caller calls its ``commit()`` when the rest of the command's output (stdout) has
    been written. Files not committed when the block ends (an exception) are removed, and
    every target is left as it was.
    """
    pending = PendingOutputs()
    token = _PENDING.set(pending)
    try:
        yield pending
    finally:
        _PENDING.reset(token)
        pending.abort()


def pending_outputs() -> PendingOutputs | None:
    """The :class:`PendingOutputs` of the enclosing :func:`deferred_outputs`, if any."""
    return _PENDING.get()


def _rename_or_defer(staged: list[tuple[Path, str, str]]) -> list[str]:
    """Rename staged ``(target, temporary file, name)`` files onto their targets.

    Inside :func:`deferred_outputs` they are handed to its pending outputs instead (renamed
    when those are committed). Returns the names, as given.
    """
    pending = _PENDING.get()
    batch = PendingOutputs() if pending is None else pending
    for k, item in enumerate(staged):
        try:
            batch.add(*item)
        except BaseException:
            for _, tmp, _ in staged[k + 1:]:
                _remove(tmp)
            if pending is None:
                batch.abort()
            raise
    return batch.commit() if pending is None else [name for _, _, name in staged]


class OutputBatch:
    """All output files of one command: checked up front, written together or not at all.

    Usage::

        batch = OutputBatch([("table", "a.csv", (".csv",)), ("plot", "b.png", FIGURE_SUFFIXES)])
        ...  # long work
        batch.text("table", text)
        batch.figure("plot", fig)
        batch.commit()          # renames every staged file; nothing is replaced before

    Targets are checked when the batch is made (see :func:`check_output_path`); two
    options naming the same file is an error. If staging any file fails, or the batch is
    abandoned, the staged files are removed and every existing target is left as it was.
    """

    def __init__(self, targets: Sequence[tuple[str, str | os.PathLike | None, tuple[str, ...]]]):
        self.targets: dict[str, Path] = {}
        for key, path, suffixes in targets:
            if path is None or str(path) == "":
                continue
            self.targets[key] = check_output_path(path, suffixes)
        check_distinct([(key, path) for key, path, _ in targets])
        self.names = {key: str(path) for key, path, _ in targets if path}
        self._staged: dict[str, str] = {}

    def __contains__(self, key: str) -> bool:
        """True when the output ``key`` was requested."""
        return key in self.targets

    def stage(self, key: str, write: Callable[[str], object]) -> None:
        """Stage the output ``key`` by calling ``write(tmp_path)``; abort all on failure."""
        try:
            self._staged[key] = _stage(self.targets[key], write)
        except BaseException:
            self.abort()
            raise

    def text(self, key: str, text: str) -> None:
        """Stage a text output (UTF-8)."""
        self.stage(key, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))

    def figure(self, key: str, fig: Any, dpi: int = 120) -> None:
        """Stage a matplotlib figure (format from the suffix) and close it."""
        import matplotlib.pyplot as plt

        fmt = self.targets[key].suffix.lower().lstrip(".")
        try:
            self.stage(key, _figure_writer(fig, dpi, fmt))
        finally:
            plt.close(fig)

    def commit(self) -> list[str]:
        """Rename every staged file onto its target; returns the written names (as given).

        Inside :func:`deferred_outputs` the files are handed to its pending outputs instead
        (renamed when those are committed); the names are returned all the same.
        """
        staged = [(self.targets[key], tmp, self.names[key]) for key, tmp in self._staged.items()]
        self._staged.clear()
        return _rename_or_defer(staged)

    def abort(self) -> None:
        """Remove the staged files; the targets stay as they were."""
        for tmp in self._staged.values():
            _remove(tmp)
        self._staged.clear()


def atomic_write(path: str | os.PathLike, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp_path)`` on a temporary file next to ``path``, then rename it.

    If ``write`` raises, the temporary file is removed and ``path`` is untouched. An
    existing file keeps its mode. Inside :func:`deferred_outputs` the rename waits for
    the pending outputs' commit.
    """
    p = check_output_path(path, probe=False)
    _rename_or_defer([(p, _stage(p, write), str(path))])
    return p


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""

    def _write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(path, _write)


def save_figure(fig: Any, path: str | os.PathLike, dpi: int = 120) -> Path:
    """Save a matplotlib figure atomically (format from the suffix) and close it."""
    import matplotlib.pyplot as plt

    try:
        p = check_output_path(path, FIGURE_SUFFIXES, probe=False)
        return atomic_write(p, _figure_writer(fig, dpi, p.suffix.lower().lstrip(".")))
    finally:
        plt.close(fig)


def _figure_writer(fig: Any, dpi: int, fmt: str) -> Callable[[str], None]:
    """``write(tmp)`` that saves ``fig``: bad mathtext shown literally, missing glyphs quiet.

    A name in a script the font lacks (CJK joint names and DejaVu Sans) is drawn as boxes;
    matplotlib's warning for each such character and figure is silenced: the text on
    stdout still names the joints.
    """
    import warnings

    _literal_bad_math(fig)

    def write(tmp: str) -> None:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from")
            fig.savefig(tmp, dpi=dpi, format=fmt, bbox_inches="tight")

    return write


def _literal_bad_math(fig: Any) -> None:
    r"""Show texts whose ``$...$`` is not valid mathtext literally.

    A robot or joint name such as ``$\foo{$`` in a title or a tick label would otherwise
    make ``savefig`` raise a mathtext ParseFatalException.
    """
    from matplotlib.mathtext import MathTextParser
    from matplotlib.text import Text

    parser = MathTextParser("path")
    for t in fig.findobj(Text):
        text = t.get_text()
        if "$" not in text:
            continue
        body, is_math = t._preprocess_math(text)
        if is_math is not True:
            continue
        try:
            parser.parse(body, 72, t.get_fontproperties())
        except ValueError:
            t.set_parse_math(False)


__all__ = [
    "FIGURE_SUFFIXES",
    "OutputBatch",
    "OutputError",
    "PendingOutputs",
    "atomic_write",
    "check_distinct",
    "check_output_path",
    "deferred_outputs",
    "make_output_directory",
    "pending_outputs",
    "same_file_key",
    "save_figure",
    "write_text",
]
