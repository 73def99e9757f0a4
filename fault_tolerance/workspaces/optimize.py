"""Artificial limits (and link lengths) that maximize the planar 3R's FTW, multi-start.

The variables are link-angle arcs: the centre and width of each A_i. The FTW area does not
change when A_1 turns (the whole FTW turns with it), so A_1's centre is fixed at 0 for
the area; for a task set (the probability of task completion) it is free. A design adds
the link lengths at a fixed total reach (two free lengths), and a standby joint has width
0 (its centre is its value). Mirroring every link angle (phi -> -phi) mirrors the FTW,
so an optimum and its mirror image count as one.

Stages: a scrambled Sobol screen at a coarse radial step, the best mutually distant points
as starts, a pattern search (:mod:`fault_tolerance.workspaces.search`) from each at a middle step,
then the distinct local optima polished at the fine step and reported with their areas'
error estimates.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_exclude
from fault_tolerance.errors import InputError
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.sampling.seeds import stream
from fault_tolerance.sampling.sobol import sobol
from fault_tolerance.workspaces.circle import TWO_PI
from fault_tolerance.workspaces.planar3r import Arcs, Planar3R
from fault_tolerance.workspaces.polar import ftw_area
from fault_tolerance.workspaces.result import LimitOptimum, Optimization
from fault_tolerance.workspaces.search import pattern_search
from fault_tolerance.workspaces.tasks import completion_closed

#: Screening points, and the radial steps (fractions of the reach) of the three stages.
SCREEN = 512
SCREEN_STEP, SEARCH_STEP, POLISH_STEP = 1.0 / 60.0, 1.0 / 150.0, 1.0 / 600.0
#: Two optima closer than this (parameter units) are one.
DISTINCT = 0.05
#: Shortest link of a design, as a fraction of the reach.
MIN_LINK = 0.02


@dataclass(frozen=True)
class Layout:
    """Which parameters are free: A_1's centre, the lengths, a standby joint.

    The vector is [c1?] + [w1, c2, w2, c3, w3] without the standby joint's width, then
    [l1, l2] for a design (l3 = reach - l1 - l2).
    """

    turn: bool
    design: bool
    standby: int | None
    reach: float

    @property
    def size(self) -> int:
        """Number of free parameters."""
        return int(self.turn) + 6 - 1 - int(self.standby is not None) + 2 * int(self.design)

    def unpack(self, x: np.ndarray, arm: Planar3R) -> tuple[Planar3R, Arcs]:
        """The arm (lengths) and the link-angle arcs of a parameter vector."""
        values = np.asarray(x, dtype=float).tolist()
        centre = np.zeros(3)
        width = np.zeros(3)
        if self.turn:
            centre[0] = values.pop(0)
        for j in range(3):
            if j > 0:
                centre[j] = values.pop(0)
            if j != self.standby:
                width[j] = min(max(values.pop(0), 0.0), TWO_PI)
        if self.design:
            l1, l2 = values
            lo = MIN_LINK * self.reach
            l1, l2 = max(l1, lo), max(l2, lo)
            l3 = max(self.reach - l1 - l2, lo)
            arm = Planar3R((l1, l2, l3), arm.offsets)
        return arm, Arcs(start=centre - 0.5 * width, width=width)

    def canonical(self, x: np.ndarray) -> np.ndarray:
        """The vector with centres wrapped; of it and its mirror image, the one with c2 >= 0."""
        x = np.array(x, dtype=float)
        cidx = self.centre_indices()
        x[cidx] = (x[cidx] + np.pi) % TWO_PI - np.pi
        if self.turn:
            return x
        m = x.copy()
        m[cidx] = -m[cidx]
        return m if (m[cidx[0]], m[cidx[-1]]) > (x[cidx[0]], x[cidx[-1]]) else x

    def centre_indices(self) -> list[int]:
        """Positions of the centres in the vector."""
        out, k = [], 0
        for j in range(3):
            if j > 0 or self.turn:
                out.append(k)
                k += 1
            if j != self.standby:
                k += 1
        return out

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """The screening box of the parameters."""
        lo, hi = np.zeros(self.size), np.zeros(self.size)
        cidx = set(self.centre_indices())
        for k in range(self.size):
            lo[k], hi[k] = (-np.pi, np.pi) if k in cidx else (0.0, TWO_PI)
        if self.design:
            lo[-2:], hi[-2:] = MIN_LINK * self.reach, 0.6 * self.reach
        return lo, hi


Objective = Callable[[Planar3R, Arcs, float], float]


def _starts(f: Callable[[np.ndarray], float], layout: Layout, count: int,
            seed: int) -> np.ndarray:
    """The ``count`` best screened points that are mutually at least 0.5 apart."""
    lo, hi = layout.box()
    X = lo + (hi - lo) * sobol(layout.size, SCREEN, stream(seed, "ftw.starts"))
    v = np.array([f(x) for x in X])
    chosen: list[np.ndarray] = []
    for i in np.argsort(v):
        if np.isfinite(v[i]) and all(np.linalg.norm(X[i] - c) >= 0.5 for c in chosen):
            chosen.append(X[i])
        if len(chosen) == count:
            break
    return np.array(chosen)


def _distinct(found: list[tuple[np.ndarray, float, int]], layout: Layout, same_value: float
              ) -> list[tuple[np.ndarray, float, int]]:
    """Merge (x, value, count) triples that are one optimum.

    One optimum: canonical forms within DISTINCT, or values within ``same_value`` of each
    other (a plateau: the same optimum value over a set of limits). Returns (best x,
    value, total count) per group, best (lowest) value first.
    """
    groups: list[list] = []
    for x, v, k in sorted(found, key=lambda t: t[1]):
        c = layout.canonical(x)
        for g in groups:
            if np.linalg.norm(c - g[0]) < DISTINCT or abs(v - g[1]) <= same_value:
                g[2] += k
                break
        else:
            groups.append([c, v, k])
    return [(g[0], g[1], g[2]) for g in groups]


def maximize(
    arm: Planar3R, objective: Objective, layout: Layout, starts: int = 12, seed: int = 0,
    error: Callable[[Planar3R, Arcs, float], float] | None = None, name: str = "area",
) -> tuple[Optimization, list[tuple[Planar3R, Arcs]]]:
    """Every distinct local maximum of ``objective(arm, arcs, step)`` over the layout.

    Returns:
        (the optimization, the (arm, arcs) of each optimum, best first).
    """
    if starts < 1:
        raise InputError(f"starts must be >= 1, got {starts}", parameter="starts")
    t0 = time.perf_counter()
    count = [0]

    def f_at(step: float) -> Callable[[np.ndarray], float]:
        def f(x: np.ndarray) -> float:
            count[0] += 1
            a, arcs = layout.unpack(x, arm)
            return -objective(a, arcs, step * layout.reach)
        return f

    x0 = _starts(f_at(SCREEN_STEP), layout, starts, seed)
    found = [(*pattern_search(f_at(SEARCH_STEP), x, 0.2, 3e-3, 800)[:2], 1) for x in x0]
    polished = []
    for x, _, hits in _distinct(found, layout, 0.0):
        x, v, _ = pattern_search(f_at(POLISH_STEP), x, 4e-3, 5e-5, 300)
        polished.append((x, v, hits))
    merged = _distinct(polished, layout, 1e-4 * max(abs(v) for _, v, _ in polished))
    best = pattern_search(f_at(POLISH_STEP), merged[0][0], 1e-3, 1e-5, 600)
    merged[0] = (best[0], best[1], merged[0][2])  # the best optimum, converged further
    optima, shapes = [], []
    for x, v, hits in merged:
        a, arcs = layout.unpack(x, arm)
        err = error(a, arcs, POLISH_STEP * layout.reach) if error is not None else 0.0
        optima.append(LimitOptimum(limits=_joint_limits(a, arcs), value=-v, error=err,
                                   starts=hits, lengths=a.lengths if layout.design else None))
        shapes.append((a, arcs))
    order = np.argsort([-o.value for o in optima])
    opt = Optimization(objective=name, optima=tuple(optima[i] for i in order),
                       starts=len(x0), evaluations=count[0],
                       seconds=time.perf_counter() - t0,
                       reach=layout.reach if layout.design else None, standby=layout.standby)
    return opt, [shapes[i] for i in order]


def _joint_limits(arm: Planar3R, arcs: Arcs) -> np.ndarray:
    """(3, 2) joint limits of link-angle arcs (lower wrapped to [-pi, pi))."""
    lower = (arcs.start - np.asarray(arm.offsets) + np.pi) % TWO_PI - np.pi
    return np.column_stack([lower, lower + arcs.width])


def area_error(arm: Planar3R, arcs: Arcs, h: float) -> float:
    """|A(h) - A(2h)|: the error estimate of an FTW area at radial step h."""
    return abs(ftw_area(arm, arcs, h) - ftw_area(arm, arcs, 2 * h))


def optimize_area(arm: Planar3R, design: bool, standby: int | None, starts: int,
                  seed: int) -> tuple[Optimization, Planar3R, np.ndarray]:
    """The limits (and lengths) of the largest FTW: (optimization, arm, (3, 2) limits)."""
    layout = Layout(turn=False, design=design, standby=standby, reach=arm.reach)
    opt, shapes = maximize(arm, lambda a, arcs, h: ftw_area(a, arcs, h), layout, starts, seed,
                           area_error, "area")
    return opt, shapes[0][0], opt.optima[0].limits


def optimize_completion(arm: Planar3R, points: np.ndarray, p: np.ndarray, max_failures: int,
                        starts: int, seed: int) -> tuple[Optimization, np.ndarray]:
    """The limits that maximize P(completion) of the task points: (optimization, limits)."""
    def objective(a: Planar3R, arcs: Arcs, _h: float) -> float:
        value, _, _, pre = completion_closed(a, arcs, points, p, max_failures)
        return value if pre.all() else -0.01 * float(np.sum(~pre))

    layout = Layout(turn=True, design=False, standby=None, reach=arm.reach)
    opt, _ = maximize(arm, objective, layout, starts, seed, None, "probability")
    return opt, opt.optima[0].limits


def standby_joint(mech: Mechanism, standby: Any) -> int | None:
    """The index of a standby joint given by name or 0-based column index (None: none).

    The library's joint rule (``ft.analyze(exclude=...)``, ``view(failed=...)``): an
    integer is a 0-based column index, text a joint name.

    Raises:
        InputError: an unknown name or an index outside 0..n-1.
    """
    if standby is None:
        return None
    return check_exclude([standby], mech.joint_names, parameter="standby")[0]


__all__ = ["Layout", "area_error", "maximize", "optimize_area", "optimize_completion",
           "standby_joint"]
