"""The whole design: null space -> Jacobian -> DH table and strut table -> verification."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import comb, isqrt
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import Report, analyze
from fault_tolerance.core.numerics import ZERO_TOL
from fault_tolerance.core.theory import optimum, theory
from fault_tolerance.core.validate import MAX_NULL_SPACE_ENTRIES, check_seed, short_int
from fault_tolerance.design.null_space import (
    NullSpaceResult,
    check_integer,
    check_request,
    design_null_space,
    given_null_space,
)
from fault_tolerance.design.realize import (
    check_tip_length,
    dh_from_jacobian,
    struts_from_jacobian,
    verify_dh,
)
from fault_tolerance.design.report import Design, DesignLevel
from fault_tolerance.design.synthesis import complement_basis, synthesize
from fault_tolerance.design.zero_levels import ZeroLevel, zero_level
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import DesignError, ProblemTooLarge
from fault_tolerance.optimize.budget import Budget


def check_design(n: int, m: int, max_failures: Any) -> int:
    """Validate a design request (n joints, task dimension m, K failures) before any work.

    Returns K as an int (2.0 taken as 2, as every entry point takes it).

    Raises:
        InputError: n or m not a whole number (an int or a numpy integer, not a bool), K
            not one.
        DesignError: m < 1, n < m + 1, K < 1 or K > n - m (the message names the parameter).
        ProblemTooLarge: more failure subsets than an analysis supports, or n^2 above
            :data:`~fault_tolerance.core.validate.MAX_NULL_SPACE_ENTRIES`.
    """
    check_integer(m, "m")
    if m < 1:
        raise DesignError(f"m (the task dimension) must be a whole number >= 1, got {m!r}",
                          parameter="m")
    check_integer(n, "n")
    if n < m + 1:
        least, dim = short_int(m + 1), short_int(m)  # --task-dim 1e400: no 401 digits
        raise DesignError(
            f"n must be >= {least}: a redundant robot for a task of dimension {dim} needs at "
            f"least {least} joints, got {short_int(n)}", parameter="n"
        )
    K = check_request(n, n - m, max_failures)
    if n * n > MAX_NULL_SPACE_ENTRIES:  # the realization and its analysis take (n, n) SVDs
        raise ProblemTooLarge(
            f"a design of n = {n:,} joints realizes a ({m}, {n}) Jacobian through ({n}, {n}) "
            f"matrices ({n * n * 8 / 2**30:.3g} GiB each); at most "
            f"{MAX_NULL_SPACE_ENTRIES:,} entries are supported: use n <= "
            f"{isqrt(MAX_NULL_SPACE_ENTRIES):,}", count=n * n, limit=MAX_NULL_SPACE_ENTRIES,
            parameter="n")
    return K


def design_robot(
    n: int,
    m: int = 6,
    max_failures: int = 1,
    *,
    orthogonal: bool = False,
    order: Sequence[int] | None = None,
    seed: int = 0,
    starts: int = 12,
    synthesis_starts: int = 8,
    method: str = "auto",
    tip_length: float = 0.0,
    verify: bool = True,
    progress: Progress | None = None,
    time_limit: float | None = None,
    null_space: np.ndarray | None = None,
) -> Design:
    """Design an optimally fault-tolerant robot with n joints for a task of dimension m.

    Args:
        n: number of joints (n >= m + 1).
        m: task dimension; 6 (spatial) gives a line Jacobian, a DH arm and a strut table.
        max_failures: K, the number of failures designed for (lexicographic, 1 <= K <= r).
        orthogonal: require J J^T diagonal (an orthogonal Gough-Stewart platform).
        order: DH column order (0-based permutation); default the natural order.
        seed: random seed (null-space multi-start and synthesis).
        starts: null-space starts (numerical method).
        synthesis_starts: random starts of the Jacobian synthesis.
        method: null-space method (see :func:`.null_space.design_null_space`).
        tip_length: offset of the tip frame along the last axis of the DH arm.
        verify: reload the DH table with Pinocchio and compare rho (``dh_check``).
        progress: called as ``progress(done, total, stage=..., unit=...)`` by the stages:
            ``stage="null space"`` (numerical method) and ``stage="jacobian"`` (synthesis);
            see :mod:`fault_tolerance.engine.progress`.
        time_limit: seconds (> 0) for the numerical null-space search; when it runs out the
            design continues with the best null space found so far (``timed_out``).
        null_space: a given (n, r) null space (any basis) to realize instead of designing one
            (e.g. eq. (12)); n and m must match its shape.

    Returns:
        A :class:`Design` (``success`` False with the reason when no line Jacobian was found).

    Raises:
        InputError: n, m or max_failures not a whole number (a string, a fraction, None;
            max_failures = 2.0 is taken as 2, as every entry point takes it).
        DesignError: n < m + 1, K < 1, K > r, or other bad arguments.
        ProblemTooLarge: a design too large for memory (:func:`check_design`).
    """
    max_failures = check_design(n, m, max_failures)
    seed = check_seed(seed)
    budget = Budget.of(starts, time_limit=time_limit, error=DesignError)
    if isinstance(synthesis_starts, bool) or int(synthesis_starts) != synthesis_starts or (
            synthesis_starts < 1):
        raise DesignError(f"synthesis_starts must be a whole number >= 1, got "
                          f"{synthesis_starts!r}", parameter="synthesis_starts")
    tip_length = check_tip_length(tip_length)
    check_progress(progress)
    th = theory(n, m, max_failures)
    ns = _null_space(n, m, max_failures, null_space, method=method, seed=seed,
                     starts=budget.starts, progress=progress, deadline=budget.deadline())
    part = _realize(ns, m, max_failures, orthogonal=orthogonal, order=order, seed=seed,
                    starts=synthesis_starts, tip_length=tip_length, verify=verify,
                    progress=progress)
    report = analyze(part.jacobian, max_failures=max_failures,
                     joint_names=tuple(f"joint{i + 1}" for i in range(n)))
    levels = _levels(report, n, m)
    zero, warnings = _zero_warning(ns, levels)
    return Design(
        n=n, m=m, r=n - m, max_failures=max_failures, levels=levels, null_space=ns,
        theory=th, jacobian=np.asarray(part.jacobian),
        synthesis=part.synthesis, analysis=report, dh=part.dh, struts=part.struts,
        dh_check=part.dh_check, success=part.success, message=part.message, zero_level=zero,
        warnings=warnings, seed=seed,
    )


def _null_space(n: int, m: int, failures: int, given: np.ndarray | None,
                **options: Any) -> NullSpaceResult:
    """The designed null space, or the given one (checked against n and m)."""
    if given is None:
        return design_null_space(n, n - m, failures, **options)
    ns = given_null_space(given, failures)
    if ns.n != n or ns.r != n - m:
        raise DesignError(
            f"the given null space is {ns.n} x {ns.r}, but n = {n}, m = {m} need "
            f"{n} x {n - m}"
        )
    return ns


@dataclass(frozen=True, eq=False)
class _Realization:
    """The Jacobian of a null space and, for m = 6, its line synthesis, DH arm and struts."""

    jacobian: np.ndarray
    success: bool
    message: str
    synthesis: Any = None
    dh: Any = None
    struts: Any = None
    dh_check: Any = None


def _realize(ns: NullSpaceResult, m: int, failures: int, *, orthogonal: bool,
             order: Sequence[int] | None, seed: int, starts: int, tip_length: float,
             verify: bool, progress: Progress | None) -> _Realization:
    """The Jacobian of N: the orthonormal complement, or (m = 6) synthesized lines."""
    N = ns.matrix
    if m != 6:
        extra = "; the orthonormal complement of N is orthogonal (cond 1)" if orthogonal else ""
        return _Realization(complement_basis(N).T, ns.success, ns.message + extra)
    synthesis = synthesize(N, orthogonal=orthogonal, seed=seed, starts=starts,
                           progress=progress)
    if not synthesis.success:
        return _Realization(complement_basis(N).T, False, synthesis.message, synthesis)
    J = synthesis.jacobian
    dh = dh_from_jacobian(J, order=order, tip_length=tip_length)
    return _Realization(J, ns.success, f"{ns.message}; {synthesis.message}", synthesis, dh,
                        struts_from_jacobian(J), verify_dh(dh, J, failures) if verify else None)


def _levels(report: Report, n: int, m: int) -> tuple[DesignLevel, ...]:
    """The design's levels: the analysis with the proven optimum and the zero count."""
    return tuple(
        DesignLevel(
            f=lvl.f, worst=lvl.worst, worst_joints=lvl.worst_joints, bound=lvl.bound,
            optimum=optimum(n, m, lvl.f), mean_speed_ratio=lvl.mean_speed_ratio,
            zero_subsets=int(np.sum(np.asarray(lvl.rho) < ZERO_TOL)),
            min_speed_ratio=lvl.min_speed_ratio, worst_ties=lvl.worst_ties,
        )
        for lvl in report.levels
    )


def _zero_warning(ns: NullSpaceResult, levels: tuple[DesignLevel, ...]
                  ) -> tuple[ZeroLevel | None, tuple[str, ...]]:
    """The diagnosis and the warning of the first level with a worst rho of 0, if any."""
    first = next((lv for lv in levels if lv.zero_subsets), None)
    if first is None:
        return None, ()
    given = ns.method == "given"
    zero = zero_level(ns.matrix, first.f) if first.f >= 2 and not given else None
    if zero is not None:
        return zero, (zero.message,)
    return None, (
        f"f = {first.f}: the {'given null space has' if given else 'designed'} worst "
        f"rho {'' if given else 'is '}0 ({first.zero_subsets} of {comb(ns.n, first.f)} "
        f"{first.f}-joint failures lose full motion)",
    )
