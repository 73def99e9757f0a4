"""One task of a per-point optimal map: a slice of the targets -> their optima.

:class:`OptimalPlan` is small and picklable (the robot's spec, the target numbers, the
floor, the seeds, a neighbour-seeding round's starts), so a Dask worker loads the mechanism
once (:meth:`~fault_tolerance.robot.spec.RobotSpec.cached`) and runs
:func:`~fault_tolerance.mapping.optimal.optimum.optimize_targets` on its slice (or
:func:`~fault_tolerance.mapping.optimal.optimum.seeded_targets` from the starts).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.invariant import present
from fault_tolerance.mapping.optimal.optimum import (
    TargetOptima,
    optimize_targets,
    seeded_targets,
)
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec

__all__ = ["OptimalPlan", "optimal_chunk", "optimal_chunk_with"]


@dataclass(frozen=True, eq=False)
class OptimalPlan:
    """Everything a task needs besides its index.

    Attributes:
        robot: the spec (in the cells' task), or None for a mechanism handed in process.
        targets: (T, k) the targets of every cell, in the cells' task form.
        chunk: targets per task.
        floor: the dexterity floor on w(J).
        seeds: inverse-kinematics seeds per target.
        seed: seed of the seeds (and of the r >= 2 ascent, split by task).
        cannot_fail: joints that cannot fail (``exclude_failures``): every worst case is
            over the failures of the others (a spec does not carry them).
        starts: (T, S, n) configurations each target is polished from instead (a round of
            neighbour seeding, :mod:`.neighbours`; NaN rows: none), or None.
    """

    robot: RobotSpec | None
    targets: np.ndarray
    chunk: int
    floor: float
    seeds: int
    seed: int
    cannot_fail: tuple[str, ...] = ()
    starts: np.ndarray | None = None

    @property
    def tasks(self) -> int:
        """Number of tasks."""
        return -(-len(self.targets) // self.chunk)


def optimal_chunk(plan: OptimalPlan, chunk: int, mech: Mechanism | None = None
                  ) -> TargetOptima:
    """The optima of the targets of task ``chunk`` (the plan's robot loaded once per process)."""
    if mech is None:
        mech = present(plan.robot, "a plan without a robot runs with its mechanism").cached()
    mech = mech.with_cannot_fail(plan.cannot_fail)
    part = slice(chunk * plan.chunk, (chunk + 1) * plan.chunk)
    rows = plan.targets[part]
    if plan.starts is not None:
        return seeded_targets(mech, rows, plan.starts[part], plan.floor)
    return optimize_targets(mech, rows, plan.floor, plan.seeds, plan.seed, chunk)


def optimal_chunk_with(mech: Mechanism, plan: OptimalPlan, chunk: int) -> TargetOptima:
    """:func:`optimal_chunk` of a mechanism handed in process."""
    return optimal_chunk(plan, chunk, mech)
