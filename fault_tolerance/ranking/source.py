"""What ``rank`` ranks: one optimal line Jacobian, from a design, a file, a built-in or an arm."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.design.realize import lines_from_jacobian
from fault_tolerance.errors import InputError, undecodable

#: Line tolerance for Jacobians read from files (the paper's eqs. 11 and 26 have 3 decimals).
FILE_LINE_TOL = 5e-3


@dataclass(frozen=True, eq=False)
class RankSource:
    """The Jacobian whose column orders are ranked.

    Attributes:
        name: a display name (file stem, built-in name or ``design-<n>r``).
        jacobian: (6, n) line Jacobian [d_i; m_i], directions unit and moments exactly
            orthogonal to them (cleaned by :func:`lines_from_jacobian`).
        raw: (6, n) the Jacobian as given.
    """

    name: str
    jacobian: np.ndarray
    raw: np.ndarray

    @property
    def n(self) -> int:
        """Number of columns (joints)."""
        return int(self.jacobian.shape[1])


#: Smallest sigma_min / sigma_max of a ranked Jacobian: below it the design has rank < 6,
#: w(J) = 0 and rho is undefined (its realized arms cannot reproduce it).
RANK_TOL = 1e-9


def _numbers(name: str, J: Any) -> np.ndarray:
    """``J`` as a float array: rows of numbers of one length (JSON gives anything)."""
    if isinstance(J, np.ndarray) and J.dtype.kind in "fiub":
        return J.astype(float)
    rows = J if isinstance(J, (list, tuple)) else None
    if rows is None or not all(isinstance(r, (list, tuple, np.ndarray)) for r in rows):
        raise InputError(f"{name}: the jacobian must be a list of 6 rows of numbers, got "
                         f"{type(J).__name__ if rows is None else 'a list of non-rows'}")
    lengths = {len(r) for r in rows}
    if len(lengths) > 1:
        raise InputError(f"{name}: the jacobian's rows have different lengths "
                         f"({', '.join(str(len(r)) for r in rows)}); each row has n numbers")
    bad = [v for r in rows for v in r if isinstance(v, bool) or not isinstance(
        v, (int, float, np.number))]
    if bad:
        raise InputError(f"{name}: the jacobian holds {bad[0]!r}, which is not a number")
    return np.array(rows, dtype=float).reshape(len(rows), -1)


def _clean(name: str, J: Any, tol: float) -> RankSource:
    raw = _numbers(name, J)
    if raw.ndim != 2 or raw.shape[0] != 6 or raw.shape[1] < 7:
        raise InputError(
            f"{name}: rank needs a 6 x n line Jacobian with n >= 7 columns [direction; moment], "
            f"got shape {raw.shape}"
        )
    if not np.all(np.isfinite(raw)):
        raise InputError(f"{name}: the jacobian has non-finite entries (NaN or infinity)")
    d, m = lines_from_jacobian(raw, tol)
    J = np.vstack([d.T, m.T])
    s = np.linalg.svd(J, compute_uv=False)
    if not s[-1] > RANK_TOL * s[0]:
        rank = int(np.sum(s > RANK_TOL * s[0]))
        raise InputError(f"{name}: the Jacobian has rank {rank} < 6 (sigma_min / sigma_max "
                         f"= {s[-1] / s[0]:.1e}): w(J) = 0 and rho is undefined, so no arm "
                         "realizes it as a fault-tolerant design")
    return RankSource(name=name, jacobian=J, raw=raw)


def _from_design_dict(name: str, data: dict) -> RankSource:
    if "jacobian" not in data:
        raise InputError(f"{name}: a design result has a 'jacobian' entry; this JSON has none")
    m = data.get("m", 6)
    if isinstance(m, bool) or not isinstance(m, int):
        raise InputError(f"{name}: the design's 'm' must be the integer 6, got {m!r} "
                         f"({type(m).__name__})")
    if m != 6:
        raise InputError(f"{name}: rank needs a spatial design (m = 6), got m = {m}")
    return _clean(name, data["jacobian"], 1e-6)


def resolve_source(
    source: Any, *, design_failures: int = 1, seed: int = 0, tol: float | None = None
) -> RankSource:
    """The line Jacobian of a rank source.

    Args:
        source: a (6, n) array; a :class:`~fault_tolerance.Design` or its ``to_dict()``; an
            int n (designs an optimal n-joint robot with :func:`~fault_tolerance.design_robot`);
            a path to a design ``*.json``; a Jacobian CSV or built-in Jacobian
            (``eq11-jacobian``, ``eq26-jacobian``); or a serial arm (its joint axes at q0,
            from the world-frame Jacobian [linear; angular] = [m; d]).
        design_failures: the K of the design made for an int source.
        seed: the design's seed for an int source.
        tol: line tolerance (default 1e-6 for arrays and designs, 5e-3 for files).

    Raises:
        InputError: not a 6 x n line Jacobian, or an unreadable source.
    """
    from fault_tolerance.design import Design, design_robot

    if isinstance(source, (int, np.integer)) and not isinstance(source, bool):
        n = int(source)
        if n < 7:
            raise InputError(f"rank designs a spatial robot with n >= 7 joints, got n = {n}")
        design = design_robot(n, 6, max(1, min(int(design_failures), n - 6)), seed=seed)
        if not design.success:
            raise InputError(f"the design of a robot with {n} joints failed: {design.message}")
        return _clean(f"design-{n}r", design.jacobian, 1e-6 if tol is None else tol)
    if isinstance(source, Design):
        return _clean(f"design-{source.n}r", source.jacobian, 1e-6 if tol is None else tol)
    if isinstance(source, dict):
        return _from_design_dict("design", source)
    if isinstance(source, np.ndarray):
        return _clean("jacobian", source, 1e-6 if tol is None else tol)
    text = str(source)
    path = Path(text).expanduser()
    if path.suffix.lower() == ".json":
        if not path.is_file():
            raise InputError(f"design file not found: {text!r}")
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError as e:
            raise InputError(f"cannot read the design JSON {text!r}: it is not UTF-8 text "
                             f"({undecodable(e)}); give a design result's JSON (what the design "
                             "command writes as JSON)") from e
        except (OSError, ValueError) as e:
            raise InputError(f"cannot read the design JSON {text!r}: {e}") from e
        except RecursionError as e:
            raise InputError(f"cannot read the design JSON {text!r}: it is nested too "
                             "deeply to be a design result") from e
        if not isinstance(data, dict):
            raise InputError(f"{text!r} is not a design result (a JSON object, got a "
                             f"{type(data).__name__})")
        return _from_design_dict(path.stem, data)
    from fault_tolerance.robot.loaders import load

    mech = load(source)
    t = FILE_LINE_TOL if tol is None else tol
    if mech.matrix is not None and mech.source == "jacobian":
        return _clean(mech.name, mech.matrix, t)
    if mech.has_kinematics and mech.m == 6:
        Jw = mech.jacobian(mech.q0, reference="world")
        return _clean(mech.name, np.vstack([Jw[3:], Jw[:3]]), 1e-9 if tol is None else tol)
    raise InputError(
        f"{mech.name} ({mech.source}) is not a line Jacobian or a spatial serial arm; rank "
        "takes a design result, a Jacobian CSV (eq11-jacobian, eq26-jacobian) or a DH/URDF arm"
    )


__all__ = ["FILE_LINE_TOL", "RANK_TOL", "RankSource", "resolve_source"]
