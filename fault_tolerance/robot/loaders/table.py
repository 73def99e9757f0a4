"""Reading the project's CSV files: '#' comment lines with 'key: value' metadata, a header."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fault_tolerance.errors import InputError, TableFormatError, undecodable


@dataclass(frozen=True)
class CsvTable:
    """A parsed CSV file.

    Attributes:
        path: the file.
        meta: lower-case keys of '# key: value' comment lines.
        header: lower-case column names, or None for a plain numeric matrix.
        rows: the data rows (stripped strings), each with its 1-based line number.
    """

    path: str
    meta: dict[str, str]
    header: tuple[str, ...] | None
    rows: tuple[tuple[int, tuple[str, ...]], ...]


def is_number(text: str) -> bool:
    """True when ``text`` parses as a float (a number cell rather than a name)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def is_complex(text: str) -> bool:
    """True when ``text`` is a complex number but not a real one (``1+2j``, ``(1+2j)``, ``3j``)."""
    if is_number(text) or not any(ch.isdigit() for ch in text):  # complex("j") is 1j
        return False
    try:
        complex(text.replace(" ", ""))
    except ValueError:
        return False
    return True


def _complex_message(text: str, column: str) -> str:
    return (f"complex value {text!r} in column {column}: the entries must be real numbers "
            "(a Jacobian, DH or strut table of a real mechanism)")


def read_csv(path: str | Path) -> CsvTable:
    """Read a CSV file with optional '#' comments and an optional header row.

    Raises:
        InputError: the file cannot be read.
        TableFormatError: it has no data rows, or rows of different lengths.
    """
    if not str(path).strip():  # Path("") is "." (read as "a directory")
        raise InputError(f"expected the name of a CSV file, got {str(path)!r}")
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")  # spreadsheets write a byte-order mark
    except UnicodeDecodeError as e:
        raise InputError(f"cannot read {str(p)!r}: it is not a UTF-8 text table "
                         f"({undecodable(e)}); save it as comma-separated text in UTF-8") from e
    except OSError as e:
        raise InputError(f"cannot read {str(p)!r}: {e}") from e
    meta: dict[str, str] = {}
    header: tuple[str, ...] | None = None
    rows: list[tuple[int, tuple[str, ...]]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            body = stripped.lstrip("#").strip()
            if ":" in body:
                key, value = body.split(":", 1)
                meta.setdefault(key.strip().lower(), value.strip())
            continue
        if header is None and not rows and "," not in stripped:
            for sep, what in ((";", "semicolons"), ("\t", "tabs")):
                if sep in stripped:
                    raise TableFormatError(
                        str(p), f"the values are separated by {what} ({sep!r}); "
                        "fault-tolerance reads comma-separated files: save it with commas",
                        lineno)
        cells = tuple(c.strip() for c in next(csv.reader(io.StringIO(stripped))))
        if header is None and not rows and not all(is_number(c) for c in cells if c):
            for k, c in enumerate(cells):
                if is_complex(c):  # a data row of a complex matrix, not a header
                    raise TableFormatError(str(p), _complex_message(c, repr(str(k + 1))), lineno)
            header = tuple(c.lower() for c in cells)
            if len(set(header)) != len(header):
                raise TableFormatError(str(p), f"duplicate column names in {cells}", lineno)
            continue
        rows.append((lineno, cells))
    if not rows:
        raise TableFormatError(str(p), "the table has no data rows")
    width = len(header) if header is not None else len(rows[0][1])
    for lineno, cells in rows:
        if len(cells) != width:
            raise TableFormatError(
                str(p), f"ragged row: {len(cells)} values where {width} are expected", lineno
            )
    return CsvTable(str(p), meta, header, tuple(rows))


def check_distinct_names(table: CsvTable, names: Sequence[str], what: str) -> None:
    """Refuse a table whose ``name`` column (one name per row) repeats a name.

    ``what``: ``"joint"`` or ``"strut"``, for the message, which names the lines.
    """
    first: dict[str, int] = {}
    for name, (ln, _) in zip(names, table.rows):
        if name in first:
            raise TableFormatError(
                table.path, f"{what} names in column 'name' must be distinct: {name!r} is on "
                f"lines {first[name]} and {ln}", ln
            )
        first[name] = ln


def parse_float(table: CsvTable, lineno: int, column: str, text: str, allow_empty: bool = False,
                default: float = math.nan) -> float:
    """Parse one numeric cell; empty cells give ``default`` when ``allow_empty``."""
    if text == "":
        if allow_empty:
            return default
        raise TableFormatError(table.path, f"empty value in column {column!r}", lineno)
    try:
        value = float(text)
    except ValueError as e:
        if is_complex(text):
            raise TableFormatError(table.path, _complex_message(text, repr(column)),
                                   lineno) from e
        raise TableFormatError(
            table.path, f"non-numeric value {text!r} in column {column!r}", lineno
        ) from e
    if not math.isfinite(value):
        raise TableFormatError(
            table.path, f"value {text!r} in column {column!r} is not finite", lineno
        )
    return value


def numeric_columns(table: CsvTable, required: tuple[str, ...], what: str,
                    optional: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """The required numeric columns of a table with a header, as float arrays.

    Raises:
        TableFormatError: a column is missing or a value is not a finite number.
    """
    if table.header is None:
        raise TableFormatError(
            table.path, f"a {what} needs a header row naming the columns {','.join(required)}"
        )
    missing = [c for c in required if c not in table.header]
    if missing:
        raise TableFormatError(
            table.path,
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}; a {what} "
            f"needs columns {','.join(required)}"
            + (f" (optional: {','.join(optional)})" if optional else "")
            + f"; found {','.join(table.header)}",
        )
    out = {}
    for c in required:
        k = table.header.index(c)
        out[c] = np.array([parse_float(table, ln, c, cells[k]) for ln, cells in table.rows])
    return out
