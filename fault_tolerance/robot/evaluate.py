"""Analyzing a robot (a Mechanism) at a configuration, with advice when that fails.

:func:`fault_tolerance.analyze` works on a Jacobian; :func:`analyze_mechanism` builds the
Jacobian of a robot at ``q`` first and, when the analysis is impossible there, says what
to try: a planar arm analyzed in the spatial task needs the planar task, and a singular
configuration needs another configuration.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import EQUAL_TOL, Report, analyze
from fault_tolerance.core.theory import COLUMN_CONDITIONS, optimum
from fault_tolerance.core.validate import check_mechanism
from fault_tolerance.errors import NotRedundantError, SingularConfigurationError


def is_planar(J: np.ndarray) -> bool:
    """True when a spatial (6, n) Jacobian only moves in a plane: rows z, roll, pitch are 0."""
    J = np.asarray(J, dtype=float)
    if J.shape[0] != 6:
        return False
    scale = float(np.abs(J).max()) or 1.0
    return bool(np.allclose(J[[2, 3, 4]], 0, atol=1e-9 * scale))


def singular_hint(mech: Any, J: np.ndarray) -> str:
    """Advice appended to a singular-configuration or not-redundant error (may be empty)."""
    if not mech.has_kinematics:
        return ""
    J = np.asarray(J, dtype=float)
    scale = float(np.abs(J).max()) or 1.0
    if mech.task == "position":
        if np.allclose(J[2], 0, atol=1e-9 * scale) and mech.n > 2:
            return "the arm is planar: try task='planar-position'"
        return ""
    if mech.task != "spatial":
        return ""
    if is_planar(J) and mech.n > 2:
        return "the arm is planar: try task='planar' or task='planar-position'"
    return "try another configuration q=..."


#: Perturbation sizes (rad, or m for prismatic joints) tried, in order, by
#: :func:`nearby_regular_configuration`, and the samples drawn at each size.
NEARBY_SCALES = (0.05, 0.2, 0.5, 1.5)
NEARBY_SAMPLES = 64
#: The widening stops at the first size whose best sample reaches this fraction of the
#: bound (9) on the worst rho for one failure.
NEARBY_FRACTION = 0.25


def nearby_regular_configuration(
    mech: Any, q: np.ndarray, decimals: int = 2
) -> tuple[np.ndarray, float, float] | None:
    """A non-singular configuration near ``q`` within the limits, or None if none is found.

    Returns:
        (q_near (n,), its worst-case rho for one failure, the perturbation size (rad or m)
        it was drawn at), or None.

    Draws :data:`NEARBY_SAMPLES` perturbations of each size in :data:`NEARBY_SCALES` (seeded:
    the same robot and q always give the same answer), clipped to the joint limits and
    rounded to ``decimals`` so that it can be typed back, and returns the member with the
    largest worst-case rho for one failure (singular members, by the scale-free rule of
    :func:`~fault_tolerance.batch.kernel.singular_mask`, never) of the first size at which it
    reaches :data:`NEARBY_FRACTION` of the bound (9), else the best regular member seen.
    """
    from fault_tolerance.core.analysis import bound
    from fault_tolerance.robot.worst_case import worst_case
    from fault_tolerance.sampling.seeds import generator

    rng = generator(0, "analyze.nearby")
    q = np.asarray(q, dtype=float)
    target = NEARBY_FRACTION * bound(mech.n, mech.r, 1)
    best, best_worst, best_scale = None, -1.0, 0.0
    for scale in NEARBY_SCALES:
        qs = q + rng.uniform(-scale, scale, size=(NEARBY_SAMPLES, q.size))
        qs = np.round(np.clip(qs, mech.lower, mech.upper), decimals)
        qs = np.clip(qs, mech.lower, mech.upper)  # rounding may step over a limit
        worst = worst_case(mech, qs, 1, singular_values=False).worst[:, 0]
        worst = np.where(np.isnan(worst), -1.0, worst)  # singular members lose
        k = int(np.argmax(worst))
        if worst[k] > best_worst and worst[k] >= 0:
            best, best_worst, best_scale = qs[k], float(worst[k]), scale
        if best_worst >= target:
            break
    return None if best is None else (best, best_worst, best_scale)


def singular_advice(mech: Any, q: np.ndarray, J: np.ndarray) -> str:
    """The hint for a singular spatial configuration: a nearby regular q to try, or search."""
    hint = singular_hint(mech, J)
    if hint != "try another configuration q=...":
        return hint
    near = nearby_regular_configuration(mech, q)
    if near is None:
        return hint
    qn, worst, scale = near
    values = ",".join(f"{v:g}" for v in qn)
    return (f"try another configuration, e.g. q={values} (each joint within {scale:g} of this "
            f"one; worst-case rho for one failure {worst:.3g} there), or search for the most "
            "fault-tolerant one")


def _not_redundant(mech: Any, hint: str) -> NotRedundantError:
    """The n <= m error; a Jacobian with more rows than columns may be J^T, or a DH table.

    Stop 40's audit: a J^T file without ``--transpose``, and a DH table without its header
    (read as a plain matrix), were "not redundant" and nothing more.
    """
    if mech.source == "jacobian" and mech.m > mech.n:
        error = NotRedundantError(mech.n, mech.m, hint=(
            f"the matrix has {mech.m} rows and {mech.n} columns (one per joint); if the file "
            "stores J^T (one row per joint), read it with transpose; a table without a "
            "header row is a Jacobian (a DH table needs the header alpha,a,theta,d, a strut "
            "table nx,ny,nz,rx,ry,rz)"))
        error.parameter = "transpose"
        return error
    return NotRedundantError(mech.n, mech.m, hint=hint)


def analyze_mechanism(
    mech: Any,
    q: Any = None,
    *,
    max_failures: int | None = None,
    tolerance: float = EQUAL_TOL,
) -> Report:
    """Analyze a mechanism's Jacobian at ``q`` (radians/metres; None: nominal).

    The joints of :attr:`~fault_tolerance.robot.mechanism.Mechanism.cannot_fail` take no
    part in any failed set.

    Raises:
        NotRedundantError: n <= m (with the planar hint when the arm is planar).
        SingularConfigurationError: J loses rank at ``q`` (with a hint).
        InputError: ``mech`` not a Mechanism (a robot name: load it with ``ft.load``), bad
            ``max_failures`` or ``tolerance``.
    """
    check_mechanism(mech, "analyze_mechanism")
    q = mech.check_q(q)
    J = mech.jacobian(q)
    hint = singular_hint(mech, J)
    if mech.n <= mech.m:
        raise _not_redundant(mech, hint if "planar" in hint else "")
    try:
        report = analyze(J, max_failures=max_failures, joint_names=mech.joint_names,
                         tolerance=tolerance, hint=hint, exclude=mech.cannot_fail_columns)
    except SingularConfigurationError as e:
        # only now, on the error path: sample for a regular configuration to suggest
        advice = singular_advice(mech, q, J)
        if advice == hint:
            raise
        raise SingularConfigurationError(e.rank, e.rows, e.singular_values, hint=advice) from e
    return with_optima(report, mech.task)


def with_optima(report: Report, task: str | None) -> Report:
    """``report`` with :attr:`Report.optima` for the task (none with joints that cannot fail).

    The proven optimum of each level (:func:`fault_tolerance.core.theory.optimum`) is a
    statement about every failed set, so a report over only some of them has none.
    """
    if report.excluded:
        return report
    task = task if task in COLUMN_CONDITIONS else None
    optima = tuple(optimum(report.n, report.m, lvl.f, task, level_bound=lvl.bound)
                   for lvl in report.levels)
    return dataclasses.replace(report, optima=optima)


__all__ = [
    "analyze_mechanism", "is_planar", "nearby_regular_configuration", "singular_advice",
    "singular_hint",
]
