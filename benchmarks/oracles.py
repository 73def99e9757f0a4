"""Oracles shared by the benchmarks and the tests.

- :func:`naive_rho`: the column-deletion baseline (eq. 2 of the paper, no shortcuts).
- The planar 3R arm with links (1, 0.8, 0.5) on the planar-position task (m = 2, r = 1):
  the self-motion manifold of a target x is parametrized in closed form by phi, the
  absolute angle of the last link (the wrist w = x - l3 u(phi) must lie in the 2R annulus
  [|l1 - l2|, l1 + l2]); its components are the arcs of feasible phi (two when every phi is
  feasible), and the critical points have closed forms: rho_1 = 0 where the elbow, wrist
  and tip are collinear (q3 = 0 or pi), rho_2 = 0 where the base, wrist and tip are,
  rho_3 = 0 where the base, elbow and tip are (tests/manifolds/test_manifolds.py, bench_smm.py).
"""

from __future__ import annotations

import itertools

import numpy as np


def naive_rho(J: np.ndarray, f: int) -> np.ndarray:
    """Eq. (2) for every f-subset (lexicographic): delete columns, det(Jr Jr^T) / det(J J^T)."""
    m, n = J.shape
    det_full = np.linalg.det(J @ J.T)
    out = []
    for failed in itertools.combinations(range(n), f):
        Jr = np.delete(J, failed, axis=1)
        if Jr.shape[1] < m:
            out.append(0.0)
            continue
        out.append(np.sqrt(max(np.linalg.det(Jr @ Jr.T), 0.0) / det_full))
    return np.array(out)


#: Link lengths of the oracle planar 3R (tests/data/planar3r.csv).
L3 = (1.0, 0.8, 0.5)
TWO_PI = 2 * np.pi


def wrap_pi(a):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % TWO_PI - np.pi


def planar3r_critical_values(x):
    """Closed-form critical values of each joint of the (1, 0.8, 0.5) planar 3R at x."""
    l1, l2, l3 = L3
    d, th = np.hypot(*x), np.arctan2(x[1], x[0])
    out = {0: [], 1: [], 2: []}
    for b in (l2 + l3, l2 - l3):  # q3 = 0 or pi: links 2 and 3 in line, joint 1 critical
        c = (d * d - l1 * l1 - b * b) / (2 * l1 * b)
        if abs(c) <= 1:
            for q2 in (np.arccos(c), -np.arccos(c)):
                out[0].append(th - np.arctan2(b * np.sin(q2), l1 + b * np.cos(q2)))
    for s in (1.0, -1.0):  # the wrist on the line through the base and x: joint 2
        r = abs(d - s * l3)
        c = (r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if abs(c) <= 1:
            out[1] += [np.arccos(c), -np.arccos(c)]
    for s in (1.0, -1.0):  # the elbow on the line through the base and x: joint 3
        r = abs(d - s * l1)
        c = (r * r - l2 * l2 - l3 * l3) / (2 * l2 * l3)
        if abs(c) <= 1:
            out[2] += [np.arccos(c), -np.arccos(c)]
    return {j: np.sort(wrap_pi(v)) for j, v in out.items()}


def planar3r_components(x, samples=200_000):
    """Number of components: the arcs of feasible phi, or 2 when every phi is feasible."""
    l1, l2, l3 = L3
    ph = np.linspace(-np.pi, np.pi, samples, endpoint=False)
    r = np.hypot(x[0] - l3 * np.cos(ph), x[1] - l3 * np.sin(ph))
    ok = (r > abs(l1 - l2)) & (r < l1 + l2)
    return 2 if ok.all() else int(np.sum(ok & ~np.roll(ok, 1)))


def _two_link(v, a, b, q_elbow):
    """(base angle, elbow angle) of a 2R arm (links a, b) reaching v (K, 2), on q_elbow's side."""
    c = np.clip((v[:, 0] ** 2 + v[:, 1] ** 2 - a * a - b * b) / (2 * a * b), -1, 1)
    elbow = np.sign(wrap_pi(q_elbow)) * np.arccos(c)
    return np.arctan2(v[:, 1], v[:, 0]) - np.arctan2(b * np.sin(elbow), a + b * np.cos(elbow)), \
        elbow


def planar3r_point_error(x, q):
    """Distance of configurations q (K, 3) from the closed-form manifold of x (the largest).

    Each configuration is compared with the exact one of two parametrizations: by phi, the
    absolute angle of the last link (the 2R wrist problem; ill-conditioned where q2 is 0 or
    pi, the 2R arm stretched or folded), and by q1 (the 2R problem of links 2 and 3;
    ill-conditioned where q3 is 0 or pi). Per configuration the smaller error counts: at
    least one parametrization is well conditioned away from the singular configurations of
    the 3R arm (q2 and q3 both 0 or pi).
    """
    l1, l2, l3 = L3
    q = np.atleast_2d(np.asarray(q, dtype=float))
    x = np.asarray(x, dtype=float)
    phi = q.sum(axis=1)
    wrist = x - l3 * np.column_stack([np.cos(phi), np.sin(phi)])
    q1, q2 = _two_link(wrist, l1, l2, q[:, 1])
    by_phi = np.column_stack([q1, q2, phi - q1 - q2])
    elbow = l1 * np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])
    a2, q3 = _two_link(x - elbow, l2, l3, q[:, 2])
    by_q1 = np.column_stack([q[:, 0], a2 - q[:, 0], q3])
    err = np.minimum(np.abs(wrap_pi(by_phi - q)).max(axis=1),
                     np.abs(wrap_pi(by_q1 - q)).max(axis=1))
    return float(err.max(initial=0.0))


def planar3r_component_count(X):
    """Closed-form number of components (B,) for targets X (B, 2); 0 where unreachable.

    With d = |x| and c = cos(phi - atan2(x)), the wrist distance is
    r^2 = d^2 + l3^2 - 2 d l3 c, so the feasible phi are the c in (c_lo, c_hi): every c
    (both ends outside [-1, 1]: two components, the elbow up and down), an interval that
    touches c = 1 or c = -1 (one arc), or one inside (two arcs).
    """
    l1, l2, l3 = L3
    X = np.atleast_2d(np.asarray(X, dtype=float))
    d = np.hypot(X[:, 0], X[:, 1])
    a, b = abs(l1 - l2), l1 + l2
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = (d * d + l3 * l3 - b * b) / (2 * d * l3)
        hi = (d * d + l3 * l3 - a * a) / (2 * d * l3)
    lo = np.where(d == 0, np.where(l3 > b, np.inf, -np.inf), lo)
    hi = np.where(d == 0, np.where(l3 < a, -np.inf, np.inf), hi)
    empty = (lo >= 1) | (hi <= -1) | (lo >= hi)
    one = (lo < -1) != (hi > 1)
    return np.where(empty, 0, np.where(one, 1, 2))
