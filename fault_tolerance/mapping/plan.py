"""The plan of a map (:class:`~fault_tolerance.mapping.chunk.ChunkPlan`), made before any chunk.

:func:`plan_map` checks the robot against the settings and the failure model, fixes the
sampled joint box, the rho levels counted per f, the joints left out of the free-swinging
worst case and the dexterity floor (the given one, or :data:`FLOOR_FRACTION` times the median
w(J) of a deterministic pilot sample: the first :data:`PILOT_SAMPLES` configurations of
chunk 0), all before any chunk runs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.core.invariant import present
from fault_tolerance.core.validate import check_max_failures, check_problem_size
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.failures.model import FailureModel
from fault_tolerance.mapping.chunk import ChunkPlan, evaluate
from fault_tolerance.mapping.settings import MapSettings
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec
from fault_tolerance.sampling.box import joint_box
from fault_tolerance.sampling.points import chunk_configurations

__all__ = ["FLOOR_FRACTION", "PILOT_SAMPLES", "check_mappable", "pilot_floor", "plan_map"]

#: Default dexterity floor: this fraction of the median w(J) of the pilot sample.
FLOOR_FRACTION = 0.1
#: Configurations of the pilot sample that sets the default floor.
PILOT_SAMPLES = 4096


def check_mappable(mech: Mechanism, max_failures: int) -> None:
    """Refuse a robot without kinematics or redundancy, or a K it cannot take.

    Raises:
        InputError: a constant Jacobian, K > n.
        NotRedundantError: n <= m.
        ProblemTooLarge: too many failure subsets.
    """
    if not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has a constant Jacobian and no tip "
                         "position to map; map needs a kinematic chain (URDF, DH or robot name)")
    if mech.r < 1:
        raise NotRedundantError(mech.n, mech.m)
    K = check_max_failures(max_failures, mech.n)
    check_problem_size(mech.n, mech.m, K)  # before any sample is drawn


def _thresholds(mech: Mechanism, failure: FailureModel, K: int) -> tuple[float, ...] | None:
    """The keep-probability thresholds (with probabilities; rho_min alone is refused)."""
    if failure.probabilities is not None:
        return failure.thresholds(mech, K)
    if failure.rho_min is not None:
        raise InputError("rho_min is the threshold of the keep probability; it needs "
                         "failure probabilities", parameter="rho_min")
    return None


def plan_map(mech: Mechanism, robot: RobotSpec | None, settings: MapSettings,
             failure: FailureModel, floor: DexterityFloor, engine: EngineOptions
             ) -> tuple[ChunkPlan, DexterityFloor]:
    """The chunk plan of a map and its dexterity floor (module docstring), before any chunk.

    Raises:
        InputError, NotRedundantError, ProblemTooLarge: see :func:`check_mappable`.
        ModelError: failure mode free or both without link inertias.
    """
    K = settings.max_failures
    check_mappable(mech, K)
    failure.check(mech, K)
    thresholds = _thresholds(mech, failure, K)
    box = joint_box(mech)
    plan = ChunkPlan(
        robot=robot, lower=tuple(box.lower.tolist()), upper=tuple(box.upper.tolist()),
        seed=settings.seed, chunk_size=int(engine.chunk_size), samples=settings.samples,
        max_failures=K, voxel=settings.voxel, planar=mech.task == "planar", floor=0.0,
        levels=tuple(settings.threshold * bound(mech.n, mech.r, f) for f in range(1, K + 1)),
        failure=failure, thresholds=thresholds,
        free_excluded=failure.excluded(mech, box, settings.seed),
        cannot_fail=failure.apply(mech).cannot_fail_columns,
    )
    floor = pilot_floor(mech, plan, floor)
    value = present(floor.min_manipulability, "pilot_floor resolves a pending floor")
    return replace(plan, floor=float(value)), floor


def pilot_floor(mech: Mechanism, plan: ChunkPlan, floor: DexterityFloor) -> DexterityFloor:
    """The floor: the given one, or :data:`FLOOR_FRACTION` x the median w(J) of the pilot."""
    if not floor.pending:
        return floor
    size = min(PILOT_SAMPLES, plan.samples, plan.chunk_size)
    qs = chunk_configurations(np.array(plan.lower), np.array(plan.upper), plan.seed, 0,
                              plan.chunk_size, plan.samples)[:size]
    wc = evaluate(mech, qs, 1, plan.cannot_fail)
    return floor.resolve(wc.manipulability[~wc.singular], f"the first {size} samples",
                         FLOOR_FRACTION)
