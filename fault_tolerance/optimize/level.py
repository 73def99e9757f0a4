"""One level of a lexicographic max-min problem, solved exactly in epigraph form by SLSQP.

Level k of a :class:`~fault_tolerance.optimize.problem.Problem` is, with the epigraph
variable t,

    maximize t  subject to  m_k(x) >= t            (every piece of level k),
                            m_g(x) >= c_g          (every lower level g with a floor),
                            g(x) >= 0, e(x) = 0    (the problem's extra constraints),
                            bounds on x,

from x0 with t0 = min m_k(x0). The solve stops at the deadline (checked after every
iteration and at every function evaluation) with the last iterate. The end is retracted
onto the feasible set, and the **never-worse guard** returns the start instead when the
start met the floors and side constraints but the end falls below its level value or
breaks a floor or a side constraint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.deadline import Deadline, DeadlineReached
from fault_tolerance.optimize.problem import Problem

__all__ = ["CONSTRAINT_TOL", "TIMED_OUT", "LevelOutcome", "epigraph", "solve_level"]

#: A floor counts as kept down to this below it (normalized merit units): far above SLSQP's
#: constraint accuracy, far below the lexicographic tolerances.
CONSTRAINT_TOL = 1e-8
#: ``LevelOutcome.status`` of a solve that the deadline stopped.
TIMED_OUT = -1


@dataclass(frozen=True, eq=False)
class LevelOutcome:
    """The end of one level solve.

    Attributes:
        x: (d,) the retracted end (or the start, when the guard reverted).
        values: the level values at ``x`` (L,).
        iterations: SLSQP iterations (0 when the deadline stopped it).
        status: SLSQP's exit status (0 = converged), :data:`TIMED_OUT` for the deadline.
        converged: SLSQP reported convergence (status 0).
        timed_out: the deadline stopped the solve.
        reverted: the never-worse guard returned the start.
    """

    x: np.ndarray
    values: tuple[float, ...]
    iterations: int
    status: int
    converged: bool
    timed_out: bool
    reverted: bool


def epigraph(
    problem: Problem, level: int, cuts: dict[int, float], x0: np.ndarray
) -> tuple[Callable[[np.ndarray], tuple[float, np.ndarray]], list[dict]]:
    """The SLSQP objective and constraint dictionaries of ``level`` over z = (x, t).

    Args:
        problem: the problem.
        level: the level maximized.
        cuts: merit floor c_g per lower level g.
        x0: (d,) a point of the problem (tells whether it has equality constraints).

    Returns:
        ``(objective, constraints)``: ``objective(z) -> (-t, gradient)`` and the ``ineq``
        (and, when the problem has one, ``eq``) constraints with analytic Jacobians.
    """
    def objective(z: np.ndarray) -> tuple[float, np.ndarray]:
        grad = np.zeros(z.size)
        grad[-1] = -1.0
        return -float(z[-1]), grad

    def ineq(z: np.ndarray) -> np.ndarray:
        x = z[:-1]
        parts = [problem.merit_values(x, level) - z[-1]]
        parts += [problem.merit_values(x, g) - c for g, c in cuts.items()]
        extra = problem.inequality(x)
        if extra is not None:
            parts.append(np.asarray(extra[0], dtype=float))
        return np.concatenate(parts)

    def ineq_jac(z: np.ndarray) -> np.ndarray:
        x = z[:-1]
        J = problem.merit(x, level)[1]
        rows = [_padded(J, -1.0)] + [_padded(problem.merit(x, g)[1], 0.0) for g in cuts]
        extra = problem.inequality(x)
        if extra is not None:
            rows.append(_padded(extra[1], 0.0))
        return np.vstack(rows)

    constraints = [{"type": "ineq", "fun": ineq, "jac": ineq_jac}]
    if problem.equality(x0) is not None:
        constraints.append({
            "type": "eq",
            "fun": lambda z: np.asarray(problem.equality_values(z[:-1]), dtype=float),
            "jac": lambda z: _padded(problem.equality(z[:-1])[1], 0.0),  # type: ignore[index]
        })
    return objective, constraints


def _padded(J: np.ndarray, dt: float) -> np.ndarray:
    """A Jacobian over x (k, d) as one over z = (x, t): the column dt appended."""
    J = np.atleast_2d(np.asarray(J, dtype=float))
    return np.hstack([J, np.full((J.shape[0], 1), dt)])


def solve_level(
    problem: Problem,
    x0: np.ndarray,
    level: int,
    floors: dict[int, float],
    deadline: Deadline | None = None,
) -> LevelOutcome:
    """Maximize ``level`` from x0 while the lower levels keep their floors.

    Args:
        problem: the problem.
        x0: (d,) the start (feasible for the side constraints, or not: then no guard).
        level: the level maximized.
        floors: the value v_g each lower level g reached; it keeps the merit floor
            ``problem.merit_floor(g, v_g)``.
        deadline: stop the solve once it has passed.

    Returns:
        A :class:`LevelOutcome`.
    """
    x0 = np.asarray(x0, dtype=float)
    cuts = {g: problem.merit_floor(g, v) for g, v in floors.items()}
    start_values = problem.values(x0)
    start_ok = _holds(problem, x0, cuts)
    t0 = float(problem.merit(x0, level)[0].min())
    z, iterations, status = _slsqp(problem, np.append(x0, t0), level, cuts, deadline)
    x = problem.retract(z[:-1]) if np.all(np.isfinite(z)) else x0
    values = problem.values(x)
    worse = values[level] < start_values[level] or not _holds(problem, x, cuts)
    reverted = bool(start_ok and worse)
    if reverted:
        x, values = x0, start_values
    return LevelOutcome(x=x, values=tuple(values), iterations=iterations, status=status,
                        converged=status == 0, timed_out=status == TIMED_OUT,
                        reverted=reverted)


def _slsqp(
    problem: Problem, z0: np.ndarray, level: int, cuts: dict[int, float],
    deadline: Deadline | None,
) -> tuple[np.ndarray, int, int]:
    """(z, iterations, status) of one SLSQP run over z = (x, t); the last iterate on timeout."""
    from scipy.optimize import minimize  # lazy: import fault_tolerance stays light

    objective, constraints = epigraph(problem, level, cuts, z0[:-1])
    last = [z0]
    if deadline is not None and deadline.limited:
        constraints = [{**c, "fun": _checked(c["fun"], deadline),
                        "jac": _checked(c["jac"], deadline)} for c in constraints]

    def callback(zk: np.ndarray) -> None:
        last[0] = np.array(zk, dtype=float)
        if deadline is not None:
            deadline.check()

    bounds = problem.bounds()
    try:
        res = minimize(objective, z0, jac=True, method="SLSQP",
                       bounds=None if bounds is None else [*bounds, (None, None)],
                       constraints=constraints, callback=callback,
                       options={"maxiter": problem.options.max_iter,
                                "ftol": problem.options.ftol})
    except DeadlineReached:
        return last[0], 0, TIMED_OUT
    return np.asarray(res.x, dtype=float), int(res.nit), int(res.status)


def _checked(func: Callable, deadline: Deadline) -> Callable:
    """``func`` that raises :class:`DeadlineReached` once ``deadline`` has passed."""

    def checked(z: np.ndarray) -> np.ndarray:
        deadline.check()
        return func(z)

    return checked


def _holds(problem: Problem, x: np.ndarray, cuts: dict[int, float]) -> bool:
    """True when x keeps every merit floor (to :data:`CONSTRAINT_TOL`) and the side constraints."""
    for g, c in cuts.items():
        if float(problem.merit(x, g)[0].min()) < c - CONSTRAINT_TOL:
            return False
    return bool(problem.feasible(x))
