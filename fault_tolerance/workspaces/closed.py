"""The planar 3R's FTW from closed forms: areas, boundary, per-cell table.

The areas are the polar quadratures of :mod:`fault_tolerance.workspaces.polar` (exact sets on
every circle, the radial integral converging like h^2); joints 2 and 3's post-failure
parts are annuli with exact areas. The boundary points are where the FTW begins or ends
on each circle, labelled by the condition that changes there, and the inner and outer
circles of the annulus that joints 2 and 3 allow.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.workspaces.flags import closed_form_flags
from fault_tolerance.workspaces.grid import Grid, box_grid
from fault_tolerance.workspaces.planar3r import Arcs, Planar3R
from fault_tolerance.workspaces.polar import area_sequence, ftw_radii, set_rings
from fault_tolerance.workspaces.result import (
    PRE_FAILURE,
    Boundary,
    Cells,
    Measure,
    Parts,
    exact_measure,
    quadrature_measure,
)

#: Radial step of the quadrature as a fraction of the reach (its cost: benchmarks/README.md).
DEFAULT_STEP_FRACTION = 1.0 / 600.0
#: Cells per reach of the per-cell table and the pictures.
TABLE_CELLS = 120


def annulus_area(lo: float, hi: float) -> float:
    """The area pi (hi^2 - lo^2) of an annulus, 0 when hi < lo."""
    return float(np.pi * (hi * hi - lo * lo)) if hi > lo else 0.0


def _ring_boundary(arm: Planar3R, arcs: Arcs, h: float) -> Boundary:
    """The FTW's boundary: changes on each circle, and the annulus' two circles."""
    rg = set_rings(arm, arcs, "ftw", h)
    rows, angles, k, prev = rg.part.edges(rg.flags["ftw"])
    pre, j1 = rg.flags["pre"], rg.flags["joint1"]
    label = np.where(pre[rows, k] != pre[rows, prev], PRE_FAILURE,
                     np.where(j1[rows, k] != j1[rows, prev], 1, PRE_FAILURE))
    rho = rg.rho[rows]
    pts = [np.column_stack([rho * np.cos(angles), rho * np.sin(angles)])]
    labels = [label]
    if rg.rho.size:
        (lo2, hi2), (lo3, hi3) = arm.radial(1, arcs), arm.radial(2, arcs)
        for r, radius, joint in ((0, max(lo2, lo3), 2 if lo2 >= lo3 else 3),
                                 (-1, min(hi2, hi3), 2 if hi2 <= hi3 else 3)):
            starts, widths = rg.part.start[r], rg.part.width[r]
            for s, w in zip(starts[rg.flags["ftw"][r]], widths[rg.flags["ftw"][r]]):
                t = np.linspace(s, s + w, max(2, int(np.ceil(w * radius / h)) + 1))
                pts.append(np.column_stack([radius * np.cos(t), radius * np.sin(t)]))
                labels.append(np.full(t.size, joint))
    return Boundary(points=np.concatenate(pts), bound=np.concatenate(labels).astype(int))


def closed_form_cells(arm: Planar3R, lower: np.ndarray, upper: np.ndarray,
                      step: float) -> Cells:
    """The per-cell table on the lattice of ``step`` over the reach's square."""
    R = arm.reach
    grid: Grid = box_grid(np.array([-R, -R]), np.array([R, R]), step)
    fl = closed_form_flags(arm, lower, upper, grid.points())
    shape = grid.shape
    return Cells(grid=grid, evaluated=np.ones(shape, dtype=bool),
                 reachable=fl.reachable.reshape(shape), pre=fl.pre.reshape(shape),
                 post=fl.post.reshape(shape + (3,)))


def closed_form(arm: Planar3R, lower: np.ndarray, upper: np.ndarray,
                step: float | None = None, cells: int = TABLE_CELLS) -> Parts:
    """Every closed-form part of the planar 3R's FTW under artificial limits (n, 2).

    Args:
        arm: the arm's closed form.
        lower: (3,) the lower artificial limits (joint values, rad).
        upper: (3,) the upper artificial limits.
        step: the radial step h of the quadrature (m); default reach / 600.
        cells: cells per reach of the per-cell table.
    """
    finest = arm.reach * DEFAULT_STEP_FRACTION
    h = finest if step is None else float(step)
    arcs = arm.arcs(lower, upper)

    def sequence(name: str) -> Measure:
        return quadrature_measure(area_sequence(arm, arcs, name, h, finest=min(h, finest)))

    post = [sequence("joint1")]
    post += [exact_measure(annulus_area(*arm.radial(j, arcs))) for j in (1, 2)]
    lo, hi = ftw_radii(arm, arcs)
    ftw = sequence("ftw") if hi > lo else exact_measure(0.0)
    return Parts(ftw=ftw, pre=sequence("pre"),
                 post=tuple(post), boundary=_ring_boundary(arm, arcs, h),
                 cells=closed_form_cells(arm, lower, upper, 2 * arm.reach / cells),
                 notes=("planar 3R closed forms: exact sets on every circle, radial "
                        "Gauss-Legendre quadrature",))


__all__ = ["DEFAULT_STEP_FRACTION", "annulus_area", "closed_form",
           "closed_form_cells"]
