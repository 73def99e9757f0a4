"""The :class:`~fault_tolerance.configsearch.result.SearchResult` of a chosen configuration.

:func:`assemble` analyzes the configuration a search chose (the full report, dexterity,
levels, the joints that were never fault tolerant, the pose errors, the free-swinging side)
and writes the one-line verdict.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import singular_mask
from fault_tolerance.configsearch.options import SearchOptions
from fault_tolerance.configsearch.result import (
    Dexterity,
    FreeSearch,
    LevelResult,
    SearchResult,
    null_space_shape,
)
from fault_tolerance.configsearch.robust import Robustness
from fault_tolerance.configsearch.starts import SearchSetup
from fault_tolerance.core.analysis import ZERO_TOL, Report, analyze
from fault_tolerance.core.numerics import first_worst
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.robot.mechanism import Mechanism

__all__ = ["CRITICAL_TOL", "SearchRun", "assemble"]

#: A single-failure rho at or below this counts as zero when naming critical joints.
CRITICAL_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class SearchRun:
    """How the search went (for the result's bookkeeping fields).

    Attributes:
        starts: starts completed.
        seconds: wall time.
        timed_out: the time limit stopped the search early.
        start_values: (starts, K') the values reached from each start (NaN where skipped).
        history: (seconds, evaluations, start, values) each time the best improved.
        robust: the sampled robust worst case at the result, or None.
        screened: configurations screened with the batch kernel.
    """

    starts: int
    seconds: float
    timed_out: bool
    start_values: np.ndarray
    history: tuple
    robust: Robustness | None
    screened: int


def _dexterity(J: np.ndarray, report: Report) -> Dexterity:
    """sigma_min, w, condition number, singular flag and post-failure w of J."""
    sv = np.linalg.svd(J, compute_uv=False)
    w = float(np.prod(sv))
    return Dexterity(
        sigma_min=float(sv[-1]),
        manipulability=w,
        condition=float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf"),
        singular=bool(singular_mask(J[None])[0]),
        post_failure=tuple(float(lvl.worst) * w for lvl in report.levels),
    )


def _critical(mech: Mechanism, report: Report, setup: SearchSetup,
              options: SearchOptions) -> tuple[str, ...]:
    """Joints whose failure gave rho = 0 at every configuration (if rho1 = 0 here).

    The structural test's joints (:mod:`fault_tolerance.failures.zero_sets`), else those
    zero at every configuration the search evaluated.
    A joint that cannot fail is never critical.
    """
    if report.levels[0].rho.min() > CRITICAL_TOL:
        return ()
    if options.structural is not None and options.structural.critical_joints():
        return options.structural.critical_joints()
    max_rho1 = setup.evaluator.max_rho1
    if setup.screened is not None:
        max_rho1 = np.maximum(max_rho1, setup.screened.screen.max_rho1)
    return tuple(mech.joint_names[i] for i in np.flatnonzero(max_rho1 <= CRITICAL_TOL)
                 if mech.joint_names[i] not in mech.cannot_fail)


def _verdict(mech: Mechanism, report: Report, levels: tuple[LevelResult, ...],
             critical: tuple[str, ...], evaluations: int, starts: int) -> str:
    """The locked-joint part of the one-line message."""
    if critical:
        return (
            f"{mech.name} cannot be fault tolerant: rho = 0 for a failure of "
            f"{', '.join(critical)} in every configuration evaluated "
            f"({evaluations} configurations from {starts} starts); "
            "such a joint never takes part in the self-motion"
        )
    if not report.levels[0].rho.min() > ZERO_TOL:
        return (
            f"no configuration found where every single failure keeps rho > 0 "
            f"(worst: {', '.join(report.levels[0].worst_joints)})"
        )
    return "; ".join(
        f"worst rho{lvl.f} = {lvl.worst:.4f} (bound {lvl.bound:.4f}) at "
        f"{', '.join(lvl.worst_joints)}"
        + tie_note(lvl.worst_ties)
        for lvl in levels if lvl.optimized
    )


def tie_note(ties: int) -> str:
    """The verdict's note on the sets tied with the named worst one ("" for none).

    " (and 1 more set tied with it)", " (and 3 more sets tied with it)".
    """
    if ties <= 1:
        return ""
    more = ties - 1
    return f" (and {more} more {'set' if more == 1 else 'sets'} tied with it)"


def _structural_note(options: SearchOptions) -> str:
    """The levels f <= r with structural zero sets, in words ("" without any)."""
    st = options.structural
    if st is None:
        return ""
    notes = [st.describe(lvl.f) for lvl in st.levels if lvl.f <= st.r and lvl.f > 1
             and len(lvl.zero)]
    return "; ".join(n for n in notes if n) + (" (not optimized)" if notes else "")


def _level_results(report: Report, options: SearchOptions) -> tuple[LevelResult, ...]:
    """The :class:`LevelResult` of each level, with its structural zero sets."""
    st = options.structural
    out = []
    for lvl in report.levels:
        zs = None if st is None else st.level(lvl.f)
        out.append(LevelResult(
            f=lvl.f, worst=lvl.worst, worst_joints=lvl.worst_joints, bound=lvl.bound,
            optimized=lvl.f in options.levels,
            structural_zero=lvl.f > report.r or (zs is not None and len(zs.zero) > 0),
            zero_sets=None if zs is None or st is None else zs.to_dict(st.joint_names),
            worst_ties=lvl.worst_ties))
    return tuple(out)


def _message(locked: str, free: FreeSearch | None, expected: float | None,
             structural: str = "") -> str:
    """The verdict with the free-swinging and the expected parts in front."""
    message = locked + (f"; {structural}" if structural else "")
    if free is not None:
        head = "; ".join(
            f"worst free-swinging rho{lvl['f']} = {lvl['worst']:.4f} at "
            f"{', '.join(lvl['worst_joints'])}" for lvl in free.levels)
        if free.excluded_joints:
            head += f" (without {', '.join(free.excluded_joints)}: always 0 when free)"
        message = head + "; locked: " + message
    if expected is not None:
        kind = "free-swinging " if free is not None else ""
        message = f"expected {kind}rho given one failure = {expected:.4f}; " + message
    return message


def free_side(mech: Mechanism, q: np.ndarray, options: SearchOptions,
              setup: SearchSetup) -> FreeSearch:
    """The :class:`FreeSearch` of the chosen configuration (failure modes free and both)."""
    from fault_tolerance.failures import failure_report
    from fault_tolerance.failures.structural import reason

    evaluator = setup.evaluator
    report = failure_report(analyze(mech.jacobian(q), max_failures=options.max_failures,
                                    joint_names=mech.joint_names,
                                    exclude=mech.cannot_fail_columns),
                            mass_matrix=mech.mass_matrix(q), failure_mode=FailureMode.BOTH)
    out = []
    for lvl in report.free or ():
        if lvl.f not in options.levels:
            continue
        keep = evaluator.free_keep[lvl.f]
        k = int(np.flatnonzero(keep)[first_worst(lvl.rho[keep])]) if keep.any() else int(
            first_worst(lvl.rho))
        out.append({"f": lvl.f, "worst": float(lvl.rho[k]), "worst_joints": list(lvl.names(k)),
                    "worst_all": float(lvl.worst), "bound": float(lvl.bound)})
    ev = evaluator(q)
    return FreeSearch(
        failure_mode=evaluator.failure_mode.value,
        excluded_joints=tuple(mech.joint_names[i] for i in evaluator.free_excluded),
        reason=reason(mech, evaluator.free_excluded), levels=tuple(out),
        objective=options.objective.values(evaluator, ev), report=report,
    )


def _pose_fields(setup: SearchSetup, q: np.ndarray) -> dict[str, Any]:
    """pose, pose_error and pose_errors of the result (None without a pose)."""
    if setup.constraint is None or setup.target is None:
        return {"pose": None, "pose_error": None, "pose_errors": None}
    errs = setup.constraint.errors(q)
    return {"pose": np.asarray(setup.target.values, dtype=float),
            "pose_error": float(max(errs)), "pose_errors": errs}


def assemble(mech: Mechanism, q: np.ndarray, options: SearchOptions, setup: SearchSetup,
             run: SearchRun) -> SearchResult:
    """Analyze the chosen configuration q and assemble the :class:`SearchResult`."""
    names = mech.joint_names
    J = mech.jacobian(q)
    report = analyze(J, max_failures=options.max_failures, joint_names=names,
                     exclude=mech.cannot_fail_columns)
    levels = _level_results(report, options)
    critical = _critical(mech, report, setup, options)
    free = None if options.failure.mode is FailureMode.LOCKED else free_side(
        mech, q, options, setup)
    expected = options.objective.expected_rho(setup.evaluator, q)
    locked = _verdict(mech, report, levels, critical, setup.evaluator.evaluations, run.starts)
    return SearchResult(
        robot=mech.name, joint_names=names, q=np.asarray(q, dtype=float), levels=levels,
        report=report, null_space=null_space_shape(report.null_space),
        at_limits=tuple(names[i] for i in np.flatnonzero(setup.space.at_limits(q))),
        fault_tolerant=bool(report.levels[0].rho.min() > ZERO_TOL),
        always_critical_joints=critical,
        message=_message(locked, free, expected, _structural_note(options)),
        evaluations=setup.evaluator.evaluations, starts=run.starts,
        requested_starts=options.budget.starts, seconds=run.seconds, seed=options.seed,
        timed_out=run.timed_out, level_tolerance=options.tolerance, **_pose_fields(setup, q),
        start_values=run.start_values, history=run.history, dexterity=_dexterity(J, report),
        floor=setup.floor, objective=options.objective.name, robust=run.robust,
        screened=run.screened, length_scale=float(mech.length_scale),
        warnings=tuple(w for w in (mech.unit_warning(),) if w),
        expected_rho=expected,
        probabilities=None if expected is None else np.asarray(options.failure.probabilities,
                                                               dtype=float),
        failure_mode=options.failure.mode.value, free=free,
        excluded_joints=tuple(mech.cannot_fail),
    )
