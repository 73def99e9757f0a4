"""Frozen results of ``ft.ftw``: measures with error estimates, boundaries, cells, optima."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fault_tolerance.workspaces.grid import Grid, cell_measure

#: Boundary labels: 0 is the pre-failure workspace W(A); i >= 1 is joint i's failure.
PRE_FAILURE = 0


@dataclass(frozen=True)
class Measure:
    """An area (m^2) or a volume (m^3) with its error estimate.

    Attributes:
        value: the estimate at the finest resolution.
        error: the error estimate: for ``quadrature`` the change from step 2h to h (the
            error falls like h^2, so this bounds the finest value's error generously);
            for ``cells`` half the width of the boundary-cell interval.
        lower: the lower end of the interval (value - error for ``quadrature``).
        upper: the upper end.
        sequence: ((step, value), ...) finest first: the convergence.
        method: ``"quadrature"`` (exact sets on circles, radial Gauss-Legendre) or
            ``"cells"`` (node tests on a lattice of the given step).
    """

    value: float
    error: float
    lower: float
    upper: float
    sequence: tuple[tuple[float, float], ...]
    method: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"value": self.value, "error": self.error, "lower": self.lower,
                "upper": self.upper, "method": self.method,
                "sequence": [{"step": s, "value": v} for s, v in self.sequence]}


def quadrature_measure(sequence: tuple[tuple[float, float], ...]) -> Measure:
    """The :class:`Measure` of a quadrature sequence ((step, value), ...), finest first."""
    value = float(sequence[0][1])
    error = abs(value - float(sequence[1][1])) if len(sequence) > 1 else 0.0
    return Measure(value, error, value - error, value + error,
                   tuple((float(s), float(v)) for s, v in sequence), "quadrature")


def exact_measure(value: float) -> Measure:
    """A closed-form measure (error 0)."""
    return Measure(float(value), 0.0, float(value), float(value), (), "closed form")


def cells_measure(grid: Grid, inside: np.ndarray, levels: int = 3) -> Measure:
    """The :class:`Measure` of a set known at the nodes, with the lattices 2h, 4h."""
    seq = []
    for k in range(levels):
        sub = inside[grid.coarse(k)]
        if min(sub.shape) < 2:
            break
        seq.append((grid.step * 2**k, cell_measure(sub, grid.step * 2**k)[0]))
    value, lo, hi = cell_measure(inside, grid.step)
    return Measure(value, 0.5 * (hi - lo), lo, hi, tuple(seq), "cells")


@dataclass(frozen=True, eq=False)
class Boundary:
    """Points of the FTW's boundary and what bounds it there.

    Attributes:
        points: (K, d) points on (or, for cells, next to) the boundary (m).
        bound: (K,) 0 where the pre-failure workspace W(A) bounds the FTW, i where joint
            i's failure does (its post-failure workspace over A_i). A point several
            joints bound is listed once per joint (the engine's lattice).
    """

    points: np.ndarray
    bound: np.ndarray

    def fractions(self, names: tuple[str, ...]) -> dict[str, float]:
        """Share of the boundary points per bound (``pre-failure`` or the joint's name)."""
        total = max(int(self.bound.size), 1)
        labels = ("pre-failure",) + tuple(names)
        return {labels[k]: float(np.sum(self.bound == k)) / total
                for k in range(len(labels)) if np.any(self.bound == k)}


class Conditions:
    """The FTW's conditions at some points: ``pre`` (in W(A)), ``post`` (per joint, last)."""

    pre: np.ndarray
    post: np.ndarray

    @property
    def inside(self) -> np.ndarray:
        """The points in the FTW: in W(A) and surviving every joint's locks."""
        return self.pre & self.post.all(axis=-1)


@dataclass(frozen=True, eq=False)
class Cells(Conditions):
    """The FTW conditions at the nodes of a lattice (the per-cell table).

    Attributes:
        grid: the lattice.
        evaluated: (shape) nodes tested (the others are outside W(A) by the prefilter).
        reachable: (shape) some configuration within the physical limits reaches the node.
        pre: (shape) the node is in W(A).
        post: (shape + (n,)) A_i lies in Theta_i(x).
        cpu: CPU seconds of the engine's tests, summed over the workers (0: closed forms).
    """

    grid: Grid
    evaluated: np.ndarray
    reachable: np.ndarray
    pre: np.ndarray
    post: np.ndarray
    cpu: float = 0.0

    def columns(self, names: tuple[str, ...]) -> dict[str, np.ndarray]:
        """The per-cell table of the evaluated nodes: coordinates, then the flags."""
        mask = self.evaluated
        pts = self.grid.points(mask)
        cols: dict[str, np.ndarray] = {a: pts[:, i] for i, a in enumerate("xyz"[: pts.shape[1]])}
        cols["ftw"] = self.inside[mask]
        cols["pre_failure"] = self.pre[mask]
        for i, name in enumerate(names):
            cols[f"post_{name}"] = self.post[..., i][mask]
        cols["reachable"] = self.reachable[mask]
        return cols


@dataclass(frozen=True, eq=False)
class Parts:
    """The measured parts of one evaluation (closed forms or the engine's cells)."""

    ftw: Measure
    pre: Measure
    post: tuple[Measure, ...]
    boundary: Boundary
    cells: Cells
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class LimitOptimum:
    """One distinct local optimum of the artificial limits (or of a design).

    Attributes:
        limits: (n, 2) the artificial limits (rad).
        value: the objective there (FTW area m^2, or the probability of task completion).
        error: its error estimate.
        starts: how many starts ended here (mirror images counted together).
        lengths: the link lengths of a design (m), or None.
    """

    limits: np.ndarray
    value: float
    error: float
    starts: int
    lengths: tuple[float, ...] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        out = {"limits": self.limits.tolist(), "value": self.value, "error": self.error,
               "starts": self.starts}
        if self.lengths is not None:
            out["lengths"] = list(self.lengths)
        return out


@dataclass(frozen=True, eq=False)
class Optimization:
    """The result of ``--optimize-limits`` or ``--design``: every distinct local optimum.

    Attributes:
        objective: ``"area"`` or ``"probability"``.
        optima: the distinct local optima, best first.
        starts: starts run; evaluations: objective evaluations; seconds: wall time.
        reach: the fixed total reach of a design (m), or None.
        standby: the joint (0-based index) held still before a failure in a design, or
            None; the document names it.
    """

    objective: str
    optima: tuple[LimitOptimum, ...]
    starts: int
    evaluations: int
    seconds: float
    reach: float | None = None
    standby: int | None = None

    def to_dict(self, names: tuple[str, ...]) -> dict[str, Any]:
        """JSON-ready; ``names``: the joint names (the standby joint is named)."""
        return {"objective": self.objective, "starts": self.starts,
                "evaluations": self.evaluations, "seconds": self.seconds,
                "reach": self.reach,
                "standby": None if self.standby is None else names[self.standby],
                "optima": [o.to_dict() for o in self.optima]}


@dataclass(frozen=True, eq=False)
class TaskCompletion:
    """The probability of task completion for a set of task points (docs/ftw.md).

    Attributes:
        points: (P, k) the task points.
        probabilities: (n,) each joint's failure probability p_i.
        max_failures: K, the most simultaneous failures counted (more count as failed).
        probability: P(completion).
        terms: ((failed joints, P(exactly these fail), P(the lock values leave every
            point reachable)), ...), the no-failure term first.
        guaranteed: (P,) the point is in the FTW.
        pre: (P,) the point is in W(A).
    """

    points: np.ndarray
    probabilities: np.ndarray
    max_failures: int
    probability: float
    terms: tuple[tuple[tuple[int, ...], float, float], ...]
    guaranteed: np.ndarray
    pre: np.ndarray

    def to_dict(self, names: tuple[str, ...]) -> dict[str, Any]:
        """JSON-ready."""
        return {"probability": self.probability, "max_failures": self.max_failures,
                "failure_probabilities": self.probabilities.tolist(),
                "points": self.points.tolist(), "guaranteed": self.guaranteed.tolist(),
                "pre_failure": self.pre.tolist(),
                "terms": [{"failed": [names[i] for i in s], "p_failure": p, "p_reachable": q}
                          for s, p, q in self.terms]}


@dataclass(frozen=True, eq=False)
class LockedWorkspace:
    """The workspace with some joints locked at given values (the others physical).

    Attributes:
        joints: the locked joints' names; values: (k,) their lock values.
        measure: its area or volume on the result's lattice (tested nodes only).
        reachable: (shape) the nodes reached with those locks.
    """

    joints: tuple[str, ...]
    values: np.ndarray
    measure: Measure
    reachable: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"joints": list(self.joints), "values": self.values.tolist(),
                "measure": self.measure.to_dict()}


@dataclass(frozen=True, eq=False)
class MultiFailure:
    """The FTW for any ``size`` joints locked together (``max_failures >= 2``).

    Attributes:
        size: how many joints lock together.
        measure: its area or volume.
        inside: (shape) the nodes in it.
        note: how it was tested.
    """

    size: int
    measure: Measure
    inside: np.ndarray
    note: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"size": self.size, "measure": self.measure.to_dict(), "note": self.note}


@dataclass(frozen=True, eq=False)
class FTWResult:
    """The failure-tolerant workspace of an arm under artificial limits (``ft.ftw``).

    Attributes:
        robot: the mechanism's name; task: its task space; joint_names: its joints.
        method: ``"closed form"`` (the planar 3R) or ``"manifold engine"``.
        artificial: (n, 2) the artificial limits A; physical: (n, 2) the physical ones.
        physical_mode: ``"physical"`` or ``"none"``.
        dims: 2 (areas, m^2) or 3 (volumes, m^3).
        ftw: the FTW's measure; pre: W(A)'s; post: each joint's post-failure part
            (the intersection over its lock values in A_i of W_i(c)).
        boundary: the FTW's boundary and what bounds it.
        cells: the per-cell table (a lattice of the task space), or None.
        resolution: the step h (m) of the finest evaluation.
        seconds: wall time of the evaluation.
        optimization: the optima of ``optimize_limits`` or ``design``, or None.
        completion: the probability of task completion for ``tasks``, or None.
        locked: the workspace after the ``locked`` joints' locks, or None.
        multi: the FTW for two locked joints (``max_failures >= 2``), or None.
        notes: sentences about the method (approximations, prefilters).
        orientation: (K, k) the tool orientations the FTW holds at (roll, pitch, yaw or
            theta, rad), None for a task without one.
        seeds: the engine's inverse-kinematics seeds per cell (None: closed forms).
        seed: the seed of every seeded draw.
    """

    robot: str
    task: str
    joint_names: tuple[str, ...]
    method: str
    artificial: np.ndarray
    physical: np.ndarray
    physical_mode: str
    dims: int
    ftw: Measure
    pre: Measure
    post: tuple[Measure, ...]
    boundary: Boundary
    cells: Cells | None
    resolution: float
    seconds: float
    optimization: Optimization | None = None
    completion: TaskCompletion | None = None
    locked: LockedWorkspace | None = None
    multi: MultiFailure | None = None
    notes: tuple[str, ...] = field(default=())
    orientation: np.ndarray | None = None
    seeds: int | None = None
    seed: int | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    @property
    def unit(self) -> str:
        """``m^2`` or ``m^3``."""
        return f"m^{self.dims}"

    def to_document(self) -> dict[str, Any]:
        """The ``ftw`` command's JSON document (docs/schema.md)."""
        from fault_tolerance.core.schema import document

        names = self.joint_names
        body: dict[str, Any] = {
            "robot": self.robot, "task": self.task, "joints": list(names),
            "method": self.method, "dims": self.dims, "unit": self.unit,
            "artificial_limits": self.artificial.tolist(),
            "physical_limits": self.physical.tolist(), "physical_mode": self.physical_mode,
            "resolution": self.resolution,
            "orientation": None if self.orientation is None else self.orientation.tolist(),
            "seeds": self.seeds, "seed": self.seed, "seconds": self.seconds,
            "cell_cpu_seconds": None if self.cells is None else self.cells.cpu,
            "ftw": self.ftw.to_dict(), "pre_failure": self.pre.to_dict(),
            "post_failure": {n: m.to_dict() for n, m in zip(names, self.post)},
            "boundary": {"points": int(self.boundary.bound.size),
                         "bound_by": self.boundary.fractions(names)},
            "notes": list(self.notes),
        }
        if self.optimization is not None:
            body["optimization"] = self.optimization.to_dict(names)
        if self.completion is not None:
            body["task_completion"] = self.completion.to_dict(names)
        if self.locked is not None:
            body["locked"] = self.locked.to_dict()
        if self.multi is not None:
            body["two_failures"] = self.multi.to_dict()
        return document("ftw", body)

    def write(self, path: str) -> None:
        """Write the per-cell table (.parquet, .csv or .npz) to ``path``."""
        from fault_tolerance.core.schema import schema_name
        from fault_tolerance.io.tables import write_table

        if self.cells is None:  # pragma: no cover - every evaluation has cells
            raise ValueError("this result has no cells")
        meta = {"schema": schema_name("ftw-cells"), "robot": self.robot,
                "step": repr(self.cells.grid.step), "method": self.method}
        write_table(path, self.cells.columns(self.joint_names), meta)


__all__ = ["PRE_FAILURE", "Boundary", "Cells", "Conditions", "FTWResult", "LimitOptimum",
           "LockedWorkspace", "Measure", "MultiFailure", "Optimization", "Parts",
           "TaskCompletion",
           "cells_measure", "exact_measure", "quadrature_measure"]
