"""The range of each joint over a traced curve, or over an arc of it (a run).

The extremes of joint i along a one-dimensional component are at its critical points
(:mod:`fault_tolerance.manifolds.component`), so the range of the stations' values completed
by the critical values is exact to rounding. A revolute joint's range is an interval on
the circle, or the whole circle where the joint turns fully around.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.result import CriticalPoint, JointRange
from fault_tolerance.manifolds.torus import TWO_PI


def _range(joint: int, values: np.ndarray, periodic: bool, winds: bool) -> JointRange:
    """The range of one joint from its continuous values along a curve (extremes included).

    ``winds``: the joint turns fully around along the curve (a closed curve whose end is
    2 pi k, k != 0, from its start in that joint).
    """
    return _span(joint, float(values.min()), float(values.max()), periodic, winds)


def _span(joint: int, lo: float, hi: float, periodic: bool, winds: bool,
          certified: bool = True) -> JointRange:
    """:func:`_range` from the extremes lo <= hi of the joint's continuous values.

    ``certified`` False: the values are those of a curve whose tracing stopped (open), so
    its ends may lie short of the component's extremes; a full circle is certified anyway.
    """
    if periodic and (winds or hi - lo >= TWO_PI - 1e-12):
        return JointRange(joint, -np.pi, np.pi, True)
    if periodic:
        start = (lo + np.pi) % TWO_PI - np.pi
        return JointRange(joint, start, start + (hi - lo), certified=certified)
    return JointRange(joint, lo, hi, certified=certified)


def joint_ranges(curve: Curve, critical: tuple[CriticalPoint, ...], periodic: np.ndarray,
                 extra: np.ndarray | None = None) -> tuple[JointRange, ...]:
    """The range of each joint over the whole curve, the extremes of every joint at once.

    The station values are completed by the critical values (the true extremes) and by
    ``extra`` (B, n) points. The ranges of an open curve (its tracing stopped: singular
    point, length or step cap) are not certified: the untraced part may reach further.
    """
    P = curve.points
    V = P if extra is None else np.concatenate([P, extra])
    lo, hi = V.min(axis=0).tolist(), V.max(axis=0).tolist()
    for c in critical:  # a Python loop: ufunc.at costs more on a few dozen values
        lo[c.joint] = min(lo[c.joint], c.value)
        hi[c.joint] = max(hi[c.joint], c.value)
    winds = (curve.closed & (np.abs(P[-1] - P[0]) > np.pi)).tolist()
    closed = bool(curve.closed)
    return tuple(_span(j, a, b, p, w, closed) for j, (a, b, p, w) in
                 enumerate(zip(lo, hi, periodic.tolist(), winds)))


def run_ranges(curve: Curve, critical: tuple[CriticalPoint, ...], periodic: np.ndarray,
                a: float, b: float, qa: np.ndarray, qb: np.ndarray) -> tuple[JointRange, ...]:
    """The joint ranges over the arc [a, b] of a curve, from stations, critical points, ends.

    b > length: the run passes through the start of a closed curve; the part past the
    start is moved by the curve's winding (points[-1] - points[0], a multiple of 2 pi per
    revolute joint) so that the run is continuous on one sheet; so is its end ``qb``, which
    lies in that part (located from its stations, on the sheet of points[0]). (It was moved
    only when nearer points[0] than points[-1], which a run ending far along the curve is
    not: a joint that winds then had the range of the run's complement.)
    """
    P, arc, total = curve.points, curve.arc, curve.length
    shift = P[-1] - P[0]
    parts = [P[(arc >= a) & (arc <= min(b, total))], qa[None]]
    crit = [(c.joint, c.value) for c in critical if a <= c.arc <= b]
    end = qb
    if b > total:
        parts.append(P[arc <= b - total] + shift)
        crit += [(c.joint, c.value + shift[c.joint]) for c in critical if c.arc <= b - total]
        end = qb + shift  # located past the start, on the sheet of points[0]
    parts.append(end[None])
    pts = np.concatenate(parts)
    out = []
    for j in range(P.shape[1]):
        v = np.concatenate([pts[:, j], [val for jj, val in crit if jj == j]])
        out.append(_range(j, v, bool(periodic[j]), False))
    return tuple(out)


__all__ = ["joint_ranges", "run_ranges"]
