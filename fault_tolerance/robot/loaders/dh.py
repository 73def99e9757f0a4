"""Denavit-Hartenberg tables: read, build into a Pinocchio model, write.

File format (CSV): '#' comment lines, among them ``# convention: standard`` (default;
row i gives alpha_i, a_i, theta_i, d_i with T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i))
or ``# convention: modified`` (Craig; row i gives alpha_{i-1}, a_{i-1}, theta_i, d_i with
T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)), ``# name: ...`` and
``# base: x y z roll pitch yaw`` (the base transform, metres and radians, rotation
R = Rz(yaw) Ry(pitch) Rx(roll) as ``pin.rpy.rpyToMatrix``). Then a header row naming the
columns: required ``alpha,a,theta,d`` (radians, metres, any order); optional ``type``
(``R`` revolute, default, or ``P`` prismatic), ``lower``, ``upper`` (joint limits; empty
means unlimited; a joint has both or neither) and ``name``. The joint variable adds
to theta (R) or to d (P). Angle values beyond 2 pi in magnitude (alpha, theta, a revolute
joint's limits) give a warning: a table in degrees read as radians is another robot.

Optional link inertias (needed only for free-swinging failures): ``mass`` (kg, > 0) and
``com_x, com_y, com_z`` (m), ``inertia_xx, inertia_yy, inertia_zz, inertia_xy,
inertia_xz, inertia_yz`` (kg m^2, about the centre of mass; a symmetric positive
semi-definite tensor), all in the frame of the row's joint (z = its axis, moving with it;
for the standard convention the link extends along its x axis by ``a``). Empty com and
inertia cells are 0; when ``mass`` is absent the model has placeholder inertias and
``Mechanism.mass_matrix`` refuses it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.printable import comment_lines
from fault_tolerance.errors import FaultToleranceWarning, TableFormatError
from fault_tolerance.robot.loaders.table import (
    CsvTable,
    check_distinct_names,
    parse_float,
    read_csv,
)

DH_COLUMNS = ("alpha", "a", "theta", "d")
DH_INERTIA = ("mass", "com_x", "com_y", "com_z", "inertia_xx", "inertia_yy", "inertia_zz",
              "inertia_xy", "inertia_xz", "inertia_yz")
DH_OPTIONAL = ("type", "lower", "upper", "name") + DH_INERTIA
TIP_FRAME = "tip"
#: Angles (rad) beyond this in magnitude give the degrees warning: 2 pi, and a little more
#: for limits of +-2 pi rounded up (6.2832).
DEGREES_HINT = 2.0 * math.pi + 1e-3


def is_dh_header(header: Sequence[str]) -> bool:
    """True when a header looks like a DH table (it names theta or alpha)."""
    return bool({"theta", "alpha"} & set(header))


def _se3(matrix: np.ndarray) -> Any:
    import pinocchio as pin

    return pin.SE3(np.array(matrix[:3, :3]), np.array(matrix[:3, 3]))


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def base_matrix(base: Any) -> np.ndarray:
    """A (4, 4) base transform from a (4, 4) matrix or 6 numbers x y z roll pitch yaw."""
    import pinocchio as pin

    arr = np.asarray(base, dtype=float)
    if arr.shape == (4, 4):
        return arr.copy()
    if arr.shape == (6,):
        T = np.eye(4)
        T[:3, :3] = pin.rpy.rpyToMatrix(*arr[3:])
        T[:3, 3] = arr[:3]
        return T
    raise ValueError(f"a base transform is a (4, 4) matrix or 6 numbers, got shape {arr.shape}")


def parse_dh(table: CsvTable) -> dict:
    """Parse a DH table into a dict: convention, alpha, a, theta, d, type, lower, upper, names."""
    path = table.path
    header = _check_header(table)
    convention = table.meta.get("convention", "standard").lower()
    if convention not in ("standard", "modified"):
        raise TableFormatError(
            path, f"unknown convention {convention!r}; use 'standard' or 'modified'"
        )
    col = {c: header.index(c) for c in header}
    out: dict[str, Any] = {c: [] for c in DH_COLUMNS + ("type", "lower", "upper", "names")}
    for i, (ln, cells) in enumerate(table.rows):
        for key, value in _parse_row(table, col, i, ln, cells).items():
            out[key].append(value)
    check_distinct_names(table, out["names"], "joint")
    inertias = _parse_inertias(table, col)
    result = {
        "convention": convention,
        "alpha": np.array(out["alpha"]),
        "a": np.array(out["a"]),
        "theta": np.array(out["theta"]),
        "d": np.array(out["d"]),
        "type": tuple(out["type"]),
        "lower": np.array(out["lower"]),
        "upper": np.array(out["upper"]),
        "names": tuple(out["names"]),
        "base": _parse_base(table),
    }
    if inertias is not None:
        result["inertias"] = inertias
    _warn_degrees(path, result)
    return result


def _warn_degrees(path: str, dh: dict) -> None:
    """Warn when an angle column has values beyond 2 pi in magnitude (likely degrees).

    The angle columns are alpha and theta, and lower and upper of the revolute joints
    (radians); each offending column is named with its value of largest magnitude.
    """
    rot = np.array([t == "R" for t in dh["type"]], dtype=bool)
    columns = {"alpha": dh["alpha"], "theta": dh["theta"], "lower": dh["lower"][rot],
               "upper": dh["upper"][rot]}
    found = []
    for column, values in columns.items():
        finite = values[np.isfinite(values)]
        if finite.size and np.max(np.abs(finite)) > DEGREES_HINT:
            found.append(f"{column} (largest {finite[np.argmax(np.abs(finite))]:g})")
    if found:
        what = ", ".join(found)
        warnings.warn(
            f"{path}: the angle column{'s' if len(found) > 1 else ''} {what} "
            f"{'have' if len(found) > 1 else 'has'} values beyond 2 pi in magnitude: DH "
            "angles are radians, so the table is probably in degrees; convert it "
            "(multiply by pi/180) unless these angles are meant", FaultToleranceWarning,
            stacklevel=3)


def _check_header(table: CsvTable) -> tuple[str, ...]:
    """The table's columns; every required DH column present and none unknown."""
    path = table.path
    header = tuple(table.header or ())
    missing = [c for c in DH_COLUMNS if c not in header]
    if missing:
        raise TableFormatError(
            path,
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}; a DH table "
            f"needs columns {','.join(DH_COLUMNS)} (optional: {','.join(DH_OPTIONAL)}); "
            f"found {','.join(header)}",
        )
    unknown = [c for c in header if c not in DH_COLUMNS + DH_OPTIONAL]
    if unknown:
        raise TableFormatError(
            path,
            f"unknown column {unknown[0]!r}; DH columns are {','.join(DH_COLUMNS + DH_OPTIONAL)}",
        )
    return header


def _parse_row(table: CsvTable, col: dict[str, int], i: int, ln: int,
               cells: Sequence[str]) -> dict[str, Any]:
    """Joint ``i``'s DH parameters, type, limits and name from its row (file line ``ln``)."""
    path = table.path
    row: dict[str, Any] = {c: parse_float(table, ln, c, cells[col[c]]) for c in DH_COLUMNS}
    kind = cells[col["type"]].upper() if "type" in col and cells[col["type"]] else "R"
    if kind not in ("R", "P"):
        raise TableFormatError(
            path, f"joint type {cells[col['type']]!r}: use R (revolute) or P (prismatic)", ln
        )
    lo = parse_float(table, ln, "lower", cells[col["lower"]], True, -math.inf) \
        if "lower" in col else -math.inf
    hi = parse_float(table, ln, "upper", cells[col["upper"]], True, math.inf) \
        if "upper" in col else math.inf
    if lo >= hi:  # as for a URDF joint: lower < upper, or no limit
        raise TableFormatError(
            path, f"lower limit {lo:g} is not below upper limit {hi:g}; a joint needs "
            "lower < upper (leave both empty for no limit)", ln)
    name = cells[col["name"]] if "name" in col and cells[col["name"]] else f"joint{i + 1}"
    if math.isfinite(lo) != math.isfinite(hi):
        raise TableFormatError(path, _one_sided_message(name, kind, lo, hi), ln)
    row.update(type=kind, lower=lo, upper=hi, names=name)
    return row


def _one_sided_message(name: str, kind: str, lo: float, hi: float) -> str:
    """Why a joint with one finite limit (rad or m) is refused, and what would do."""
    side, value, other = ("lower", lo, "upper") if math.isfinite(lo) else ("upper", hi, "lower")
    if kind == "R":
        return (f"revolute joint {name!r} has a {side} limit ({value:g} rad) but no {other} "
                "limit: a revolute joint's limits are both or neither (on its circle one side "
                f"alone bounds nothing); give the {other} limit too, or leave both empty for a "
                "joint that turns freely")
    return (f"prismatic joint {name!r} has a {side} limit ({value:g} m) but no {other} limit: "
            "a joint's limits are both or neither (sampling, search and the joint box need "
            f"both, as a URDF does); give the {other} limit too, or leave both empty")


def _parse_base(table: CsvTable) -> np.ndarray:
    """The (4, 4) base transform of the ``# base: x y z roll pitch yaw`` line (identity)."""
    if "base" not in table.meta:
        return np.eye(4)
    try:
        values = [float(v) for v in table.meta["base"].replace(",", " ").split()]
        if len(values) != 6 or not all(math.isfinite(v) for v in values):
            raise ValueError
    except ValueError as e:
        raise TableFormatError(
            table.path, f"'# base:' needs 6 finite numbers x y z roll pitch yaw, got "
            f"{table.meta['base']!r}"
        ) from e
    return base_matrix(np.array(values))


def _parse_inertias(table: CsvTable, col: dict[str, int]) -> np.ndarray | None:
    """(n, 10) rows [mass, com (3), Ixx, Iyy, Izz, Ixy, Ixz, Iyz] of the inertia columns."""
    present = [c for c in DH_INERTIA if c in col]
    if not present:
        return None
    if "mass" not in col:
        raise TableFormatError(table.path, f"column {present[0]!r} needs a 'mass' column "
                               f"(the inertia columns are {','.join(DH_INERTIA)})")
    rows = []
    for ln, cells in table.rows:
        vals = [parse_float(table, ln, c, cells[col[c]]) if c == "mass" else
                parse_float(table, ln, c, cells[col[c]], True, 0.0) if c in col else 0.0
                for c in DH_INERTIA]
        if vals[0] <= 0:
            raise TableFormatError(table.path, f"mass must be > 0 kg, got {vals[0]:g}", ln)
        tensor = inertia_tensor(np.array(vals))
        eig = np.linalg.eigvalsh(tensor)
        if eig[0] < -1e-12 * max(1.0, abs(eig[-1])):
            raise TableFormatError(
                table.path, "the inertia tensor must be positive semi-definite, got "
                f"eigenvalues {', '.join(f'{e:.3g}' for e in eig)}", ln)
        rows.append(vals)
    return np.array(rows)


def inertia_tensor(row: np.ndarray) -> np.ndarray:
    """The symmetric (3, 3) tensor of a row [mass, com (3), Ixx, Iyy, Izz, Ixy, Ixz, Iyz]."""
    xx, yy, zz, xy, xz, yz = row[4:10]
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


def standard_links(alpha: Any, a: Any, theta: Any, d: Any) -> np.ndarray:
    """Standard DH link transforms Rz(theta) Tz(d) Tx(a) Rx(alpha), shape (..., 4, 4).

    Vectorized over any leading shape of the (equal-shaped) parameter arrays; each entry is
    the one nonzero product of the matrix product (the same floats).
    """
    alpha, a, theta, d = (np.asarray(v, dtype=float) for v in (alpha, a, theta, d))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, ct * a
    T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, st * a
    T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    T[..., 3, 3] = 1.0
    return T


def standard_placements(
    alpha: Any, a: Any, theta: Any, d: Any, base: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Joint placements and tip transform of standard DH chains, batched over rows.

    Args:
        alpha: (..., n) link twists (radians).
        a: (..., n) link lengths.
        theta: (..., n) joint angle offsets (radians).
        d: (..., n) link offsets.
        base: (..., 4, 4) base transforms.

    Returns:
        (placements (..., n, 4, 4), tip (..., 4, 4)): placement i is joint i's frame in the
        frame of joint i - 1 (of the world for i = 0: the base), as :func:`link_transforms`
        gives :func:`build_model`.
    """
    after = standard_links(alpha, a, theta, d)
    placements = np.concatenate([np.asarray(base, dtype=float)[..., None, :, :],
                                 after[..., :-1, :, :]], axis=-3)
    return placements, after[..., -1, :, :]


def link_transforms(dh: dict) -> tuple[list[np.ndarray], np.ndarray]:
    """Fixed transforms of a DH chain: joint placements (each relative to its parent) and tip.

    Returns:
        (placements, tip): placements[i] is the (4, 4) placement of joint i in the frame of
        joint i-1 (of the base for i = 0); tip is the tip frame in the frame of the last joint.
    """
    n = len(dh["alpha"])
    alpha, a, theta, d = dh["alpha"], dh["a"], dh["theta"], dh["d"]
    if dh["convention"] == "standard":
        stacked, tip = standard_placements(alpha, a, theta, d, dh["base"])
        return list(stacked), tip
    before = [_rx(alpha[i]) @ _trans(a[i], 0, 0) for i in range(n)]
    after = [_rz(theta[i]) @ _trans(0, 0, d[i]) for i in range(n)]
    placements = [dh["base"] @ before[0]]
    placements.extend(after[i - 1] @ before[i] for i in range(1, n))
    return placements, after[-1]


def build_model(dh: dict, name: str = "dh_arm") -> Any:
    """Build a ``pin.Model`` of a DH chain: revolute/prismatic z joints, bodies, a tip frame.

    Unlimited revolute joints get the model range [-pi, pi] (one turn, so that
    ``pin.randomConfiguration`` stays finite); unlimited prismatic joints get
    +-10 times the arm's length scale. The mechanism keeps the true (infinite) limits.
    """
    import pinocchio as pin

    from fault_tolerance.robot.loaders.checks import check_joint_count

    check_joint_count(len(dh["alpha"]), f"the DH table {name!r}")
    placements, tip = link_transforms(dh)
    n = len(placements)
    scale = max(1.0, float(np.max(np.abs(np.r_[dh["a"], dh["d"]]))))
    model = pin.Model()
    model.name = name
    parent = 0
    prev_frame = 0
    lower = np.empty(n)
    upper = np.empty(n)
    for i in range(n):
        joint = pin.JointModelRZ() if dh["type"][i] == "R" else pin.JointModelPZ()
        jid = model.addJoint(parent, joint, _se3(placements[i]), dh["names"][i])
        inertia = (pin.Inertia(1.0, np.zeros(3), 1e-3 * np.eye(3)) if dh.get("inertias") is None
                   else pin.Inertia(float(dh["inertias"][i, 0]), np.array(dh["inertias"][i, 1:4]),
                                    inertia_tensor(dh["inertias"][i])))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        joint_frame = model.addJointFrame(jid, prev_frame)
        prev_frame = model.addBodyFrame(f"link{i + 1}", jid, pin.SE3.Identity(), joint_frame)
        span = math.pi if dh["type"][i] == "R" else 10.0 * scale
        lo, hi = dh["lower"][i], dh["upper"][i]
        lower[i] = lo if math.isfinite(lo) else -span
        upper[i] = hi if math.isfinite(hi) else span
        parent = jid
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper
    model.addFrame(pin.Frame(TIP_FRAME, parent, prev_frame, _se3(tip), pin.FrameType.OP_FRAME))
    return model


def load_dh(path: str | Path, task: str = "spatial", name: str | None = None) -> Any:
    """Load a DH table file into a :class:`~fault_tolerance.robot.mechanism.Mechanism`."""
    table = read_csv(path)
    dh = parse_dh(table)
    return dh_mechanism(dh, name or table.meta.get("name") or Path(path).stem, task)


def dh_mechanism(dh: dict, name: str = "dh_arm", task: str = "spatial") -> Any:
    """The :class:`~fault_tolerance.robot.mechanism.Mechanism` of a parsed DH table (no file).

    Args:
        dh: a dict as :func:`parse_dh` returns (convention, alpha, a, theta, d, type,
            lower, upper, names, base).
        name: the robot name.
        task: the task space (see :data:`fault_tolerance.robot.mechanism.TASK_ROWS`).
    """
    from fault_tolerance.robot.mechanism import Mechanism

    model = build_model(dh, name)
    q0 = np.zeros(len(dh["alpha"]))
    types = tuple("revolute" if t == "R" else "prismatic" for t in dh["type"])
    from fault_tolerance.robot.nominal import with_regular_nominal

    return with_regular_nominal(Mechanism(
        name=name,
        source="dh",
        joint_names=tuple(dh["names"]),
        joint_types=types,
        q0=q0,
        lower=np.asarray(dh["lower"], dtype=float),
        upper=np.asarray(dh["upper"], dtype=float),
        task=task,
        model=model,
        tip_frame=TIP_FRAME,
        joint_ids=tuple(range(1, model.njoints)),
        base_q=np.zeros(model.nq),
        dh=dh,
    ))


def format_dh_table(
    alpha: Sequence[float] | np.ndarray,
    a: Sequence[float] | np.ndarray,
    theta: Sequence[float] | np.ndarray,
    d: Sequence[float] | np.ndarray,
    *,
    types: Sequence[str] | None = None,
    names: Sequence[str] | None = None,
    lower: Sequence[float] | np.ndarray | None = None,
    upper: Sequence[float] | np.ndarray | None = None,
    convention: str = "standard",
    name: str | None = None,
    base: Any = None,
    comments: Sequence[str] = (),
) -> str:
    """The text of a DH table file in the format that :func:`load_dh` reads.

    Floats are written with ``repr`` (full precision), so a table round-trips exactly.
    ``base`` is a (4, 4) transform or 6 numbers x y z roll pitch yaw (written as
    ``# base:``); infinite limits are written as empty cells.
    """
    import pinocchio as pin

    n = len(alpha)
    lines = comment_lines(comments, name=name, convention=convention)
    if base is not None:
        T = base_matrix(base)
        if not np.allclose(T, np.eye(4), atol=0, rtol=0):
            rpy = pin.rpy.matrixToRpy(T[:3, :3])
            values = list(T[:3, 3]) + list(rpy)
            lines.append("# base: " + " ".join(repr(float(v)) for v in values))
    cols = ["alpha", "a", "theta", "d"]
    if types is not None:
        cols.append("type")
    if lower is not None or upper is not None:
        cols += ["lower", "upper"]
    if names is not None:
        cols.append("name")
    lines.append(",".join(cols))

    def cell(v: float) -> str:
        return repr(float(v)) if math.isfinite(v) else ""

    for i in range(n):
        row = [repr(float(alpha[i])), repr(float(a[i])), repr(float(theta[i])), repr(float(d[i]))]
        if types is not None:
            row.append(types[i])
        if lower is not None or upper is not None:
            row.append(cell(lower[i]) if lower is not None else "")
            row.append(cell(upper[i]) if upper is not None else "")
        if names is not None:
            row.append(names[i])
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"
