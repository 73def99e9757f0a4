"""Exact areas of the planar 3R's workspaces in polar coordinates.

At each radius rho the FTW, the pre-failure workspace W(A) and the joint-1 post-failure
set are unions of arcs whose ends are closed forms (:mod:`fault_tolerance.workspaces.planar3r`):
:func:`fault_tolerance.workspaces.circle.partition` measures them exactly, and the area
integral of rho |S(rho)| d rho is taken by two-point Gauss-Legendre on panels of width at
most ``h`` between the radii where an end appears or disappears (there the integrand has
jumps or square-root singularities). The integrand is smooth elsewhere up to kinks where
two ends cross, so the error falls like h^2; :func:`area_sequence` reports the areas at
h, 2h, 4h and their difference as the error estimate.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from fault_tolerance.workspaces.circle import Partition, partition
from fault_tolerance.workspaces.planar3r import Arcs, Planar3R

#: Two-point Gauss-Legendre nodes on [0, 1] and their weights.
_GL_X = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)
_GL_W = np.array([0.5, 0.5])
#: The sets measured at each radius.
SETS = ("ftw", "pre", "joint1", "joint2", "joint3")


def radial_nodes(breaks: np.ndarray, lo: float, hi: float,
                 h: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [lo, hi], panels cut at ``breaks``, width <= h."""
    if hi <= lo:
        return np.zeros(0), np.zeros(0)
    cuts = np.unique(np.r_[lo, breaks[(breaks > lo) & (breaks < hi)], hi])
    x, wt = [], []
    for a, b in itertools.pairwise(cuts):
        k = max(1, int(np.ceil((b - a) / h - 1e-9)))
        edges = np.linspace(a, b, k + 1)
        size = np.diff(edges)
        x.append((edges[:-1, None] + size[:, None] * _GL_X).ravel())
        wt.append((size[:, None] * _GL_W).ravel())
    return np.concatenate(x), np.concatenate(wt)


@dataclass(frozen=True, eq=False)
class Rings:
    """The sets at radii ``rho``: a partition of each circle and the sets' sub-arcs.

    Attributes:
        rho: (R,) the radii (quadrature nodes).
        weight: (R,) their quadrature weights (d rho).
        part: the partition of each circle.
        flags: set name (:data:`SETS`) -> (R, K) True for the sub-arcs inside that set.
    """

    rho: np.ndarray
    weight: np.ndarray
    part: Partition
    flags: dict[str, np.ndarray]

    def area(self, name: str) -> float:
        """The integral of rho |set(rho)| d rho (m^2)."""
        return float(np.sum(self.weight * self.rho * self.part.measure(self.flags[name])))


def rings(arm: Planar3R, arcs: Arcs, rho: np.ndarray, weight: np.ndarray,
          names: tuple[str, ...] = SETS) -> Rings:
    """Every set of ``names`` on the circles of radii ``rho``, cut at all their ends."""
    breaks = []
    psi = arm.psi_breaks(arcs, rho) if {"ftw", "pre"} & set(names) else None
    if psi is not None:
        breaks.append(arm.pre_breaks(arcs, rho, psi))
    if {"ftw", "joint1"} & set(names):
        breaks.append(arm.post1_breaks(arcs, rho))
    part = partition(np.concatenate(breaks, axis=1) if breaks else np.zeros((rho.size, 0)))
    theta = part.mid
    flags: dict[str, np.ndarray] = {}
    need = set(names) | ({"pre", "joint1", "joint2", "joint3"} if "ftw" in names else set())
    if "pre" in need:
        flags["pre"] = arm.pre(arcs, rho, theta, psi)
    if "joint1" in need:
        flags["joint1"] = arm.post(0, arcs, rho[:, None], theta)
    for j in (2, 3):
        if f"joint{j}" in need:
            flags[f"joint{j}"] = np.broadcast_to(arm.post(j - 1, arcs, rho)[:, None],
                                                 theta.shape)
    if "ftw" in need:
        flags["ftw"] = flags["pre"] & flags["joint1"] & flags["joint2"] & flags["joint3"]
    return Rings(rho=rho, weight=weight, part=part, flags=flags)


def ftw_radii(arm: Planar3R, arcs: Arcs) -> tuple[float, float]:
    """[lo, hi]: the radii allowed by joints 2 and 3 (the FTW lies in this annulus)."""
    lo2, hi2 = arm.radial(1, arcs)
    lo3, hi3 = arm.radial(2, arcs)
    return max(lo2, lo3), min(hi2, hi3)


def set_rings(arm: Planar3R, arcs: Arcs, name: str, h: float) -> Rings:
    """The rings of one set over its radial range (the FTW's annulus, or [0, reach])."""
    lo, hi = ftw_radii(arm, arcs) if name == "ftw" else (0.0, arm.reach)
    rho, wt = radial_nodes(arm.critical_radii(arcs), lo, hi, h)
    return rings(arm, arcs, rho, wt, (name,))


def ftw_area(arm: Planar3R, arcs: Arcs, h: float) -> float:
    """The FTW area (m^2) at radial step h."""
    return set_rings(arm, arcs, "ftw", h).area("ftw")


def area_sequence(arm: Planar3R, arcs: Arcs, name: str, h: float, levels: int = 3,
                  finest: float | None = None) -> tuple[tuple[float, float], ...]:
    """((step, area), ...) of one set at h, 2h, 4h, ... (finest first).

    Where h splits no panel between two cut radii (the nodes at h and 2h are the same, so
    the areas agree whatever their error and the estimate would be 0), h is halved until it
    does or reaches ``finest`` (m; None: never): the sequence's steps are the ones used.
    """
    while True:
        rings = [set_rings(arm, arcs, name, h * 2**k) for k in range(levels)]
        if finest is None or h <= finest or rings[0].rho.size != rings[1].rho.size:
            return tuple((h * 2**k, r.area(name)) for k, r in enumerate(rings))
        h = max(h / 2, finest)


__all__ = ["SETS", "Rings", "area_sequence", "ftw_area", "ftw_radii", "radial_nodes",
           "rings", "set_rings"]
