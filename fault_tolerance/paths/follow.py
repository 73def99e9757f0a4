"""Following a task path from station to station: a predictor-corrector in the path parameter.

Each row b of a batch is a configuration q_b at station k_b with its moving joints
``cols[b]`` (the others held at their values): all n joints for tracking with the
pseudoinverse (``solve="min-norm"``: the minimum-norm Newton step, dq = J^+ (-e)), or the
n - 1 joints left after joint i locks (``solve="square"``: the reduced Jacobian, J without
column i, is square for r = 1, and its Newton step is unique). :func:`advance` moves every
row from u = 0 (station k) to u = 1 (station k + 1) along the path (:meth:`TaskPath.at`)
in sub-steps h: Newton from the last accepted point at the target of u + h, accepted when
it converges to :data:`TOL` in at most :data:`ITERATIONS` iterations, contracts (the
second correction at most half the first), moves no joint by more than
:data:`MAX_JOINT_STEP`, keeps the sign of det(reduced J) (square systems: a change of sign
means the branch passed through a singular configuration), stays inside the joint limits
and (with a margin) keeps sigma_min(reduced J) >= margin. A refused step is halved; the
next one after a success doubles. A row whose step falls below :data:`MIN_STEP` fails,
and the reason is the test that refused it:

- ``"boundary"``: the corrector finds no nearby solution: the path leaves the workspace of
  the moving joints here (their Jacobian becomes singular at the boundary);
- ``"singular"``: it passes through a singular configuration (det changes sign);
- ``"limit"``: a joint reaches its limit (``joint`` says which);
- ``"margin"``: sigma_min of the reduced Jacobian falls below the margin.

So the failure is located to MIN_STEP of a segment (a fraction of the station spacing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.manifolds.torus import inside_limits
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals
from fault_tolerance.sampling.box import angle_difference

#: Residual norm (metres and radians) of every accepted point.
TOL = 1e-12
#: Newton iterations per sub-step.
ITERATIONS = 8
#: Largest change of any joint in one sub-step (rad, m).
MAX_JOINT_STEP = 0.25
#: Smallest sub-step (a fraction of the station spacing) before a row fails.
MIN_STEP = 1e-5
#: Failure reasons, by code (0: none).
REASONS = ("", "boundary", "singular", "limit", "margin")
OK, BOUNDARY, SINGULAR, LIMIT, MARGIN = range(5)


@dataclass(frozen=True, eq=False)
class Limits:
    """Joint limits a follower respects.

    Attributes:
        lower: (n,) lower limits (-inf: none).
        upper: (n,) upper limits (inf: none).
        periodic: (n,) the joints on the circle.
    """

    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray

    def inside(self, q: np.ndarray) -> np.ndarray:
        """(B, n) True where a joint is inside its limits."""
        return inside_limits(q, self.lower, self.upper, self.periodic)


@dataclass(frozen=True, eq=False)
class Step:
    """The outcome of :func:`advance` for B rows.

    Attributes:
        q: (B, n) the configurations at station k + 1 (the last accepted point where failed).
        reason: (B,) 0 where the row reached station k + 1, else a code of :data:`REASONS`.
        u: (B,) how far along the segment the row got (1 where it arrived).
        joint: (B,) the joint at its limit (``"limit"``), else -1.
        sigma_min: (B,) sigma_min of the moving joints' Jacobian at the end point.
    """

    q: np.ndarray
    reason: np.ndarray
    u: np.ndarray
    joint: np.ndarray
    sigma_min: np.ndarray


def take_columns(J: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """(B, m, d) the columns ``cols`` (B, d) of each (B, m, n) Jacobian."""
    return np.take_along_axis(J, cols[:, None, :], axis=2)


def _solve(A: np.ndarray, rhs: np.ndarray, square: bool) -> np.ndarray:
    """Newton steps of (B, m, d) systems: the solution (square) or the minimum-norm one."""
    M = A if square else np.einsum("bij,bkj->bik", A, A)
    try:
        y = np.linalg.solve(M, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        y = np.stack([np.linalg.lstsq(a, v, rcond=None)[0] for a, v in zip(M, rhs)])
    return y if square else np.einsum("bji,bj->bi", A, y)


def newton(
    mech: Mechanism, q: np.ndarray, targets: TaskTargets, cols: np.ndarray, square: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton on the moving joints ``cols`` (B, d) from q (B, n) to ``targets`` (B rows).

    A row stops when it converges (residual <= :data:`TOL`), when a correction is not at
    most half the one before (no contraction), or when its first correction exceeds
    :data:`MAX_JOINT_STEP` (too far from a solution): those have not converged.

    Returns:
        (q, converged (B,), A (B, m, d): the moving joints' Jacobian at the returned q).
    """
    q = np.array(q, dtype=float, copy=True)
    B = q.shape[0]
    previous = np.full(B, np.inf)
    conv = np.zeros(B, dtype=bool)
    A = np.zeros((B, mech.m, cols.shape[1]))
    active = np.arange(B)
    for it in range(ITERATIONS + 1):
        e, J = task_residuals(mech, q[active], targets.take(active))
        Aa = take_columns(J, cols[active])
        A[active] = Aa
        done = np.linalg.norm(e, axis=1) <= TOL
        conv[active[done]] = True
        active, e, Aa = active[~done], e[~done], Aa[~done]
        if not active.size or it == ITERATIONS:
            break
        dq = _solve(Aa, -e, square)
        size = np.linalg.norm(dq, axis=1)
        limit = MAX_JOINT_STEP if it == 0 else 0.5 * previous[active]
        go = size <= np.maximum(limit, 1e-13)
        active, dq = active[go], dq[go]
        previous[active] = size[go]
        q[active[:, None], cols[active]] += dq
    return q, conv, A


def _measures(A: np.ndarray, square: bool, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(sign of det A for square systems (1 otherwise), sigma_min of A (NaN if not needed))."""
    sign = np.sign(np.linalg.det(A)) if square else np.ones(A.shape[0])
    smin = (np.linalg.svd(A, compute_uv=False)[:, -1] if margin > 0 or not square
            else np.full(A.shape[0], np.nan))
    return sign, smin


def _outside_joint(q: np.ndarray, limits: Limits) -> np.ndarray:
    """(B,) the first joint outside its limits (-1: none)."""
    out = ~limits.inside(q)
    return np.where(out.any(axis=1), np.argmax(out, axis=1), -1)


def advance(
    mech: Mechanism, path: TaskPath, q: np.ndarray, k: np.ndarray, cols: np.ndarray,
    limits: Limits, *, square: bool = True, margin: float = 0.0,
) -> Step:
    """Move each row from station k[b] (where q[b] reaches the path) to station k[b] + 1.

    Args:
        mech: the mechanism.
        path: the task path.
        q: (B, n) configurations on the path at their stations.
        k: (B,) the stations (k < K).
        cols: (B, d) the moving joints of each row (d = m for ``square``).
        limits: the joint limits every accepted point respects.
        square: solve the square system (reduced arm) or take minimum-norm steps.
        margin: the floor on sigma_min of the moving joints' Jacobian (0: none).

    Returns:
        A :class:`Step`.
    """
    q = np.array(q, dtype=float, copy=True)
    k = np.asarray(k, dtype=int)
    B = q.shape[0]
    u, h = np.zeros(B), np.ones(B)
    retry = np.zeros(B, dtype=bool)
    reason, joint = np.zeros(B, dtype=int), np.full(B, -1)
    _, _, A0 = newton(mech, q, path.at(k, u), cols, square)
    sign, smin = _measures(A0, square, margin)
    active = np.arange(B)
    while active.size:
        # a row whose last step was refused probes every halving of it down to MIN_STEP
        # at once (the largest accepted one is the step sequential halving would take)
        probes = np.where(retry[active],
                          np.floor(np.log2(h[active] / MIN_STEP)).astype(int) + 1, 1)
        row = np.repeat(active, probes)
        j = np.arange(row.size) - np.repeat(np.cumsum(probes) - probes, probes)
        hh = h[row] * 0.5 ** j
        un = np.minimum(u[row] + hh, 1.0)
        qn, code, out_j, sm = _attempt(mech, path, q[row], k[row], un, cols[row], sign[row],
                                       limits, square, margin)
        ok = code == OK
        first = np.full(B, row.size)
        np.minimum.at(first, row[ok], np.flatnonzero(ok))
        won = active[first[active] < row.size]
        pick = first[won]
        q[won], u[won], smin[won] = qn[pick], un[pick], sm[pick]
        h[won], retry[won] = np.minimum(2.0 * hh[pick], 1.0), False
        lost = active[first[active] == row.size]
        last = np.cumsum(probes)[np.searchsorted(active, lost)] - 1  # its smallest probe
        dead = lost[retry[lost]]
        reason[dead], joint[dead] = code[last[retry[lost]]], out_j[last[retry[lost]]]
        fresh = lost[~retry[lost]]
        h[fresh] *= 0.5
        retry[fresh] = True
        active = active[(u[active] < 1.0) & (reason[active] == OK)]
    joint[reason != LIMIT] = -1
    return Step(q=q, reason=reason, u=u, joint=joint, sigma_min=smin)


def _attempt(
    mech: Mechanism, path: TaskPath, q: np.ndarray, k: np.ndarray, u: np.ndarray,
    cols: np.ndarray, sign: np.ndarray, limits: Limits, square: bool, margin: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One sub-step of each row to position u of its segment.

    Returns:
        (q, refusal code (0: accepted), the joint outside its limits (-1: none), sigma_min
        of the moving joints' Jacobian).
    """
    qn, conv, A = newton(mech, q, path.at(k, u), cols, square)
    sg, sm = _measures(A, square, margin)
    moved = np.abs(angle_difference(qn, q, limits.periodic)).max(axis=1)
    good = conv & (moved <= MAX_JOINT_STEP)
    flip = good & (sg != sign)
    out_j = np.where(good & ~flip, _outside_joint(qn, limits), -1)
    low = good & ~flip & (out_j < 0) & (margin > 0) & (sm < margin)
    code = np.select([~good, flip, out_j >= 0, low], [BOUNDARY, SINGULAR, LIMIT, MARGIN], OK)
    return qn, code, out_j, sm


def locked_columns(n: int, locked: np.ndarray) -> np.ndarray:
    """(B, n - 1) the joints that keep moving when joint ``locked[b]`` locks."""
    locked = np.asarray(locked, dtype=int)
    idx = np.arange(n - 1)[None, :]
    return idx + (idx >= locked[:, None])


def all_columns(n: int, rows: int) -> np.ndarray:
    """(rows, n) every joint moves."""
    return np.tile(np.arange(n), (rows, 1))


__all__ = ["REASONS", "Limits", "Step", "advance", "all_columns", "locked_columns", "newton",
           "take_columns"]
