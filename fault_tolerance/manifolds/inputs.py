"""Targets and joint limits from the user: a target's numbers, a targets file, a limits file.

- :func:`target_values`: one target's numbers (a form of
  :data:`fault_tolerance.robot.task.TARGET_FORMS`), its angles optionally in degrees.
- :func:`read_targets`: a CSV file, one target per row, with a header naming the columns of
  one form (:data:`TARGET_COLUMNS`, in any order), e.g. ``x,y,z,roll,pitch,yaw``.
- :func:`read_limits`: a CSV file ``joint,lower,upper`` of artificial joint limits; a joint
  that is not listed keeps its physical limits, an empty cell means no limit on that side
  (refused for a revolute joint limited on one side only: :func:`check_two_sided`, which
  the engine applies to its limits too),
  and the limits need not lie within the physical ones.
- :func:`check_seeds`, :func:`check_trace_options`: the engine's seeds, step and seed
  (every caller of the engine, the library's and the commands', checks them here).

Every malformed file is one :class:`~fault_tolerance.errors.TableFormatError` naming the
file, the line and what was expected.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.units import revolute_mask
from fault_tolerance.core.validate import check_at_most, check_seed, short_int
from fault_tolerance.errors import InputError, TableFormatError
from fault_tolerance.robot.loaders.table import CsvTable, parse_float, read_csv
from fault_tolerance.robot.mechanism import Mechanism


def _matrix(name: str, size: int) -> tuple[str, ...]:
    return tuple(f"{name}{i}{j}" for i in range(1, size + 1) for j in range(1, size + 1))


#: The column names of each target form, per task and number of values, in order.
TARGET_COLUMNS: dict[str, dict[int, tuple[str, ...]]] = {
    "spatial": {6: ("x", "y", "z", "roll", "pitch", "yaw"),
                7: ("x", "y", "z", "qx", "qy", "qz", "qw"), 16: _matrix("m", 4)},
    "position": {3: ("x", "y", "z")},
    "orientation": {3: ("roll", "pitch", "yaw"), 4: ("qx", "qy", "qz", "qw"),
                    9: _matrix("r", 3)},
    "planar": {3: ("x", "y", "theta")},
    "planar-position": {2: ("x", "y")},
}
#: The angle columns of each form (converted by ``degrees=True``).
ANGLES = ("roll", "pitch", "yaw", "theta")
#: The header of a limits file.
LIMIT_COLUMNS = ("joint", "lower", "upper")


def angle_mask(task: str, k: int) -> np.ndarray:
    """(k,) True for the angles among a ``task`` target of k numbers."""
    cols = TARGET_COLUMNS.get(task, {}).get(k, ())
    return np.array([c in ANGLES for c in cols], dtype=bool)


def target_values(mech: Mechanism, values: Any, degrees: bool = False) -> np.ndarray:
    """The target numbers (B, k) with their angles (roll, pitch, yaw, theta) in radians.

    ``degrees``: the angles are given in degrees. The form is checked by
    :func:`fault_tolerance.robot.task.task_targets` when the target is used.
    """
    arr = np.atleast_2d(np.asarray(values, dtype=float)).copy()
    if degrees and arr.ndim == 2:
        mask = angle_mask(mech.task, arr.shape[1])
        if mask.size == arr.shape[1]:
            arr[:, mask] = np.deg2rad(arr[:, mask])
    return arr


def expected_target_columns(task: str) -> str:
    """The accepted headers of a targets file for ``task``, for a message."""
    return " or ".join(",".join(c) for c in TARGET_COLUMNS.get(task, {}).values())


def read_targets(mech: Mechanism, path: str | Path, degrees: bool = False) -> np.ndarray:
    """The targets (B, k) of a CSV file: a header naming a form's columns, a target per row.

    Raises:
        TableFormatError: no header, a header that names no form of the task (the message
            lists the accepted ones), a missing or non-numeric value, no rows.
    """
    table = read_csv(path)
    forms = TARGET_COLUMNS.get(mech.task)
    if not forms:  # pragma: no cover - every task has a form
        raise InputError(f"no target form for the task {mech.task!r}")
    expected = expected_target_columns(mech.task)
    if table.header is None:
        raise TableFormatError(table.path, f"a targets file needs a header row naming its "
                               f"columns; for the {mech.task} task: {expected}")
    header = tuple(table.header)
    cols = next((c for c in forms.values() if sorted(c) == sorted(header)), None)
    if cols is None:
        raise TableFormatError(table.path, f"columns {','.join(header)} name no {mech.task} "
                               f"target; expected {expected} (in any order)")
    at = [header.index(c) for c in cols]
    values = np.array([[parse_float(table, ln, c, cells[k]) for c, k in zip(cols, at)]
                       for ln, cells in table.rows])
    return target_values(mech, values, degrees)


def _limit_row(table: CsvTable, ln: int, cells: tuple[str, ...], names: tuple[str, ...]
               ) -> tuple[int, float, float]:
    """(joint index, lower, upper) of one row of a limits file (empty: no limit)."""
    name = cells[0]
    if name not in names:
        raise TableFormatError(table.path, f"unknown joint {name!r}; valid joints: "
                               f"{', '.join(names)}", ln)
    lo = parse_float(table, ln, "lower", cells[1], True, -math.inf)
    hi = parse_float(table, ln, "upper", cells[2], True, math.inf)
    if lo > hi:
        raise TableFormatError(table.path, f"lower limit {lo:g} of {name} is above its upper "
                               f"limit {hi:g}; a limit needs lower <= upper", ln)
    return names.index(name), lo, hi


def read_limits(mech: Mechanism, path: str | Path, degrees: bool = False) -> np.ndarray:
    """(n, 2) lower and upper joint limits from a ``joint,lower,upper`` CSV file.

    Joints not in the file keep their physical limits; an empty cell is no limit on that
    side, which a revolute joint may not have on one side only (:func:`check_two_sided`,
    the check of ``self_motion``'s limits: every reader of the file, ``smm``, ``path`` and
    ``ftw``, refuses such a row). ``degrees``: the values of revolute joints are in degrees.

    Raises:
        TableFormatError: a header other than joint,lower,upper, an unknown or repeated
            joint, a non-numeric value, lower > upper.
        InputError: a revolute joint limited on one side only.
    """
    table = read_csv(path)
    if table.header is None or tuple(table.header) != LIMIT_COLUMNS:
        found = "none" if table.header is None else ",".join(table.header)
        raise TableFormatError(table.path, f"a limits file needs the header "
                               f"{','.join(LIMIT_COLUMNS)} (found: {found}), then one row "
                               "per joint: its name, lower and upper limit")
    names = tuple(mech.joint_names)
    out = np.column_stack([np.asarray(mech.lower, float), np.asarray(mech.upper, float)])
    seen: set[int] = set()
    rot = revolute_mask(mech)
    for ln, cells in table.rows:
        j, lo, hi = _limit_row(table, ln, cells, names)
        if j in seen:
            raise TableFormatError(table.path, f"joint {names[j]} is listed twice", ln)
        seen.add(j)
        out[j] = np.deg2rad([lo, hi]) if degrees and rot[j] else (lo, hi)
    check_two_sided(mech, out)
    return out


def check_two_sided(mech: Mechanism, limits: np.ndarray) -> None:
    """Refuse a revolute joint limited on one side only (an infinite end, a finite one).

    The one meaning of an empty cell of a limits file (:func:`read_limits`) and of an
    infinite end of the engine's limits: no limit on that side, which on the circle of a
    revolute joint bounds nothing unless the other side is unlimited too.

    Args:
        mech: the mechanism.
        limits: (n, 2) lower and upper limits (rad, m; +-inf: none on that side).

    Raises:
        InputError: a revolute joint with exactly one finite limit (naming it and the side),
            ``parameter="limits"``.
    """
    arr = np.asarray(limits, dtype=float)
    one_sided = revolute_mask(mech) & (np.isfinite(arr[:, 0]) != np.isfinite(arr[:, 1]))
    if one_sided.any():
        j = int(np.flatnonzero(one_sided)[0])
        side, value = ("upper", arr[j, 1]) if np.isfinite(arr[j, 1]) else ("lower", arr[j, 0])
        raise InputError(f"revolute joint {mech.joint_names[j]} has {side} limit "
                         f"{value:g} rad but no limit on the other side: on the circle of a "
                         "revolute joint one side alone bounds nothing; give both sides "
                         "(e.g. -3.1416 and 2) or neither", parameter="limits")


#: Most inverse-kinematics seeds per target: the engine draws up to 16 times as many
#: (its rounds for thin targets) from one Sobol block of 2^30 points, and holds them all.
MAX_SEEDS = 2**20


def check_seeds(seeds: Any, seed: Any) -> tuple[int, int]:
    """(seeds, seed) checked: seeds per target in 1..:data:`MAX_SEEDS`, a random seed >= 0.

    The engine's seeding arguments, as every caller (``self_motion``, ``plan_path``,
    ``ftw`` and their commands) takes them.

    Raises:
        InputError: ``seeds`` not a whole number >= 1, or ``seed`` not one >= 0.
        ProblemTooLarge: more than :data:`MAX_SEEDS` seeds (refused before any memory).
    """
    if isinstance(seeds, (bool, np.bool_)) or not isinstance(seeds, (int, np.integer)):
        raise InputError(f"seeds must be a whole number >= 1, got {seeds!r}",
                         parameter="seeds")
    seeds = int(seeds)
    if seeds < 1:
        raise InputError(f"seeds must be >= 1, got {short_int(seeds)}", parameter="seeds")
    check_at_most(seeds, MAX_SEEDS, "seeds", "per target; the engine draws up to 16 times as "
                  "many")
    return seeds, check_seed(seed)


def check_trace_options(seeds: Any, step: Any, seed: Any = 0) -> tuple[int, float, int]:
    """(seeds, step, seed) of the manifold engine, checked (:func:`check_seeds`).

    Raises:
        InputError: seeds not a whole number >= 1, step not a finite number > 0 (rad, m),
            seed not a whole number >= 0 (each message names its parameter).
    """
    seeds, seed = check_seeds(seeds, seed)
    if isinstance(step, (bool, np.bool_)) or not isinstance(
            step, (int, float, np.integer, np.floating)) or not 0.0 < step < math.inf:
        raise InputError(f"step must be a finite number > 0 (rad, m), got {step!r}",
                         parameter="step")
    return seeds, float(step), seed


__all__ = [
    "ANGLES",
    "LIMIT_COLUMNS",
    "MAX_SEEDS",
    "TARGET_COLUMNS",
    "angle_mask",
    "check_seeds",
    "check_trace_options",
    "check_two_sided",
    "expected_target_columns",
    "read_limits",
    "read_targets",
    "target_values",
]

