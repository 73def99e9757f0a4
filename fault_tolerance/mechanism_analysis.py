"""Analyzing a robot (a Mechanism) at a configuration, with advice when that fails.

:func:`fault_tolerance.analyze` works on a Jacobian; :func:`analyze_mechanism` builds the
Jacobian of a robot at ``q`` first and, when the analysis is impossible there, says what
to try: a planar arm analyzed in the spatial task needs the planar task, and a singular
configuration needs another configuration.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .analysis import EQUAL_TOL, Report, analyze
from .errors import NotRedundantError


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


def analyze_mechanism(
    mech: Any,
    q: Any = None,
    *,
    max_failures: int | None = None,
    tolerance: float = EQUAL_TOL,
) -> Report:
    """Analyze a mechanism's Jacobian at ``q`` (radians/metres; None: nominal).

    Raises:
        NotRedundantError: n <= m (with the planar hint when the arm is planar).
        SingularConfigurationError: J loses rank at ``q`` (with a hint).
        InputError: bad ``max_failures`` or ``tolerance``.
    """
    q = mech.check_q(q)
    J = mech.jacobian(q)
    hint = singular_hint(mech, J)
    if mech.n <= mech.m:
        raise NotRedundantError(mech.n, mech.m, hint=hint if "planar" in hint else "")
    return analyze(J, max_failures=max_failures, joint_names=mech.joint_names,
                   tolerance=tolerance, hint=hint)


__all__ = ["analyze_mechanism", "is_planar", "singular_hint"]
