"""The frozen result of a per-point optimal map: its grids and adaptive levels.

One :class:`OptimalGrid` per uniform grid, then one :class:`Refinement` per adaptive level
(:mod:`.adapt`).
The region fraction of a grid is the fraction of its reachable cells (some configuration
reaches the cell's target inside the joint limits) whose best worst-case rho_1 is at least
the threshold times the bound (9), with the stated discretization error of
:func:`~.lattice.region_fraction` (the region's and the workspace's boundary cells).
Unreachable cells are empty (NaN), not zero. The estimates of the uniform grids and then of
the adaptive levels form one sequence (:attr:`OptimalMap.sequence`); the map's fraction is
the last.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.schema import document

__all__ = ["OptimalGrid", "OptimalMap", "Refinement", "same_digits"]


@dataclass(frozen=True, eq=False)
class OptimalGrid:
    """The per-point optimum on one grid of cells.

    Attributes:
        size: cell edge, metres.
        centres: (V, 3) cell centres (the candidate cells), metres.
        reachable: (V,) some configuration reaches the cell inside the joint limits.
        best: (V,) the best worst-case rho_1 with w(J) >= the floor (NaN: unreachable or
            nothing above the floor).
        q: (V, n) the configuration achieving it (NaN rows where ``best`` is NaN).
        roll: (V,) the roll about the tool axis of the best target (0 without one), rad.
        sigma_min: (V,) sigma_min(J) at ``q`` (task units).
        manipulability: (V,) w(J) at ``q``.
        fraction: the region fraction (module docstring).
        error: its stated discretization error.
        boundary: reachable cells on the region's boundary.
        seconds: wall time of this grid.
        requested_cells: the grid's candidate cells (None: ``cells``); more than
            ``cells`` when the time limit stopped the grid (its cells are then the first
            candidates).
    """

    size: float
    centres: np.ndarray
    reachable: np.ndarray
    best: np.ndarray
    q: np.ndarray
    roll: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    fraction: float
    error: float
    boundary: int
    seconds: float
    requested_cells: int | None = None

    @property
    def requested(self) -> int:
        """The grid's candidate cells (``cells`` unless the time limit stopped the grid)."""
        return self.cells if self.requested_cells is None else int(self.requested_cells)

    @property
    def cells(self) -> int:
        """Cells measured (the candidate cells, or the first ones under a time limit)."""
        return len(self.centres)

    def to_dict(self) -> dict:
        """The grid's summary (no per-cell values)."""
        return {"cell": self.size, "cells": self.cells, "requested": self.requested,
                "reachable": int(self.reachable.sum()),
                "admissible": int((~np.isnan(self.best)).sum()),
                "fraction": self.fraction, "error": self.error, "boundary": self.boundary,
                **_values(self.best), "seconds": self.seconds}


def _values(best: np.ndarray) -> dict:
    """The largest and the median best rho_1 of the cells that have one (None: none)."""
    ok = ~np.isnan(best)
    return {"best": float(np.max(best[ok])) if ok.any() else None,
            "median": float(np.median(best[ok])) if ok.any() else None}


@dataclass(frozen=True, eq=False)
class Refinement:
    """One adaptive level: the boundary cells of the previous level, split and evaluated.

    Attributes:
        size: the new cells' edge, metres.
        split: cells of the previous level split.
        centres: (E, 3) the evaluated cells' centres, metres (E = split x 2^d).
        reachable, best, q, roll: per evaluated cell, as :class:`OptimalGrid`'s.
        leaves: cells of the composite at this edge (evaluated or inherited).
        reachable_leaves: of them, reachable.
        fraction, error, boundary: the composite's region fraction, its stated error and
            its boundary cells (:func:`.lattice.region_fraction`).
        seconds: wall time of this level.
    """

    size: float
    split: int
    centres: np.ndarray
    reachable: np.ndarray
    best: np.ndarray
    q: np.ndarray
    roll: np.ndarray
    leaves: int
    reachable_leaves: int
    fraction: float
    error: float
    boundary: int
    seconds: float

    @property
    def cells(self) -> int:
        """Cells evaluated at this level."""
        return len(self.centres)

    def to_dict(self) -> dict:
        """The level's summary (no per-cell values)."""
        return {"cell": self.size, "adaptive": True, "split": self.split,
                "cells": self.cells, "leaves": self.leaves,
                "reachable": self.reachable_leaves, "fraction": self.fraction,
                "error": self.error, "boundary": self.boundary, **_values(self.best),
                "seconds": self.seconds}



@dataclass(frozen=True, eq=False)
class OptimalMap:
    """The per-point optimal map of a robot (``map --optimize``).

    Attributes:
        robot: robot name.
        task: the cells' task space.
        joint_names: analyzed joints.
        n, m: joints and task dimension (r = n - m).
        dims: 3 (cubes) or 2 (squares, planar task).
        orientation: the fixed orientation, or None.
        tool_axis: the tool direction (free roll), or None.
        rolls: rolls sampled about the tool axis.
        slice: (axis, value) of a slice, or None.
        threshold: fraction of the bound (9) counted by the region fraction.
        bound: bound (9) for one failure, sqrt(r / n).
        floor: the dexterity floor on w(J); floor_rule: how it was chosen.
        method: ``"traced"`` (r = 1: exact along every component found) or ``"ascent"``
            (r >= 2: local ascent from the inverse-kinematics solutions, a lower bound).
        seeds, seed, samples: the engine's seeds per target, the seed, the region sample.
        grids: one :class:`OptimalGrid` per uniform grid, coarsest first.
        refinements: one :class:`Refinement` per adaptive level after the finest
            grid (``adapt``), coarsest first.
        cannot_fail: joints that cannot fail (``exclude_failures``): every worst case is
            over the failures of the others.
        timed_out: the time limit stopped the map: the last grid holds its first cells
            (``cells`` < ``requested``) or the grids and levels after it were not started.
        length_scale: metres per radian of the prismatic columns (rho depends on it where
            revolute and prismatic joints mix).
    """

    robot: str
    task: str
    joint_names: tuple[str, ...]
    n: int
    m: int
    dims: int
    orientation: tuple[float, ...] | None
    tool_axis: tuple[float, ...] | None
    rolls: int
    slice: tuple[str, float] | None
    threshold: float
    bound: float
    floor: float
    floor_rule: str
    method: str
    seeds: int
    seed: int
    samples: int
    grids: tuple[OptimalGrid, ...]
    refinements: tuple[Refinement, ...] = ()
    cannot_fail: tuple[str, ...] = ()
    timed_out: bool = False
    length_scale: float = 1.0

    @property
    def grid(self) -> OptimalGrid:
        """The finest uniform grid (its cells are ``--out``'s)."""
        return self.grids[-1]

    @property
    def sequence(self) -> tuple[OptimalGrid | Refinement, ...]:
        """Every estimate of the region fraction: the uniform grids, then the adaptive levels."""
        return tuple(self.grids) + tuple(self.refinements)

    @property
    def fraction(self) -> float:
        """The region fraction of the last estimate (the finest cells)."""
        return self.sequence[-1].fraction

    @property
    def error(self) -> float:
        """The stated error of :attr:`fraction`."""
        return self.sequence[-1].error

    @property
    def converged(self) -> bool | None:
        """The last two fractions agree within the finer one's stated error (None: one)."""
        if len(self.sequence) < 2:
            return None
        a, b = self.sequence[-2:]
        return bool(abs(a.fraction - b.fraction) <= b.error)

    @property
    def digits(self) -> int | None:
        """Significant digits on which the last two fractions agree (None: one estimate)."""
        if len(self.sequence) < 2:
            return None
        a, b = self.sequence[-2:]
        return max((k for k in range(1, 7) if same_digits(a.fraction, b.fraction, k)),
                   default=0)

    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        """``{"cells": columns}`` of the finest grid (``--out``)."""
        g = self.grid
        cols = {axis: g.centres[:, k] for k, axis in enumerate("xyz"[: self.dims])}
        cols.update(reachable=g.reachable, best_rho1=g.best, sigma_min=g.sigma_min,
                    manipulability=g.manipulability, roll=g.roll)
        cols.update({f"q_{name}": g.q[:, j] for j, name in enumerate(self.joint_names)})
        return {"cells": cols}

    def write(self, path: str | os.PathLike) -> Path:
        """The finest grid's cells and the summary to a .parquet or .npz file (atomically)."""
        from fault_tolerance.io.documents import to_json
        from fault_tolerance.io.tables import table_format, write_table
        from fault_tolerance.mapping.output import METADATA_KEYS, check_out_path

        p = check_out_path(path)
        return write_table(p, self.tables()["cells"],
                           {METADATA_KEYS[table_format(p)]: to_json(self.to_document())})

    def to_document(self) -> dict:
        """The ``map --optimize --json`` document (schema ``fault-tolerance/map-optimize/1``)."""
        return document("map-optimize", self.to_dict())

    def to_dict(self) -> dict:
        """The summary as plain values (no per-cell values: those go to ``--out``)."""
        return {
            "robot": self.robot, "task": self.task, "joints": list(self.joint_names),
            "excluded_joints": list(self.cannot_fail), "n": self.n, "m": self.m, "dims": self.dims,
            "orientation": None if self.orientation is None else list(self.orientation),
            "tool_axis": None if self.tool_axis is None else list(self.tool_axis),
            "rolls": self.rolls if self.tool_axis is not None else None,
            "slice": None if self.slice is None else list(self.slice),
            "threshold": self.threshold, "bound": self.bound, "level": self.threshold *
            self.bound, "floor": self.floor, "floor_rule": self.floor_rule,
            "method": self.method, "seeds": self.seeds, "seed": self.seed,
            "samples": self.samples, "fraction": self.fraction, "error": self.error,
            "converged": self.converged, "digits": self.digits,
            "timed_out": self.timed_out, "length_scale": self.length_scale,
            "grids": [g.to_dict() for g in self.grids],
            "refinements": [r.to_dict() for r in self.refinements],
        }


def same_digits(a: float, b: float, k: int) -> bool:
    """``a`` and ``b`` agree to ``k`` significant digits.

    They differ by at most half a unit of the k-th significant digit of the larger (20.04
    and 19.96 agree to 2, 20.04 and 19.46 to 1).
    """
    if not (np.isfinite(a) and np.isfinite(b)):
        return False
    scale = max(abs(a), abs(b))
    if scale == 0:
        return True
    unit = 10.0 ** (np.floor(np.log10(scale)) - k + 1)
    return bool(abs(a - b) <= 0.5 * unit)


def summary_line(res: Any) -> str:
    """One line: the finest fraction with its error and the sequence over the grids."""
    seq = ", ".join(f"{100 * g.fraction:.3g} ± {100 * g.error:.2g} % at {g.size:g} m"
                    + (" (adaptive)" if isinstance(g, Refinement) else "")
                    for g in res.sequence)
    return (f"best ρ₁ ≥ {res.threshold:g} × bound ({res.threshold * res.bound:.4f}) in "
            f"{100 * res.fraction:.3g} % of the reachable cells; over the grids: {seq}")
