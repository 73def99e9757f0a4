"""Gough-Stewart platforms given by their strut lines (the paper's Tables I and III).

Strut i runs along the unit direction n_i through the point r_i closest to the origin.
Row i of the inverse Jacobian M is [n_i, r_i x n_i]; the analyzed matrix is J = M^T
(6, n). A hard or torque failure of strut i removes row i of M (column i of J).

A strut table has the columns ``nx,ny,nz,rx,ry,rz`` (infinite lines) and, optionally,
``tb,tp``: the signed positions along n_i, measured from r_i, of the base and the platform
attachment points, b_i = r_i + tb_i n_i and p_i = r_i + tp_i n_i (strut length |tp_i - tb_i|),
so a platform can be built from it. Alternatively a table gives the attachment points
themselves, ``bx,by,bz,px,py,pz``, and the lines are derived. An optional ``name`` column
names the struts (distinct names; an empty cell is ``strut<i>``). Parsed strut arrays are (n, 6)
rows [n_i, r_i], or (n, 8) rows [n_i, r_i, tb_i, tp_i] when attachment points are known.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.printable import comment_lines
from fault_tolerance.errors import TableFormatError
from fault_tolerance.robot.loaders.table import (
    CsvTable,
    check_distinct_names,
    numeric_columns,
    read_csv,
)

STRUT_COLUMNS = ("nx", "ny", "nz", "rx", "ry", "rz")
#: Optional columns: attachment positions along each line (base, platform).
ATTACHMENT_COLUMNS = ("tb", "tp")
#: The alternative layout: base and platform attachment points.
POINT_COLUMNS = ("bx", "by", "bz", "px", "py", "pz")
#: Directions whose norm differs from 1 by more than this are rejected (tables are rounded).
NORM_TOL = 0.02
#: Struts of this length (m) or less are refused: coincident attachment points.
ZERO_LENGTH = 1e-12


def is_strut_header(header: Sequence[str]) -> bool:
    """True when a header names strut columns (lines or attachment points)."""
    return bool(set(STRUT_COLUMNS + POINT_COLUMNS) & set(header))


def inverse_jacobian(struts: np.ndarray) -> np.ndarray:
    """The inverse Jacobian M (n, 6) of strut lines (n, 6 or 8) = [n_i, r_i, ...]."""
    s = np.asarray(struts, dtype=float)
    n = s[:, :3] / np.linalg.norm(s[:, :3], axis=1, keepdims=True)
    return np.hstack([n, np.cross(s[:, 3:6], n)])


def struts_from_points(base: np.ndarray, platform: np.ndarray) -> np.ndarray:
    """Strut rows [n_i, r_i, tb_i, tp_i] (n, 8) of the struts from base_i to platform_i.

    Args:
        base: (n, 3) base attachment points.
        platform: (n, 3) platform attachment points (distinct from the base points).

    Raises:
        ValueError: a strut of zero length.
    """
    b = np.asarray(base, dtype=float).reshape(-1, 3)
    p = np.asarray(platform, dtype=float).reshape(-1, 3)
    length = np.linalg.norm(p - b, axis=1)
    if np.any(length <= ZERO_LENGTH):
        k = int(np.argmin(length))
        raise ValueError(f"strut {k + 1} has coincident base and platform points")
    n = (p - b) / length[:, None]
    tb = -np.sum(b * n, axis=1)  # r = b + tb' n with tb' = -(b . n); b = r + tb n
    r = b + tb[:, None] * n
    return np.column_stack([n, r, -tb, -tb + length])


def attachment_points(struts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Base points (n, 3), platform points (n, 3) and strut lengths (n,) of (n, 8) struts.

    Raises:
        ValueError: the struts have no attachment positions (only 6 columns).
    """
    s = np.asarray(struts, dtype=float)
    if s.shape[1] < 8:
        raise ValueError("the strut table has no attachment positions (columns tb, tp)")
    n = s[:, :3] / np.linalg.norm(s[:, :3], axis=1, keepdims=True)
    base = s[:, 3:6] + s[:, 6:7] * n
    top = s[:, 3:6] + s[:, 7:8] * n
    return base, top, np.abs(s[:, 7] - s[:, 6])


def parse_struts(table: CsvTable) -> np.ndarray:
    """Parse a strut table into (n, 6) [n_i, r_i] or (n, 8) [n_i, r_i, tb_i, tp_i] rows.

    Raises:
        TableFormatError: missing or unknown columns, |n_i| != 1, or a zero-length strut.
    """
    header = tuple(table.header or ())
    if set(POINT_COLUMNS) & set(header) and not set(STRUT_COLUMNS) & set(header):
        cols = numeric_columns(table, POINT_COLUMNS, "strut attachment table")
        extra = [c for c in header if c not in POINT_COLUMNS + ("name",)]
        if extra:
            raise TableFormatError(
                table.path, f"unknown column {extra[0]!r}; attachment columns are "
                f"{','.join(POINT_COLUMNS)}"
            )
        pts = np.column_stack([cols[c] for c in POINT_COLUMNS])
        try:
            return struts_from_points(pts[:, :3], pts[:, 3:])
        except ValueError as e:
            raise TableFormatError(table.path, str(e)) from e
    has_attach = any(c in header for c in ATTACHMENT_COLUMNS)
    required = STRUT_COLUMNS + (ATTACHMENT_COLUMNS if has_attach else ())
    cols = numeric_columns(table, required, "strut table", optional=ATTACHMENT_COLUMNS)
    extra = [c for c in header if c not in STRUT_COLUMNS + ATTACHMENT_COLUMNS + ("name",)]
    if extra:
        raise TableFormatError(
            table.path, f"unknown column {extra[0]!r}; strut columns are "
            f"{','.join(STRUT_COLUMNS)} (optional: {','.join(ATTACHMENT_COLUMNS)}), or "
            f"{','.join(POINT_COLUMNS)}"
        )
    struts = np.column_stack([cols[c] for c in required])
    _check_lines(table, struts)
    return struts


def _check_lines(table: CsvTable, struts: np.ndarray) -> None:
    """Refuse a row whose direction is not a unit vector or whose strut has zero length.

    ``struts``: the (n, 6) or (n, 8) rows of ``table``; the length |tp - tb| (m) is checked
    when the attachment columns are present, as :func:`struts_from_points` checks points.
    """
    norms = np.linalg.norm(struts[:, :3], axis=1)
    for k, (ln, _) in enumerate(table.rows):
        if abs(norms[k] - 1.0) > NORM_TOL:
            raise TableFormatError(
                table.path, f"strut direction (nx, ny, nz) must be a unit vector, |n| = "
                f"{norms[k]:.4g}", ln
            )
        if struts.shape[1] >= 8 and abs(struts[k, 7] - struts[k, 6]) <= ZERO_LENGTH:
            raise TableFormatError(
                table.path, f"strut {k + 1} has zero length: tb = {struts[k, 6]:g} and tp = "
                f"{struts[k, 7]:g} put its base and platform points at the same place; give "
                "tp != tb (the strut length is |tp - tb|)", ln
            )


def load_struts(path: str | Path, name: str | None = None) -> Any:
    """Load a strut table file into a constant-Jacobian :class:`Mechanism`."""
    from fault_tolerance.robot.mechanism import Mechanism

    table = read_csv(path)
    struts = parse_struts(table)
    n = struts.shape[0]
    names = tuple(f"strut{i + 1}" for i in range(n))
    if table.header and "name" in table.header:
        k = table.header.index("name")
        given = tuple(cells[k] or names[i] for i, (_, cells) in enumerate(table.rows))
        check_distinct_names(table, given, "strut")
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
    """The text of a strut table file (full-precision floats) that :func:`load_struts` reads.

    (n, 8) struts are written with their attachment columns ``tb,tp``.
    """
    s = np.asarray(struts, dtype=float)
    lines = comment_lines(comments, name=name)
    lines.append(",".join(STRUT_COLUMNS + (ATTACHMENT_COLUMNS if s.shape[1] >= 8 else ())))
    lines += [",".join(repr(float(v)) for v in row) for row in s]
    return "\n".join(lines) + "\n"
