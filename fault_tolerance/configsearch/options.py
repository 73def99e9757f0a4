"""The validated arguments of one configuration search: :class:`SearchOptions`.

:func:`search_options` checks the keyword arguments of :func:`fault_tolerance.search`
against a mechanism, before any work: the mechanism, the levels and their size, the budget
(:class:`~fault_tolerance.optimize.budget.Budget`), the tolerance, the seed, the failure
model and the objective, the robust box, the floor
(:class:`~fault_tolerance.core.floor.DexterityFloor`), the objective's failure modes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fault_tolerance.configsearch.explore import DEFAULT_GENERATIONS
from fault_tolerance.configsearch.objective import Objective, check_failure_mode, make_objective
from fault_tolerance.configsearch.robust import MAX_RADIUS, MAX_ROBUST_SAMPLES
from fault_tolerance.configsearch.screen import DEFAULT_SCREEN
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.core.validate import (
    check_at_most,
    check_failable,
    check_max_failures,
    check_problem_size,
    check_seed,
)
from fault_tolerance.errors import InputError, NotRedundantError, SearchError
from fault_tolerance.failures.model import FailureModel
from fault_tolerance.failures.zero_sets import StructuralZeros, structural_zeros
from fault_tolerance.optimize.budget import Budget
from fault_tolerance.robot.mechanism import Mechanism

__all__ = ["SearchOptions", "search_options", "search_source"]


def search_source(source: Any, parameter: str = "mech") -> Mechanism:
    """The searched mechanism: a Mechanism as given; a robot name or file loaded by ``ft.load``.

    Raises:
        InputError: ``source`` is neither a Mechanism nor a str or path (a number, None, an
            array: a Jacobian has no configuration to search).
        SourceNotFound, ModelError: as :func:`fault_tolerance.load`.
    """
    if isinstance(source, Mechanism):
        return source
    if isinstance(source, (str, os.PathLike)):
        from fault_tolerance.robot.loaders import load

        return load(source)
    raise InputError(
        f"{parameter} must be a Mechanism (ft.load(...)) or a robot name or file (a str or "
        f"path), got {type(source).__name__}; a Jacobian matrix has no configuration to "
        "search (analyze it with ft.analyze)", parameter=parameter)


@dataclass(frozen=True, eq=False)
class SearchOptions:
    """One search's settings, checked (see :func:`fault_tolerance.search` for each).

    Attributes:
        max_failures: K, the reported levels.
        levels: the optimized levels f = 1..min(K, r), without the levels that have a
            structural zero set (rho = 0 at every configuration: nothing to optimize; level
            1 is always optimized).
        budget: the refined starts, the screened configurations (0 = Sobol starts) and the
            time limit (:class:`~fault_tolerance.optimize.budget.Budget`).
        seed: the seed of every sample.
        pose: the pose to hold as given (numbers or ``pin.SE3``), or None.
        use_limits: respect the joint limits.
        include_nominal: start from ``mech.q0`` too.
        tolerance: the lexicographic tolerance on rho.
        generations: differential-evolution generations (0 = none).
        floor: the :class:`~fault_tolerance.core.floor.DexterityFloor` (W pending: the default
            from the screening sample).
        objective: the :class:`~fault_tolerance.configsearch.objective.Objective`.
        robust_radius: half-width of the reported perturbation box (0 = skip).
        robust_samples: sampled perturbations of the robust worst case.
        failure: the :class:`~fault_tolerance.failures.model.FailureModel` (its mode, and
            the probabilities of the expected objective).
        structural: the structural zero sets of the levels
            (:mod:`fault_tolerance.failures.zero_sets`).
    """

    max_failures: int
    levels: tuple[int, ...]
    budget: Budget
    seed: int
    pose: Any
    use_limits: bool
    include_nominal: bool
    tolerance: float
    generations: int
    floor: DexterityFloor
    objective: Objective
    robust_radius: float
    robust_samples: int
    failure: FailureModel
    structural: StructuralZeros | None = None


def _optimized(zeros: StructuralZeros, K: int, r: int) -> tuple[int, ...]:
    """Levels 1..min(K, r) up to the first one with a structural zero set (level 1 always).

    A zero set at level f makes every higher level zero too (its supersets).
    """
    top = min(K, r)
    for lvl in zeros.levels[:top]:
        if len(lvl.zero):
            top = lvl.f - 1
            break
    return tuple(range(1, max(top, 1) + 1))


def _searchable(mech: Mechanism) -> None:
    """Refuse a constant Jacobian (nothing to search) and a robot without redundancy."""
    if not mech.has_kinematics:
        raise SearchError(
            f"{mech.name} ({mech.source}) has a constant Jacobian, so there is no configuration "
            "to search; analyze it as it is (ft.analyze)"
        )
    if mech.n <= mech.m:
        raise NotRedundantError(mech.n, mech.m)


def _levels(mech: Mechanism, failures: Any) -> int:
    """K, after the levels' size is checked (default min(r, 3, the joints that can fail))."""
    failable = mech.n - len(mech.cannot_fail)
    K = min(mech.r, 3, failable) if failures is None else check_max_failures(failures, mech.n)
    check_failable(K, mech.n, mech.cannot_fail_columns)
    check_problem_size(mech.n, mech.m, K)  # the subsets of every level, before any start
    return int(K)


def _positive(value: Any, name: str, zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``zero``), the message naming the parameter."""
    if not (np.isfinite(value) and (value >= 0 if zero else value > 0)):
        raise InputError(f"{name} must be {'>= 0' if zero else 'a positive number'}, got "
                         f"{value!r}", parameter=name)
    return float(value)


def _generations(explore: Any, levels: tuple[int, ...], pose: Any) -> int:
    """The differential-evolution generations (default: multi-level searches without a pose)."""
    generations = ((DEFAULT_GENERATIONS if len(levels) > 1 and pose is None else 0)
                   if explore is None else int(explore))
    if generations < 0:
        raise InputError(f"explore must be >= 0 generations, got {explore}",
                         parameter="explore")
    return generations


def search_options(mech: Mechanism, *, budget: Budget, floor: DexterityFloor,
                   failure: FailureModel, **kw: Any) -> SearchOptions:
    """Check a search's option values and its other keyword arguments (all, by name).

    Args:
        mech: the mechanism searched.
        budget: starts, screen (None: :data:`~.screen.DEFAULT_SCREEN`) and time limit.
        floor: the dexterity floor (W pending: the default from the screening sample).
        failure: the failure mode and the probabilities of the expected objective.
        **kw: ``max_failures``, ``seed``, ``pose``, ``use_limits``, ``include_nominal``,
            ``level_tolerance``, ``explore``, ``objective``, ``robust_radius`` and
            ``robust_samples`` of :func:`fault_tolerance.search`.

    Raises:
        SearchError: a constant-Jacobian mechanism.
        NotRedundantError: n <= m.
        InputError: an invalid argument (the message names it).
        ModelError: failure mode free or both without link inertias.
    """
    _searchable(mech)
    K = _levels(failure.apply(mech), kw["max_failures"])
    if failure.cannot_fail:
        failure.check(mech, K)
    if budget.screen is None:
        budget = replace(budget, screen=DEFAULT_SCREEN)
    tolerance = _positive(kw["level_tolerance"], "level_tolerance")
    seed = check_seed(kw["seed"])
    objective = make_objective(kw["objective"], mech, failure.probabilities)
    radius = _positive(kw["robust_radius"], "robust_radius", zero=True)
    if radius > MAX_RADIUS:
        raise InputError(f"robust_radius must be at most {MAX_RADIUS:g} (rad, or m for "
                         f"prismatic joints), got {radius!r}", parameter="robust_radius")
    samples = kw["robust_samples"]
    if int(samples) != samples or samples < 1:
        raise InputError(f"robust_samples must be a whole number >= 1, got {samples!r}",
                         parameter="robust_samples")
    check_at_most(int(samples), MAX_ROBUST_SAMPLES, "robust_samples", "the perturbed "
                  "configurations are held in memory")
    check_failure_mode(objective, failure.mode, mech)
    zeros = structural_zeros(mech, K)
    levels = _optimized(zeros, K, mech.r)
    return SearchOptions(
        max_failures=K, levels=levels, budget=budget, seed=seed, pose=kw["pose"],
        use_limits=bool(kw["use_limits"]), include_nominal=bool(kw["include_nominal"]),
        tolerance=tolerance, generations=_generations(kw["explore"], levels, kw["pose"]),
        floor=floor, objective=objective, robust_radius=radius, robust_samples=int(samples),
        failure=failure, structural=zeros,
    )
