"""Runs inside the artificial limits that lie between two stations of a traced component.

The engine's runs (:func:`fault_tolerance.manifolds.component.limit_runs`) start from the
stations: an arc of the curve that enters the box A and leaves it again between two
stations (0.25 rad apart by default) is not seen. Near the boundary of W(A) such arcs are
short, so W(A) would lose a thin band along its boundary. :func:`short_runs` looks for
them: on every segment whose chord passes near the box, points along the chord are
corrected onto the curve (the corrector on the section normal to the chord) and tested.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds.continuation import correct
from fault_tolerance.manifolds.result import SelfMotion
from fault_tolerance.manifolds.torus import difference, inside_limits
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import task_targets

#: Points corrected along each candidate segment.
SEGMENT_SAMPLES = 24
#: How near (joint units) a chord's box must come to A for its segment to be searched.
CHORD_MARGIN = 0.1


def _near_box(a: np.ndarray, b: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              periodic: np.ndarray) -> np.ndarray:
    """(S,) True where the box of the chord a -> b (S, n), grown by the margin, meets A."""
    lo = np.minimum(a, b) - CHORD_MARGIN
    hi = np.maximum(a, b) + CHORD_MARGIN
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    with np.errstate(invalid="ignore"):
        centre = np.where(np.isfinite(lower + upper), 0.5 * (lower + upper), 0.0)
        span = np.where(np.isfinite(upper - lower), 0.5 * (upper - lower), np.inf)
    gap = np.abs(mid - centre)
    gap = np.where(periodic, np.abs((mid - centre + np.pi) % (2 * np.pi) - np.pi), gap)
    return np.all(gap <= half + span, axis=1)


def short_runs(mech: Mechanism, sms: tuple[SelfMotion, ...], lower: np.ndarray,
               upper: np.ndarray, todo: np.ndarray) -> np.ndarray:
    """(P,) True for the targets ``todo`` (indices) with a run inside A between stations.

    Only traced components (r = 1) are searched.
    """
    found = np.zeros(len(sms), dtype=bool)
    rows, qa, qb = [], [], []
    for p in todo:
        for comp in sms[p].components:
            if comp.reason == "sampled" or len(comp.points) < 2:
                continue
            per = sms[p].periodic
            a = comp.points[:-1]
            b = a + difference(comp.points[1:], a, per)
            near = np.flatnonzero(_near_box(a, b, lower, upper, per))
            rows += [p] * near.size
            qa.append(a[near])
            qb.append(b[near])
    if not rows:
        return found
    rows_a = np.asarray(rows)
    a, b = np.concatenate(qa), np.concatenate(qb)
    t = (np.arange(SEGMENT_SAMPLES) + 0.5) / SEGMENT_SAMPLES
    qp = (a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]).reshape(-1, a.shape[1])
    chord = np.repeat(b - a, SEGMENT_SAMPLES, axis=0)
    normal = chord / np.maximum(np.linalg.norm(chord, axis=1, keepdims=True), 1e-300)
    owner = np.repeat(rows_a, SEGMENT_SAMPLES)
    targets = task_targets(mech, np.stack([sms[p].target for p in owner]))
    q, _, ok, _, _ = correct(mech, targets, qp, normal)
    inside = ok & inside_limits(q, lower, upper, sms[0].periodic).all(axis=1)
    found[np.unique(owner[inside])] = True
    return found


__all__ = ["CHORD_MARGIN", "SEGMENT_SAMPLES", "short_runs"]
