"""Sets of angles on the circle, vectorized: arcs, cosine bands and measured partitions.

An *arc* is (start, width): the angles start + [0, width] modulo 2 pi, 0 <= width <= 2 pi.
A *cosine band* is {c : lo <= cos(c - shift) <= hi}: the set of lock values of a planar
joint that leave a point reachable (:mod:`fault_tolerance.workspaces.planar3r`). A set whose
boundary is known to lie among given *breakpoints* is measured exactly by
:func:`partition`: the breakpoints cut the circle into sub-arcs, the set's indicator is
evaluated at each sub-arc's midpoint, and the widths of the sub-arcs inside are summed.
Every function broadcasts over leading axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % TWO_PI - np.pi


def on_arc(theta: np.ndarray | float, start: np.ndarray | float, width: np.ndarray | float,
           tol: float = 0.0) -> np.ndarray:
    """True where angle ``theta`` lies on the arc (start, width) (closed, within ``tol``)."""
    u = (np.asarray(theta, dtype=float) - start) % TWO_PI
    return (u <= width + tol) | (u >= TWO_PI - tol)


def arcs_meet(s1: np.ndarray, w1: np.ndarray, s2: np.ndarray, w2: np.ndarray) -> np.ndarray:
    """True where the arcs (s1, w1) and (s2, w2) share an angle."""
    return on_arc(s2, s1, w1) | on_arc(s1, s2, w2)


def cos_extremes(start: np.ndarray, width: np.ndarray,
                 shift: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of cos(c - shift) over c on the arc (start, width)."""
    u0 = np.asarray(start, dtype=float) - shift
    ends = np.stack(np.broadcast_arrays(np.cos(u0), np.cos(u0 + width)))
    cmax = np.where(on_arc(0.0, u0, width), 1.0, ends.max(axis=0))
    cmin = np.where(on_arc(np.pi, u0, width), -1.0, ends.min(axis=0))
    return cmin, cmax


def arc_in_band(start: np.ndarray, width: np.ndarray, shift: np.ndarray | float,
                lo: np.ndarray, hi: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """True where the whole arc (start, width) lies in the band lo <= cos(c - shift) <= hi."""
    cmin, cmax = cos_extremes(start, width, shift)
    return (cmin >= lo - tol) & (cmax <= hi + tol)


def in_band(c: np.ndarray | float, shift: np.ndarray | float, lo: np.ndarray,
            hi: np.ndarray) -> np.ndarray:
    """True where lo <= cos(c - shift) <= hi."""
    v = np.cos(np.asarray(c, dtype=float) - shift)
    return (v >= lo) & (v <= hi)


def band_breaks(shift: np.ndarray | float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., 4) the angles where cos(c - shift) equals lo or hi (NaN where it never does)."""
    out = []
    for v in (lo, hi):
        v = np.asarray(v, dtype=float)
        with np.errstate(invalid="ignore"):
            a = np.where(np.abs(v) <= 1.0, np.arccos(np.clip(v, -1.0, 1.0)), np.nan)
        out += [shift + a, shift - a]
    return np.stack(np.broadcast_arrays(*out), axis=-1)


@dataclass(frozen=True, eq=False)
class Partition:
    """The circle cut at breakpoints into sub-arcs, one row per problem.

    Attributes:
        start: (R, K) sub-arc starts in [-pi, pi), sorted (padding: width 0).
        width: (R, K) sub-arc widths (0 for padding).
        mid: (R, K) sub-arc midpoints.
    """

    start: np.ndarray
    width: np.ndarray
    mid: np.ndarray

    def measure(self, inside: np.ndarray) -> np.ndarray:
        """(R,) the total width of the sub-arcs whose midpoint is ``inside`` (R, K)."""
        return np.sum(np.where(inside, self.width, 0.0), axis=-1)

    def edges(self, inside: np.ndarray) -> tuple[np.ndarray, ...]:
        """Where the set changes: (row, angle, k, previous k) of each sub-arc starting a change.

        Sub-arc k of a row starts a change when its membership differs from the previous
        sub-arc of positive width (cyclically), which is ``previous k``.
        """
        real = self.width > 0
        out: list[list[np.ndarray]] = [[], [], [], []]
        for r in range(self.start.shape[0]):
            idx = np.flatnonzero(real[r])
            if idx.size < 2:
                continue
            v = inside[r, idx]
            change = np.flatnonzero(v != np.roll(v, 1))
            out[0].append(np.full(change.size, r))
            out[1].append(self.start[r, idx[change]])
            out[2].append(idx[change])
            out[3].append(idx[change - 1])
        if not out[0]:
            return (np.zeros(0, dtype=int), np.zeros(0), np.zeros(0, dtype=int),
                    np.zeros(0, dtype=int))
        return tuple(np.concatenate(x) for x in out)


def partition(breaks: np.ndarray) -> Partition:
    """Cut the circle of each row of ``breaks`` (R, K), NaN for none, into sorted sub-arcs.

    A break at -pi is always added, so a row without breakpoints is one sub-arc of 2 pi.
    """
    b = np.asarray(breaks, dtype=float)
    b = np.where(np.isfinite(b), wrap(b), np.inf)
    b = np.sort(np.concatenate([np.full(b.shape[:-1] + (1,), -np.pi), b], axis=-1), axis=-1)
    count = np.sum(np.isfinite(b), axis=-1)
    b = b[..., : max(int(count.max(initial=1)), 1)]  # drop the columns no row uses
    nxt = np.concatenate([b[..., 1:], np.full(b.shape[:-1] + (1,), np.inf)], axis=-1)
    last = np.arange(b.shape[-1]) == (count[..., None] - 1)
    nxt = np.where(last, b[..., :1] + TWO_PI, nxt)
    with np.errstate(invalid="ignore"):
        width = np.where(np.isfinite(b) & np.isfinite(nxt), nxt - b, 0.0)
    start = np.where(np.isfinite(b), b, 0.0)
    return Partition(start=start, width=width, mid=start + 0.5 * width)


__all__ = [
    "TWO_PI",
    "Partition",
    "arc_in_band",
    "arcs_meet",
    "band_breaks",
    "cos_extremes",
    "in_band",
    "on_arc",
    "partition",
    "wrap",
]
