"""The FTW at the nodes of a lattice, through the manifold engine, in chunks of cells.

Candidate nodes come from a prefilter: the tips of scrambled-Sobol configurations inside
a joint box (the artificial limits for the spatial task, where the FTW lies in W(A); the
physical limits for planar arms, so that the post-failure parts are complete), binned on
the lattice and grown by one cell. Nodes no sample comes near are counted outside.
Each chunk of candidate nodes is one task of :func:`fault_tolerance.engine.chunks.map_chunks`
(in process or on Dask), which tests them with
:func:`fault_tolerance.workspaces.flags.engine_flags`.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fault_tolerance.core.invariant import present
from fault_tolerance.engine import chunks as engine
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import ProblemTooLarge
from fault_tolerance.robot.spec import RobotSpec
from fault_tolerance.sampling.box import JointBox
from fault_tolerance.sampling.points import box_points
from fault_tolerance.workspaces.flags import PointFlags, concatenate_flags, engine_flags
from fault_tolerance.workspaces.grid import Grid, box_grid
from fault_tolerance.workspaces.result import Cells

#: Configurations of the prefilter per expected cell of the reachable region.
PREFILTER_PER_CELL = 40
#: Most prefilter configurations (drawn in blocks).
PREFILTER_MAX = 2_000_000
#: Nodes per engine task.
CHUNK_CELLS = 64
#: Most nodes of the engine's lattice (the default steps give 6,400 planar and about
#: 10^5 spatial nodes; 4 x 10^6 nodes are hours of engine work and 0.1 GB per array).
MAX_LATTICE_NODES = 4_000_000


@dataclass(frozen=True, eq=False)
class CellPlan:
    """What a chunk task needs besides its index (picklable).

    Attributes:
        spec: the robot (loaded once per worker), or None for a mechanism in process.
        lower, upper: the artificial limits.
        physical: the physical-limit mode.
        points: (C, k) every candidate task point (coordinates and orientation).
        chunk: points per task.
        seeds, seed: the engine's inverse-kinematics seeds and their seed.
    """

    spec: RobotSpec | None
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    physical: str
    points: np.ndarray
    chunk: int
    seeds: int
    seed: int


def chunk_flags(plan: CellPlan, chunk: int, mech: Any = None) -> PointFlags:
    """The flags of chunk ``chunk``'s points (an engine task)."""
    t0 = time.process_time()
    if mech is None:
        mech = present(plan.spec, "a plan run on workers carries the robot's spec").cached()
    pts = plan.points[chunk * plan.chunk: (chunk + 1) * plan.chunk]
    fl = engine_flags(mech, pts, np.array(plan.lower), np.array(plan.upper), plan.physical,
                      plan.seeds, plan.seed)
    return replace(fl, cpu=time.process_time() - t0)


def prefilter(mech: Any, box: JointBox, grid: Grid, coords: int, seed: int) -> np.ndarray:
    """(shape) True for the nodes within one cell of a sampled tip of the box."""
    flat_hit = np.zeros(int(np.prod(grid.shape)), dtype=bool)
    span = float(np.prod(np.array(grid.shape) * grid.step)) / grid.step**grid.dims
    total = int(min(PREFILTER_MAX, max(20_000, PREFILTER_PER_CELL * span / 4)))
    block = 2**16
    for start in range(0, total, block):
        q = box_points(box, min(block, total - start), seed, "ftw.prefilter", start=start)
        flat, ok = grid.index_of(mech.tip_positions(q)[:, :coords])
        flat_hit[flat[ok]] = True
    hit = flat_hit.reshape(grid.shape)
    grown = hit.copy()
    for axis in range(grid.dims):
        for shift in (-1, 1):
            grown |= np.roll(hit, shift, axis=axis)
    return grown


def reach_box(mech: Any, box: JointBox, coords: int, seed: int) -> tuple[np.ndarray, ...]:
    """(lower, upper) corners of the sampled tips of the box (a bound for the lattice)."""
    tips = mech.tip_positions(box_points(box, 20_000, seed, "ftw.prefilter"))[:, :coords]
    pad = 0.05 * max(float(np.ptp(tips, axis=0).max()), 1e-3)
    return tips.min(axis=0) - pad, tips.max(axis=0) + pad


def evaluate_cells(
    mech: Any, spec: RobotSpec | None, grid: Grid, candidates: np.ndarray,
    lower: np.ndarray, upper: np.ndarray, physical: str, orientation: np.ndarray | None,
    seeds: int, seed: int, workers: int | None = None, scheduler: str | None = None,
    progress: Progress | None = None,
) -> Cells:
    """Test every candidate node through the engine (in chunks) and return the cells.

    ``orientation`` (K, k): each node at every orientation; a node is in W(A), reachable or
    survives a joint's locks when it does so at all K of them.
    """
    nodes = grid.points(candidates)
    K = 1 if orientation is None else len(orientation)
    pts = nodes if orientation is None else np.vstack(
        [np.column_stack([nodes, np.tile(o, (len(nodes), 1))]) for o in orientation])
    plan = CellPlan(spec=spec, lower=tuple(map(float, lower)), upper=tuple(map(float, upper)),
                    physical=physical, points=pts, chunk=CHUNK_CELLS, seeds=int(seeds),
                    seed=int(seed))
    fn = functools.partial(chunk_flags, plan) if spec is not None else \
        functools.partial(_chunk_with, mech, plan)
    report = check_progress(progress)
    count = -(-len(pts) // CHUNK_CELLS)
    if workers is not None or scheduler is not None:  # compiled here, where it is seen
        from fault_tolerance.batch.compiled import prepare_engine

        prepare_engine()
    parts = engine.map_chunks(fn, range(count), workers=workers, scheduler=scheduler,
                              progress=lambda done, total, **_: report(done, total,
                                                                      unit="chunks"))
    fl = concatenate_flags(list(parts)) if parts else None
    if fl is not None and K > 1:  # at every orientation
        C = len(nodes)
        fl = PointFlags(nodes, np.all(fl.reachable.reshape(K, C), axis=0),
                        np.all(fl.pre.reshape(K, C), axis=0),
                        np.all(fl.post.reshape(K, C, -1), axis=0), fl.cpu)
    shape = grid.shape
    out = {k: np.zeros(shape, dtype=bool) for k in ("reachable", "pre")}
    post = np.zeros(shape + (mech.n,), dtype=bool)
    if fl is not None:
        out["reachable"][candidates], out["pre"][candidates] = fl.reachable, fl.pre
        post[candidates] = fl.post
    return Cells(grid=grid, evaluated=candidates.copy(), reachable=out["reachable"],
                 pre=out["pre"], post=post, cpu=0.0 if fl is None else fl.cpu)


def _chunk_with(mech: Any, plan: CellPlan, chunk: int) -> PointFlags:
    return chunk_flags(plan, chunk, mech)


def lattice(mech: Any, box: JointBox, step: float, coords: int, seed: int) -> Grid:
    """The lattice of ``step`` around the sampled tips of ``box``.

    Raises:
        ProblemTooLarge: more than :data:`MAX_LATTICE_NODES` nodes (before any per-node
            array); names the count and the smallest step that fits.
    """
    lo, hi = reach_box(mech, box, coords, seed)
    nodes = float(np.prod((np.asarray(hi) - np.asarray(lo)) / step + 3.0))
    if nodes > MAX_LATTICE_NODES:
        # 2 % above the scaled step: the margin nodes and the printed rounding stay inside
        fits = 1.02 * step * (nodes / MAX_LATTICE_NODES) ** (1.0 / coords)
        raise ProblemTooLarge(
            f"resolution {step:g} m gives a lattice of about {nodes:,.3g} nodes over the "
            f"reachable box, more than the {MAX_LATTICE_NODES:,} supported (the engine tests "
            f"one node in 5-300 ms); use resolution >= {fits:.3g} m",
            count=int(min(nodes, 2**62)), limit=MAX_LATTICE_NODES, parameter="resolution")
    return box_grid(lo, hi, step)


__all__ = ["CHUNK_CELLS", "CellPlan", "chunk_flags", "evaluate_cells", "lattice",
           "prefilter", "reach_box"]
