"""Gough-Stewart platforms given by their strut lines (the paper's Tables I and III).

Strut i runs along the unit direction n_i through the point r_i closest to the origin.
Row i of the inverse Jacobian M is [n_i, r_i x n_i]; the analyzed matrix is J = M^T
(6, n). A hard or torque failure of strut i removes row i of M (column i of J).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import TableFormatError
from .table import CsvTable, numeric_columns, read_csv

STRUT_COLUMNS = ("nx", "ny", "nz", "rx", "ry", "rz")
#: Directions whose norm differs from 1 by more than this are rejected (tables are rounded).
NORM_TOL = 0.02


def is_strut_header(header: Sequence[str]) -> bool:
    """True when a header names strut columns."""
    return bool(set(STRUT_COLUMNS) & set(header))


def inverse_jacobian(struts: np.ndarray) -> np.ndarray:
    """The inverse Jacobian M (n, 6) of strut lines (n, 6) = [n_i, r_i]; n_i are normalized."""
    s = np.asarray(struts, dtype=float)
    n = s[:, :3] / np.linalg.norm(s[:, :3], axis=1, keepdims=True)
    return np.hstack([n, np.cross(s[:, 3:], n)])


def parse_struts(table: CsvTable) -> np.ndarray:
    """Parse a strut table into an (n, 6) array [n_i, r_i], checking |n_i| = 1."""
    cols = numeric_columns(table, STRUT_COLUMNS, "strut table")
    extra = [c for c in (table.header or ()) if c not in STRUT_COLUMNS + ("name",)]
    if extra:
        raise TableFormatError(
            table.path, f"unknown column {extra[0]!r}; strut columns are {','.join(STRUT_COLUMNS)}"
        )
    struts = np.column_stack([cols[c] for c in STRUT_COLUMNS])
    norms = np.linalg.norm(struts[:, :3], axis=1)
    for k, (ln, _) in enumerate(table.rows):
        if abs(norms[k] - 1.0) > NORM_TOL:
            raise TableFormatError(
                table.path, f"strut direction (nx, ny, nz) must be a unit vector, |n| = "
                f"{norms[k]:.4g}", ln
            )
    return struts


def load_struts(path: str | Path, name: str | None = None) -> Any:
    """Load a strut table file into a constant-Jacobian :class:`Mechanism`."""
    from ..mechanism import Mechanism

    table = read_csv(path)
    struts = parse_struts(table)
    n = struts.shape[0]
    names = tuple(f"strut{i + 1}" for i in range(n))
    if table.header and "name" in table.header:
        k = table.header.index("name")
        given = tuple(cells[k] or names[i] for i, (_, cells) in enumerate(table.rows))
        if len(set(given)) == n:
            names = given
    return Mechanism(
        name=name or table.meta.get("name") or Path(path).stem,
        source="struts",
        joint_names=names,
        joint_types=("strut",) * n,
        q0=np.zeros(n),
        lower=np.full(n, -np.inf),
        upper=np.full(n, np.inf),
        matrix=inverse_jacobian(struts).T,
        struts=struts,
    )


def format_strut_table(
    struts: np.ndarray, *, name: str | None = None, comments: Sequence[str] = ()
) -> str:
    """The text of a strut table file (full-precision floats) that :func:`load_struts` reads."""
    s = np.asarray(struts, dtype=float)
    lines = [f"# {c}" for c in comments]
    if name:
        lines.append(f"# name: {name}")
    lines.append(",".join(STRUT_COLUMNS))
    lines += [",".join(repr(float(v)) for v in row) for row in s]
    return "\n".join(lines) + "\n"
