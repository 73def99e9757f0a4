"""Artificial joint limits A_i = [a_i, b_i]: parsed, and checked against the physical limits.

Before a failure each joint is kept inside A_i; a joint that locks does so somewhere in A_i
and the others are then released to their physical ranges. A_i must lie inside joint i's
physical range (with ``physical="none"``, a revolute joint's range is the whole circle and a
prismatic joint's the whole line) and may not be empty (a_i > b_i). A zero-width range
(a_i = b_i) is a *standby* joint: held at one value before the failure of another.

Forms accepted: an (n, 2) array of (a_i, b_i); the text ``a1:b1,a2:b2,...`` (radians, or
metres for prismatic joints, finite; ``-`` for a joint left at its physical range); or a
``joint,lower,upper`` CSV file (the self-motion command's limits file, read by its reader:
an empty cell is no limit on that side, refused for a revolute joint limited on one side).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from fault_tolerance.errors import InputError
from fault_tolerance.workspaces.circle import TWO_PI

#: Slack (rad, m) on the comparison with the physical limits.
LIMIT_TOL = 1e-9
#: Physical-limit modes.
PHYSICAL_MODES = ("physical", "none")


def physical_limits(mech: Any, physical: str = "physical") -> np.ndarray:
    """(n, 2) the physical limits; an unlimited revolute joint gets [-pi, pi] (a turn).

    ``physical="none"`` ignores the mechanism's limits (a turn per revolute joint, the
    whole line per prismatic joint).

    Raises:
        InputError: an unknown mode.
    """
    if physical not in PHYSICAL_MODES:
        raise InputError(f"physical must be one of {', '.join(PHYSICAL_MODES)}, got "
                         f"{physical!r}", parameter="physical")
    rot = np.array([t in ("revolute", "continuous") for t in mech.joint_types])
    lo = np.asarray(mech.lower, float).copy()
    hi = np.asarray(mech.upper, float).copy()
    if physical == "none":
        lo[:], hi[:] = -np.inf, np.inf
    with np.errstate(invalid="ignore"):
        turn = rot & ~(np.isfinite(lo) & np.isfinite(hi) & (hi - lo < TWO_PI))
    lo[turn], hi[turn] = -np.pi, np.pi
    return np.column_stack([lo, hi])


def parse_limits_text(text: str, n: int, names: tuple[str, ...]) -> np.ndarray:
    """``a1:b1,...`` -> (n, 2), NaN rows for ``-`` (physical)."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != n:
        raise InputError(f"artificial limits need {n} ranges a:b (one per joint: "
                         f"{', '.join(names)}), got {len(parts)} in {text!r}",
                         parameter="artificial")
    out = np.full((n, 2), np.nan)
    for i, part in enumerate(parts):
        if part in ("-", ""):
            continue
        ab = part.split(":")
        try:
            out[i] = [float(v) for v in ab] if len(ab) == 2 else [float(ab[0])] * 2
        except ValueError:
            raise InputError(f"artificial range {i + 1} ({names[i]}) must be a:b (numbers), "
                             f"got {part!r}", parameter="artificial") from None
        if len(ab) > 2:
            raise InputError(f"artificial range {i + 1} ({names[i]}) must be a:b, got "
                             f"{part!r}", parameter="artificial")
        if not np.all(np.isfinite(out[i])):
            raise InputError(f"artificial range {i + 1} ({names[i]}) must be a:b (finite "
                             f"numbers; '-' keeps the joint's physical range), got {part!r}",
                             parameter="artificial")
    return out


def artificial_limits(mech: Any, artificial: Any, physical: str = "physical") -> np.ndarray:
    """(n, 2) artificial limits, checked: inside the physical limits, none empty.

    Args:
        mech: the arm.
        artificial: None (the physical limits), an (n, 2) array (NaN rows: physical),
            the text ``a1:b1,...`` (finite numbers, ``-`` for a physical row), or a path
            (``os.PathLike``) of a ``joint,lower,upper`` CSV file
            (:func:`fault_tolerance.manifolds.inputs.read_limits`). An infinite or NaN end of
            an array keeps the physical limit on that side; an empty cell of a file is no
            limit on that side, refused for a revolute joint limited on one side only
            (:func:`~fault_tolerance.manifolds.inputs.check_two_sided`, as ``self_motion``
            and ``plan_path`` refuse it).
        physical: the physical-limit mode (:func:`physical_limits`).

    Raises:
        InputError: the wrong count, an empty range (a_i > b_i), a range wider than a
            turn, or outside the physical limits (naming the joint and its limits); a file's
            revolute joint limited on one side only.
    """
    phys = physical_limits(mech, physical)
    n, names = mech.n, tuple(mech.joint_names)
    if artificial is None:
        arr = np.full((n, 2), np.nan)
    elif isinstance(artificial, os.PathLike):
        from fault_tolerance.manifolds.inputs import read_limits

        arr = read_limits(mech, os.fspath(artificial))
    elif isinstance(artificial, str):
        arr = parse_limits_text(artificial, n, names)
    else:
        try:
            arr = np.array(artificial, dtype=float).reshape(-1, 2)
        except (TypeError, ValueError):
            raise InputError("artificial limits must be (n, 2) numbers or 'a1:b1,...'",
                             parameter="artificial") from None
        if arr.shape != (n, 2):
            raise InputError(f"artificial limits need {n} (a, b) pairs, one per joint "
                             f"({', '.join(names)}), got {arr.shape[0]}",
                             parameter="artificial")
    arr = np.where(np.isfinite(arr), arr, phys)
    _check(arr, phys, names, mech.joint_types)
    return arr


def _check(arr: np.ndarray, phys: np.ndarray, names: tuple[str, ...],
           types: tuple[str, ...]) -> None:
    for i, (a, b) in enumerate(arr):
        if not (np.isfinite(a) and np.isfinite(b)):
            raise InputError(f"the artificial range of {names[i]} must be finite, got "
                             f"[{a:g}, {b:g}]", parameter="artificial")
        if a > b:
            raise InputError(f"the artificial range of {names[i]} is empty: [{a:g}, {b:g}] "
                             "(give a <= b; a = b holds the joint still, a standby joint)",
                             parameter="artificial")
        rot = types[i] in ("revolute", "continuous")
        if rot and b - a > TWO_PI + LIMIT_TOL:
            raise InputError(f"the artificial range of {names[i]}, [{a:g}, {b:g}], is wider "
                             "than a turn (2 pi)", parameter="artificial")
        lo, hi = phys[i]
        turn = rot and hi - lo >= TWO_PI - LIMIT_TOL
        if not turn and (a < lo - LIMIT_TOL or b > hi + LIMIT_TOL):
            raise InputError(f"the artificial range of {names[i]}, [{a:g}, {b:g}], is outside "
                             f"its physical limits [{lo:g}, {hi:g}]", parameter="artificial")


def format_limits(limits: np.ndarray) -> str:
    """The text form ``a1:b1,...`` of (n, 2) limits (4 decimals)."""
    return ",".join(f"{a:.4f}:{b:.4f}" for a, b in limits)


__all__ = ["LIMIT_TOL", "PHYSICAL_MODES", "artificial_limits", "format_limits",
           "parse_limits_text", "physical_limits"]
