"""Tables as files: Parquet, CSV or NPZ by the suffix, checked before any work, written atomically.

A table is named columns of equal length (``{name: (R,) array or list}``) with optional
string metadata. The three formats:

* ``.parquet``: columnar and typed, readable by pandas, polars, DuckDB and Spark without this
  package; the metadata is the schema metadata. Needs pyarrow, the ``parquet`` extra
  (``pip install 'fault-tolerance[parquet]'``): :func:`check_table_output` refuses the path
  up front when pyarrow cannot be imported, so that a command fails before its work, not
  after it.
* ``.csv``: a first line ``# key: value; key: value`` with the metadata (a value holding
  ``;``, a line break or a leading quote JSON-quoted), the header, one row per line; floats
  written with ``repr`` (shortest round trip).
* ``.npz``: numpy's compressed archive, no extra dependency; each metadata entry is a 0-d
  string array beside the columns.

:func:`write_table` stages the file next to its target and renames it (see
:mod:`fault_tolerance.io.files`); :func:`read_table` reads all three back.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.io.files import OutputError, atomic_write, check_output_path

#: Table format of each suffix.
FORMATS = {".parquet": "parquet", ".csv": "csv", ".npz": "npz"}
#: Every suffix :func:`write_table` understands.
TABLE_SUFFIXES = tuple(FORMATS)
#: What to install for Parquet.
PARQUET_EXTRA = "pip install 'fault-tolerance[parquet]'"

Columns = Mapping[str, Any]


def table_format(path: str | os.PathLike) -> str:
    """``"parquet"``, ``"csv"`` or ``"npz"`` from the suffix of ``path``.

    Raises:
        OutputError: another suffix.
    """
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise OutputError(path, f"the name must end with {' or '.join(TABLE_SUFFIXES)}")
    return fmt


def check_table_output(
    path: str | os.PathLike, suffixes: tuple[str, ...] = TABLE_SUFFIXES
) -> Path:
    """Check, before any work, that a table can be written to ``path``.

    The checks of :func:`~fault_tolerance.io.files.check_output_path` (directory, an
    existing target, the suffix among ``suffixes``), and for ``.parquet`` that pyarrow can
    be imported.

    Returns:
        The path that will be written.

    Raises:
        OutputError: the path cannot be written, or pyarrow is missing (the message names
            the extra to install and the other formats).
    """
    p = check_output_path(path, suffixes)
    if table_format(p) == "parquet":
        _require_pyarrow(path, suffixes)
    return p


def _require_pyarrow(path: str | os.PathLike, suffixes: tuple[str, ...]) -> None:
    """Raise the OutputError naming the ``parquet`` extra when pyarrow cannot be imported."""
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError as e:
        others = " or ".join(s for s in suffixes if s != ".parquet")
        instead = f" (or write a {others} file)" if others else ""
        raise OutputError(path, f"Parquet needs pyarrow: {PARQUET_EXTRA}{instead}") from e


def _checked(columns: Columns, metadata: Mapping[str, str]) -> dict[str, np.ndarray | list]:
    """The columns as arrays or lists of one length; metadata keys that are no column."""
    out: dict[str, np.ndarray | list] = {}
    for name, values in columns.items():
        out[str(name)] = values if isinstance(values, list) else np.asarray(values)
    lengths = {name: len(v) for name, v in out.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"table columns of different lengths: {lengths}")
    clash = sorted(set(out) & set(metadata))
    if clash:
        raise ValueError(f"metadata keys that are also columns: {clash}")
    return out


def write_table(
    path: str | os.PathLike,
    columns: Columns,
    metadata: Mapping[str, str] | None = None,
    format: str | None = None,
) -> Path:
    """Write a table to ``path`` atomically (inside the CLI: when the command's stdout is out).

    Args:
        path: the target; checked as by :func:`check_table_output`.
        columns: name -> (R,) values (arrays or lists), all of one length R.
        metadata: string key -> string value, stored with the table (see the module).
        format: ``"parquet"``, ``"csv"`` or ``"npz"``; default from the suffix.

    Returns:
        The path written (a symlink's target).
    """
    writers = {"parquet": _write_parquet, "csv": _write_csv, "npz": _write_npz}
    fmt = table_format(path) if format is None else format
    if fmt not in writers:
        raise ValueError(f"unknown table format {fmt!r}; known: {', '.join(writers)}")
    p = check_output_path(path)
    if fmt == "parquet":
        _require_pyarrow(path, TABLE_SUFFIXES)
    meta = {str(k): str(v) for k, v in (metadata or {}).items()}
    cols = _checked(columns, meta)
    return atomic_write(p, lambda tmp: writers[fmt](tmp, cols, meta))


def _write_parquet(tmp: str, cols: dict, meta: dict[str, str]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(cols)
    if meta:
        table = table.replace_schema_metadata({k.encode(): v.encode() for k, v in meta.items()})
    pq.write_table(table, tmp)


def _write_csv(tmp: str, cols: dict, meta: dict[str, str]) -> None:
    lists = [c.tolist() if isinstance(c, np.ndarray) else c for c in cols.values()]
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        if meta:
            fh.write("# " + "; ".join(f"{k}: {_comment_value(v)}" for k, v in meta.items())
                     + "\n")
        w = csv.writer(fh)
        w.writerow(list(cols))
        for row in zip(*lists):
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])


def _write_npz(tmp: str, cols: dict, meta: dict[str, str]) -> None:
    # dict[str, Any]: numpy's stub has allow_pickle: bool among savez's keywords
    arrays: dict[str, Any] = {k: np.asarray(v) for k, v in cols.items()}
    notes: dict[str, Any] = {k: np.array(v) for k, v in meta.items()}
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays, **notes)


def read_table(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read a table written by :func:`write_table`: (columns as arrays, metadata)."""
    p = Path(path)
    fmt = table_format(p)
    if fmt == "npz":
        with np.load(p) as data:
            arrays = {k: data[k] for k in data.files}
        meta = {k: str(a) for k, a in arrays.items() if a.ndim == 0}
        return {k: a for k, a in arrays.items() if a.ndim}, meta
    if fmt == "csv":
        return _read_csv(p)
    import pyarrow.parquet as pq

    table = pq.read_table(p)
    raw = table.schema.metadata or {}
    meta = {k.decode(): v.decode() for k, v in raw.items()}
    return {name: _array(table.column(name)) for name in table.column_names}, meta


def _array(column: Any) -> np.ndarray:
    """A pyarrow column as a numpy array; strings as a str array (as the other formats)."""
    import pyarrow as pa

    if pa.types.is_string(column.type) or pa.types.is_large_string(column.type):
        return np.array(column.to_pylist(), dtype=str)
    return column.to_numpy()


def _comment_value(value: str) -> str:
    """A metadata value as written in the CSV comment: JSON-quoted if it could be misread."""
    plain = ";" not in value and "\n" not in value and "\r" not in value
    return value if plain and not value.startswith('"') else json.dumps(value)


def _comment_metadata(line: str) -> dict[str, str]:
    """The metadata of a ``# key: value; key: "quoted; value"`` line."""
    meta: dict[str, str] = {}
    rest = line[2:].rstrip("\r\n")
    while rest:
        key, _, rest = rest.partition(": ")
        if rest.startswith('"'):
            meta[key], end = json.JSONDecoder().raw_decode(rest)
            rest = rest[end:].removeprefix("; ")
        else:
            meta[key], _, rest = rest.partition("; ")
    return meta


def _read_csv(p: Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    with open(p, newline="", encoding="utf-8") as fh:
        first = fh.readline()
        meta = _comment_metadata(first) if first.startswith("# ") else {}
        if not meta:
            fh.seek(0)
        rows = list(csv.reader(fh))
    header, body = (rows[0], rows[1:]) if rows else ([], [])
    return {name: _typed([r[k] for r in body]) for k, name in enumerate(header)}, meta


def _typed(values: Sequence[str]) -> np.ndarray:
    """A CSV column as bool, int, float or str values, the first type that reads them all."""
    if values and all(v in ("True", "False") for v in values):
        return np.array([v == "True" for v in values])
    for kind in (int, float):
        try:
            return np.array([kind(v) for v in values])
        except ValueError:
            continue
    return np.array(values)


__all__ = [
    "FORMATS",
    "PARQUET_EXTRA",
    "TABLE_SUFFIXES",
    "check_table_output",
    "read_table",
    "table_format",
    "write_table",
]
