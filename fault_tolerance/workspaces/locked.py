"""Several locked joints: the reachable workspace after given locks, and two-failure tests.

- ``locked_cells``: the workspace with the joints S locked at given values and the others
  within their physical limits, on the lattice of an FTW result (the baseline of work on
  multiple locked-joint failures, Briscoe-Martinez et al. 2024).
- ``survives_sets``: at task points, every set S of ``size`` joints locked at every value
  of a grid over the product of their artificial ranges (the corners, the edge midpoints and
  the centre for two joints) still reaches the point: the test of the two-failure FTW. The
  lock values are sampled, so it is an outer approximation in the lock values (a gap in the
  reachable locks between grid values is not seen), and an inner one in the inverse
  kinematics (a missed solution rejects the point).
- ``set_fraction``: the share of uniform lock values of S (scrambled Sobol over the product
  of the ranges) at which every task point stays reachable: R(S) of the probability of task
  completion, with its standard error.

All reachability is bounded, locked inverse kinematics (:mod:`fault_tolerance.workspaces.reach`).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from fault_tolerance.errors import InputError, did_you_mean
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.sampling.seeds import stream
from fault_tolerance.sampling.sobol import sobol
from fault_tolerance.workspaces.circle import in_band
from fault_tolerance.workspaces.limits import physical_limits
from fault_tolerance.workspaces.planar3r import Planar3R
from fault_tolerance.workspaces.reach import locked_boxes, reachable_in_boxes
from fault_tolerance.workspaces.result import Cells, LockedWorkspace, MultiFailure, cells_measure

#: Lock values per joint of the two-failure grid (its ends and the middle).
GRID = 3
#: Sobol lock values of R(S) per set.
SET_SAMPLES = 64


def _column(key: Any, names: list[str]) -> int:
    """The column of a locked joint: a name, or an int (numpy's too) as a 0-based index.

    -1 for anything else (the caller refuses it).
    """
    if isinstance(key, str):
        return names.index(key) if key in names else -1
    if isinstance(key, (int, np.integer)) and not isinstance(key, (bool, np.bool_)):
        return int(key)
    return -1


def _lock_value(key: Any, val: Any) -> float:
    """A lock value: a finite number (rad, m)."""
    try:
        value = float(val)
    except (TypeError, ValueError):
        raise InputError(f"the lock value of {key} must be a number, got {val!r}",
                         parameter="locked") from None
    if not math.isfinite(value):
        raise InputError(f"the lock value of {key} must be a finite number, got {val!r}",
                         parameter="locked")
    return value


def parse_locked(mech: Mechanism, locked: Any) -> tuple[tuple[int, ...], np.ndarray]:
    """(joints, values) of ``{joint: value}`` or the text ``name=value,...``.

    A joint is its name or (a dict key) its 0-based column index, the library's joint rule
    (``ft.analyze(exclude=...)``, ``view(failed=...)``; the command line's numbers 1..n are
    turned into names before).

    Raises:
        InputError: an unknown joint (the message lists the joints), a repeated one, a
            value that is not a finite number.
    """
    names = list(mech.joint_names)
    items = locked.items() if isinstance(locked, dict) else \
        [part.split("=", 1) for part in str(locked).split(",") if part.strip()]
    joints, values = [], []
    for item in items:
        if len(item) != 2:
            raise InputError(f"locked joints are name=value pairs, got {item!r}",
                             parameter="locked")
        key, val = item[0], item[1]
        if isinstance(key, str):
            key = key.strip()
        j = _column(key, names)
        if not 0 <= j < mech.n:
            valid = (f"{did_you_mean(key, names)}; joints: {', '.join(names)}"
                     if isinstance(key, str) else
                     f" ({', '.join(names)}, or a column index 0..{mech.n - 1})")
            raise InputError(f"locked joint {key!r} is not a joint{valid}", parameter="locked")
        if j in joints:
            raise InputError(f"locked joint {names[j]} is given twice; lock each joint once",
                             parameter="locked")
        values.append(_lock_value(key, val))
        joints.append(j)
    if not joints:
        raise InputError("locked names no joint", parameter="locked")
    return tuple(joints), np.array(values)


def locked_reachable(mech: Mechanism, points: np.ndarray, physical: np.ndarray,
                     joints: tuple[int, ...], values: np.ndarray, seed: int = 0) -> np.ndarray:
    """(P,) True where the points are reached with ``joints`` locked at ``values``."""
    lo, hi = locked_boxes(physical, joints, np.tile(values, (len(points), 1)))
    return reachable_in_boxes(mech, points, lo, hi, seed=seed)


def grid_values(lower: np.ndarray, upper: np.ndarray, joints: tuple[int, ...]) -> np.ndarray:
    """(GRID^k, k) lock values of a set: every combination of GRID values per joint."""
    axes = [np.linspace(lower[j], upper[j], GRID) for j in joints]
    return np.array(list(itertools.product(*axes)))


def survives_sets(mech: Mechanism, points: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray, physical: np.ndarray, size: int = 2,
                  seed: int = 0) -> np.ndarray:
    """(P,) True where every set of ``size`` joints locked on the grid still reaches."""
    alive = np.ones(len(points), dtype=bool)
    for joints in itertools.combinations(range(mech.n), size):
        vals = grid_values(lower, upper, joints)
        idx = np.flatnonzero(alive)
        if not idx.size:
            break
        P, L = idx.size, len(vals)
        lo, hi = locked_boxes(physical, joints, np.repeat(vals, P, axis=0))
        ok = reachable_in_boxes(mech, np.tile(points[idx], (L, 1)), lo, hi, seed=seed)
        alive[idx] = ok.reshape(L, P).all(axis=0)
    return alive


def set_fraction(mech: Mechanism, points: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 physical: np.ndarray, joints: tuple[int, ...], seed: int = 0
                 ) -> tuple[float, float]:
    """(R(S), its standard error): uniform lock values of S leaving every point reachable."""
    k = len(joints)
    u = sobol(k, SET_SAMPLES, stream(seed, "ftw.locks", *joints))
    vals = lower[list(joints)] + u * (upper[list(joints)] - lower[list(joints)])
    P = len(points)
    lo, hi = locked_boxes(physical, joints, np.repeat(vals, P, axis=0))
    ok = reachable_in_boxes(mech, np.tile(points, (SET_SAMPLES, 1)), lo, hi, seed=seed)
    hit = ok.reshape(SET_SAMPLES, P).all(axis=1)
    frac = float(hit.mean())
    return frac, float(np.sqrt(frac * (1 - frac) / SET_SAMPLES))


def locked_workspace(mech: Mechanism, cells: Cells, locked: Any, physical: str,
                     seed: int, arm: Planar3R | None = None) -> LockedWorkspace:
    """The workspace with the ``locked`` joints at their values, at the reachable nodes.

    One locked joint of a planar 3R (``arm``): its annulus, in closed form; otherwise
    locked inverse kinematics.
    """
    joints, values = parse_locked(mech, locked)
    phys = physical_limits(mech, physical)
    for j, v in zip(joints, values):
        if not phys[j, 0] - 1e-9 <= v <= phys[j, 1] + 1e-9:
            raise InputError(f"the lock value {v:g} of {mech.joint_names[j]} is outside its "
                             f"physical limits [{phys[j, 0]:g}, {phys[j, 1]:g}]",
                             parameter="locked")
    mask = cells.evaluated & cells.reachable
    pts = cells.grid.points(mask)
    ok = np.zeros(cells.grid.shape, dtype=bool)
    if arm is not None and len(joints) == 1:
        rho, theta = np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 1], pts[:, 0])
        shift, lo, hi = arm.band(joints[0], rho, theta)
        ok[mask] = in_band(values[0] + arm.offsets[joints[0]], shift, lo, hi)
    else:
        ok[mask] = locked_reachable(mech, pts, phys, joints, values, seed)
    return LockedWorkspace(joints=tuple(mech.joint_names[j] for j in joints), values=values,
                           measure=cells_measure(cells.grid, ok), reachable=ok)


def two_failures(mech: Mechanism, cells: Cells, limits: np.ndarray, physical: str,
                 seed: int) -> MultiFailure:
    """The FTW for any two locked joints, on the FTW's nodes (a subset of them)."""
    inside = np.zeros(cells.grid.shape, dtype=bool)
    if mech.r < 2:
        note = f"r = {mech.r}: two locked joints leave no redundancy; the FTW is empty"
    else:
        mask = cells.inside
        inside[mask] = survives_sets(mech, cells.grid.points(mask), limits[:, 0],
                                     limits[:, 1], physical_limits(mech, physical), 2, seed)
        note = ("every pair of joints locked at a 3 x 3 grid over A_i x A_j (ends and "
                "middles) still reaches the node: sampled lock values, locked inverse "
                "kinematics")
    return MultiFailure(size=2, measure=cells_measure(cells.grid, inside), inside=inside,
                        note=note)


__all__ = ["GRID", "SET_SAMPLES", "grid_values", "locked_reachable", "locked_workspace",
           "parse_locked", "set_fraction", "survives_sets", "two_failures"]
