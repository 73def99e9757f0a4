"""Pairs of critical points between two stations: a joint that turns back twice in one step.

A critical point of joint j is a zero of the tangent's component t_j; the engine locates one
between two stations where t_j changes sign. Where q_j has a shallow maximum and minimum
close together (t_j dips through zero and back), t_j has the same sign at both stations and
the pair is not seen. The cubic Hermite model of q_j along the segment (its values and
slopes t_j at the two stations) predicts such a dip: its derivative, a quadratic in the
chord position, has its extremum inside the segment at a value of the other sign. There the
curve point is corrected onto the manifold and t_j evaluated; where it has the other sign,
the segment is split there, and each half holds one critical point, located as usual.

Measured on 40 pose targets of the paper's 7R arm and of the xArm7 traced with the default
step and with a step of 0.02 (whose stations see every pair): the pairs the default missed
(4 and 1) were each predicted, and nothing else was (tests/manifolds/test_dips.py).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds import events
from fault_tolerance.manifolds.stations import Stations
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets

#: A segment is tested where the Hermite model's t_j dips to this or beyond zero (the model
#: is a cubic; the tested point's own t_j decides).
DIP_MARGIN = 1e-3
#: Segments evaluated at a time (bounded temporaries, in the cache).
CHUNK = 8192


def dip_candidates(st: Stations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(station row, joint j, chord position u in (0, 1)) of every segment to test.

    A segment (rows r, r + 1 of one curve) where t_j has one sign at both ends and the
    derivative of the Hermite cubic of q_j comes within :data:`DIP_MARGIN` of zero (or
    crosses it) at its extremum u inside the segment. Every segment, :data:`CHUNK` rows at a
    time (the stations are on each curve's continuous sheet, and the arc increments are the
    chords' lengths).
    """
    P, T, S = st.points, st.tangents, st.arc
    rows, joints, where = [np.zeros(0, dtype=int)], [np.zeros(0, dtype=int)], [np.zeros(0)]
    seam = np.zeros(max(P.shape[0] - 1, 0), dtype=bool)
    seam[st.offsets[1:-1] - 1] = True  # the pair (end of a curve, start of the next)
    for lo in range(0, P.shape[0] - 1, CHUNK):
        hi = min(lo + CHUNK, P.shape[0] - 1)
        r, j, u = _dips(P[lo:hi + 1], T[lo:hi + 1], S[lo:hi + 1], seam[lo:hi])
        rows.append(r + lo)
        joints.append(j)
        where.append(u)
    return np.concatenate(rows), np.concatenate(joints), np.concatenate(where)


def _dips(P: np.ndarray, T: np.ndarray, S: np.ndarray, seam: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`dip_candidates` of the segments between K stations (P, T (K, n), S (K,))."""
    h = np.diff(S)[:, None]
    t0, t1 = T[:-1], T[1:]
    sign = np.where(t0 < 0, -1.0, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        m = sign * (P[1:] - P[:-1]) / h  # the secant slope, t_j's sign at the first positive
        a0, a1 = sign * t0, sign * t1
        A, B = events.hermite_slope(m, a0, a1)  # the model's slope: a0 + A u + B u^2
        u = -A / (2.0 * B)
        test = (t0 * t1 > 0) & (B > 0) & (u > 0) & (u < 1) & \
            (a0 - A * A / (4.0 * B) <= DIP_MARGIN) & (h > 0) & ~seam[:, None]
    r, j = np.nonzero(test)
    return r, j, u[r, j]


def split_points(mech: Mechanism, targets: TaskTargets, st: Stations, owner: np.ndarray,
                 rows: np.ndarray, joints: np.ndarray, u: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The candidates (:func:`dip_candidates`) whose corrected point has t_j of the other sign.

    ``targets`` has one row per curve, ``owner`` (K,) each station's curve. Returns (the
    indices kept into the candidates, their points (E, n), unit tangents oriented along the
    curve (E, n), arc lengths (E,)).
    """
    P, T = st.points, st.tangents
    a, ta = P[rows], T[rows]
    chord = P[rows + 1] - a
    length = np.linalg.norm(chord, axis=1)
    d = chord / np.where(length > 0, length, 1.0)[:, None]
    s = u * length
    start = events.predicted(a, d, s, a, ta, np.zeros(rows.size))
    q, t, ok, g = events.at_rows(mech, targets.take(owner[rows]), a, d, ta,
                                 events.tangent_component(joints), s, start)
    keep = np.flatnonzero(ok & (np.sign(g) != np.sign(ta[np.arange(rows.size), joints])))
    arc = st.arc[rows[keep]] + np.linalg.norm(q[keep] - a[keep], axis=1)
    return keep, q[keep], t[keep], arc


__all__ = ["DIP_MARGIN", "dip_candidates", "split_points"]
