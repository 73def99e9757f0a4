"""The frozen result of ``fault-tolerance compare``: one :class:`RobotSummary` per robot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.schema import document

__all__ = ["Comparison", "RobotSummary"]


@dataclass(frozen=True, eq=False)
class RobotSummary:
    """One robot on the comparison's measures.

    Attributes:
        name: the name as given (``panda``, ``pr2-left-arm``).
        robot: the mechanism's name; n, m: joints and task dimension.
        joint_names: the analyzed joints.
        bound: bound (9) for one failure, sqrt(r / n).
        mean, q05, median, q95: the worst-case rho_1 over the sampled joint space (the
            quantiles certified: :mod:`fault_tolerance.core.quantiles`).
        joint_fraction: fraction of the samples with worst rho_1 >= the level.
        best_post_failure: the largest worst post-failure manipulability rho_1 w(J) over
            the samples (metres^m for the spatial task: comparable between robots).
        weak_joint: the joint most often the worst single failure; weak_share: how often.
        structural: joints whose failure leaves rho = 0 at every configuration.
        cdf: (x, F) the CDF of the worst rho_1 (histogram edges).
        region_fraction: the per-point optimal map's fraction of reachable cells with best
            rho_1 >= the level; region_error: its stated error.
        reachable_cells: cells reachable with the orientation; region_volume: the volume
            (m^3, cells x cell^3) whose best rho_1 clears the level; region_volume_error: its
            stated error (region_error x the reachable volume).
        region_median: the median best rho_1 over the reachable cells.
        best_cell: (3,) the centre of the cell with the best rho_1; best_value there.
        cell_values: the best rho_1 of every admissible cell, sorted (their CDF).
        seconds: wall time for this robot.
        timed_out: the time limit cut this robot's sampled or per-point map (its figures
            are those of the finished part).
    """

    name: str
    robot: str
    n: int
    m: int
    joint_names: tuple[str, ...]
    bound: float
    mean: float
    q05: float
    median: float
    q95: float
    joint_fraction: float
    best_post_failure: float
    weak_joint: str
    weak_share: float
    structural: tuple[str, ...]
    cdf: tuple[np.ndarray, np.ndarray]
    region_fraction: float
    region_error: float
    reachable_cells: int
    region_volume: float
    region_volume_error: float
    region_median: float
    best_cell: np.ndarray
    best_value: float
    cell_values: np.ndarray
    seconds: float
    timed_out: bool = False

    def to_dict(self) -> dict:
        """JSON-ready (the CDF left out: ``map --json`` has it)."""
        return {
            "name": self.name, "robot": self.robot, "n": self.n, "m": self.m,
            "joints": list(self.joint_names), "bound": self.bound, "mean": self.mean,
            "q05": self.q05, "median": self.median, "q95": self.q95,
            "joint_fraction": self.joint_fraction, "best_post_failure": self.best_post_failure,
            "weak_joint": self.weak_joint, "weak_share": self.weak_share,
            "structural_critical_joints": list(self.structural),
            "region_fraction": self.region_fraction, "region_error": self.region_error,
            "reachable_cells": self.reachable_cells, "region_volume": self.region_volume,
            "region_volume_error": self.region_volume_error,
            "region_median": self.region_median, "best_cell": self.best_cell.tolist(),
            "best_value": self.best_value, "seconds": self.seconds,
            "timed_out": self.timed_out,
        }


@dataclass(frozen=True, eq=False)
class Comparison:
    """Robots side by side (``fault-tolerance compare``).

    Attributes:
        robots: one :class:`RobotSummary` per robot, in the order given.
        samples: joint-space samples per robot; seed: their seed.
        level: the worst-case rho_1 counted (the same for every robot).
        cell: the per-point map's cell edge (m); orientation: its tool orientation (rad),
            the same in every robot's base frame.
        cells: the per-point optimal maps' cell tables (robot column first), for ``--out``.
        requested: the robots asked for (those after the time limit ran out are not in
            ``robots``).
    """

    robots: tuple[RobotSummary, ...]
    samples: int
    seed: int
    level: float
    cell: float
    orientation: tuple[float, ...]
    cells: dict
    requested: tuple[str, ...] = ()

    @property
    def timed_out(self) -> bool:
        """The time limit cut a robot's maps, or left robots of :attr:`requested` out."""
        return any(r.timed_out for r in self.robots) or len(self.robots) < len(
            self.requested)

    def best(self) -> RobotSummary:
        """The robot with the largest region volume (ties: the larger joint fraction)."""
        return max(self.robots, key=lambda r: (np.nan_to_num(r.region_volume, nan=-1.0),
                                               np.nan_to_num(r.joint_fraction, nan=-1.0)))

    def runner_up(self) -> RobotSummary | None:
        """The robot whose volume interval overlaps the best one's (None: it is separated).

        Two volumes within their stated errors (:attr:`RobotSummary.region_volume_error`)
        are not ordered by this cell size.
        """
        b = self.best()
        close = [r for r in self.robots if r is not b and np.isfinite(r.region_volume)
                 and r.region_volume + r.region_volume_error
                 >= b.region_volume - b.region_volume_error]
        return max(close, key=lambda r: r.region_volume) if close else None

    def verdict(self) -> str:
        """One sentence: which robot keeps the most workspace, and where it is best.

        When another robot's volume lies within the stated errors, the sentence says the
        two are not separated at this cell size; when no robot keeps the level in any cell,
        it says so (and names no robot).
        """
        b = self.best()
        if not b.region_volume > 0:
            values = [r.best_value for r in self.robots if r.best_value == r.best_value]
            top = f"{max(values):.3f}" if values else "none (no reachable cell)"
            return (f"no robot keeps best ρ₁ ≥ {self.level:g} in any {self.cell:g} m cell "
                    f"(tool orientation {', '.join(f'{v:.3g}' for v in self.orientation)}); "
                    f"the highest best ρ₁ of a cell: {top} (a lower --level counts more)")
        where = ", ".join(f"{v:.2f}" for v in b.best_cell)
        text = (f"{b.name} keeps the largest volume with best ρ₁ ≥ {self.level:g} "
                f"({b.region_volume:.3f} ± {b.region_volume_error:.3f} m³, "
                f"{100 * b.region_fraction:.0f} % of its reachable cells, tool orientation "
                f"{', '.join(f'{v:.3g}' for v in self.orientation)}); its best cell is at "
                f"({where}) m with ρ₁ = {b.best_value:.3f}")
        s = self.runner_up()
        if s is not None:
            text += (f"; but {s.name} ({s.region_volume:.3f} ± {s.region_volume_error:.3f} "
                     f"m³) is within the stated errors: not separated at {self.cell:g} m "
                     "cells (a smaller --cell narrows the errors)")
        return text

    def to_document(self) -> dict:
        """The ``compare --json`` document (schema ``fault-tolerance/compare/1``)."""
        return document("compare", {
            "samples": self.samples, "seed": self.seed, "level": self.level,
            "cell": self.cell, "orientation": list(self.orientation),
            "robots": [r.to_dict() for r in self.robots], "best": self.best().name,
            "verdict": self.verdict(), "requested": list(self.requested or
                                                         [r.name for r in self.robots]),
            "timed_out": self.timed_out})
