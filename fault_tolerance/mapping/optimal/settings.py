"""What a per-point optimal map computes: :class:`OptimalSettings`, and the task it uses.

A cell is a task point: its position on the grid and, with ``orientation``, a fixed tool
orientation (the spatial task: a 7R arm has r = 1 there and the self-motion is traced), or
with ``tool_axis`` a tool direction with free roll (``rolls`` roll angles about the axis,
each a fixed orientation), or neither: the position task (r >= 2 for a 7R arm).
:func:`optimal_task` names the task space the mechanism is analyzed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_at_most, check_whole, short_int
from fault_tolerance.errors import InputError

__all__ = ["AXES", "MAX_ADAPT", "MAX_REFINE", "MAX_ROLLS", "MAX_SAMPLES", "OptimalSettings",
           "optimal_task"]

#: Axis names of a slice (``slice=("z", 0.4)``).
AXES = "xyz"
#: Most adaptive levels (the composite lattice holds 8^adapt times the finest grid's cells).
MAX_ADAPT = 3
#: Most grids of ``refine`` (the coarsest cell is cell x 2^(refine-1); 2^29 x 1 mm is 537 km).
MAX_REFINE = 30
#: Most roll angles per cell about a tool axis (one a degree).
MAX_ROLLS = 360
#: Most joint-space samples of the region (their (samples, 3) tips are held: 240 MB).
MAX_SAMPLES = 10_000_000


def _finite(name: str, value: Any, count: tuple[int, ...]) -> tuple[float, ...] | None:
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name} must be numbers, got {value!r}", parameter=name) from e
    if arr.size not in count or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} takes {' or '.join(map(str, count))} finite numbers, got "
                         f"{','.join(f'{v:g}' for v in arr)}", parameter=name)
    return tuple(float(v) for v in arr)


def _slice(value: Any) -> tuple[str, float]:
    """``slice`` = (axis, value) as (str, float), checked.

    Raises:
        InputError: anything but a pair of an axis x, y or z and a finite number (a bare
            string such as "z4" or a lone number included).
    """
    error = InputError(f"slice must be (axis, value) with axis x, y or z and value a finite "
                       f"coordinate (m), got {value!r}", parameter="slice")
    if isinstance(value, np.ndarray) and value.shape == (2,):
        value = tuple(value.tolist())
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise error
    axis, at = value
    if not isinstance(axis, str) or axis not in tuple(AXES):
        raise error
    if isinstance(at, (bool, np.bool_)) or not isinstance(
            at, (int, float, np.integer, np.floating)) or not abs(at) <= 1e300:
        raise error  # nan and inf fail the comparison; an int past the floats too
    return str(axis), float(at)


@dataclass(frozen=True)
class OptimalSettings:
    """The cells of a per-point optimal map and how each is optimized.

    Attributes:
        cell: cell edge, metres (> 0): cells are [i, i + 1) x cell on each axis, as the
            voxels of the sampled map (the same frame).
        orientation: a fixed tool orientation: roll, pitch, yaw (rad, R = Rz Ry Rx) for a
            spatial arm, one angle for a planar one; None: free.
        tool_axis: a tool direction x, y, z (the tip frame's z axis; normalized) with free
            roll; None: not constrained.
        rolls: roll angles sampled about ``tool_axis`` (each a fixed orientation).
        slice: (axis, value): only the cells of the plane axis = value (a working
            height: ("z", 0.4)), or None for the whole workspace.
        threshold: the region fraction counts cells whose best rho_1 >= threshold x the
            bound (9), in [0, 1].
        refine: grids computed: cell x 2^(refine-1), ..., cell x 2, cell (the sequence of
            region fractions shows the convergence).
        adapt: adaptive levels after the finest grid (0 to :data:`MAX_ADAPT`): each splits
            only the cells on the region's boundary into cells of half the edge
            (:mod:`.adapt`), down to cell / 2^adapt.
        adapt_workspace: the adaptive levels split the workspace's boundary cells too (the
            reachable volume, the fraction's denominator; on the Panda with the tool down
            they are most of the boundary cells).
        samples: joint-space samples whose tip positions find the candidate cells.
        seeds: inverse-kinematics seeds per cell (the manifold engine's; 32: on 240 Panda
            cells with a fixed orientation 16, 32 and 64 seeds found the same reachable
            cells and the same optima to 1e-12, at 1.9, 2.6 and 3.6 s).
        seed: seed of the region sample and of the engine's seeds.
        chunk: cells per task.
    """

    cell: float = 0.05
    orientation: tuple[float, ...] | None = None
    tool_axis: tuple[float, ...] | None = None
    rolls: int = 8
    slice: tuple[str, float] | None = None
    threshold: float = 0.5
    refine: int = 1
    adapt: int = 0
    adapt_workspace: bool = False
    samples: int = 100_000
    seeds: int = 32
    seed: int = 0
    chunk: int = 48

    def __post_init__(self) -> None:
        """Check the values (the messages name the parameters).

        Raises:
            InputError: a size, fraction, count or vector out of range; both an orientation
                and a tool axis; a slice axis other than x, y, z.
        """
        if not (isinstance(self.cell, (int, float, np.number)) and np.isfinite(self.cell)
                and self.cell > 0) or isinstance(self.cell, (bool, np.bool_)):
            raise InputError(f"cell must be a positive size in metres, got {self.cell!r}",
                             parameter="cell")
        if not (isinstance(self.threshold, (int, float, np.number))
                and 0 <= self.threshold <= 1):
            raise InputError(f"threshold must be a fraction of the bound in [0, 1], got "
                             f"{self.threshold!r}", parameter="threshold")
        orientation = _finite("orientation", self.orientation, (1, 3))
        axis = _finite("tool_axis", self.tool_axis, (3,))
        if orientation is not None and axis is not None:
            raise InputError("give either orientation (fixed) or tool_axis (free roll), not both",
                             parameter="orientation")
        if axis is not None and np.linalg.norm(axis) < 1e-9:
            raise InputError("tool_axis must be a nonzero direction", parameter="tool_axis")
        sl = None if self.slice is None else _slice(self.slice)
        self._check_counts()
        object.__setattr__(self, "cell", float(self.cell))
        object.__setattr__(self, "adapt_workspace", bool(self.adapt_workspace))
        object.__setattr__(self, "threshold", float(self.threshold))
        object.__setattr__(self, "orientation", orientation)
        object.__setattr__(self, "tool_axis", None if axis is None else tuple(
            float(v) for v in np.asarray(axis) / np.linalg.norm(axis)))
        object.__setattr__(self, "slice", sl)

    def _check_counts(self) -> None:
        """The whole-number settings, each below the most that is held in memory.

        Raises:
            InputError: not a whole number in range (adapt above :data:`MAX_ADAPT`, refine
                above :data:`MAX_REFINE`).
            ProblemTooLarge: rolls, samples or seeds above :data:`MAX_ROLLS`,
                :data:`MAX_SAMPLES`, :data:`~fault_tolerance.manifolds.inputs.MAX_SEEDS`
                (stop 40's audit: a huge count hung, or ended in numpy's size error).
        """
        from fault_tolerance.manifolds.inputs import check_seeds

        for name, least in (("rolls", 1), ("refine", 1), ("adapt", 0), ("samples", 1),
                            ("seeds", 1), ("seed", 0), ("chunk", 1)):
            object.__setattr__(self, name, check_whole(getattr(self, name), name, least))
        check_seeds(self.seeds, self.seed)
        if self.adapt > MAX_ADAPT:
            raise InputError(f"adapt takes 0 to {MAX_ADAPT} adaptive levels, got "
                             f"{short_int(self.adapt)} (each level holds 2^d times the cells "
                             "of the one before)", parameter="adapt")
        if self.refine > MAX_REFINE:
            raise InputError(f"refine takes 1 to {MAX_REFINE} grids, got "
                             f"{short_int(self.refine)} (the coarsest cell is cell x "
                             "2^(refine-1): past any workspace)", parameter="refine")
        check_at_most(self.rolls, MAX_ROLLS, "rolls", "one roll angle a degree")
        check_at_most(self.samples, MAX_SAMPLES, "samples", "the tip of every joint-space "
                      "sample is held in memory")

    @property
    def sizes(self) -> tuple[float, ...]:
        """The cell edges of the grids, coarsest first."""
        return tuple(self.cell * 2 ** k for k in range(self.refine - 1, -1, -1))


def optimal_task(task: str, settings: OptimalSettings) -> str:
    """The task space of the cells of an arm analyzed in ``task``.

    A fixed orientation or a tool axis keeps the full pose (``"spatial"``, or
    ``"planar"`` with one angle); without either the position task is used
    (``"position"``, ``"planar-position"``).

    Raises:
        InputError: an orientation or tool axis that the task cannot take.
    """
    if settings.orientation is not None:
        need = {"spatial": 3, "planar": 1}.get(task)
        if need is None or len(settings.orientation) != need:
            raise InputError("orientation takes roll,pitch,yaw with the spatial task or one "
                             f"angle with the planar task; the task is {task!r} and "
                             f"{len(settings.orientation)} numbers were given",
                             parameter="orientation")
        return task
    if settings.tool_axis is not None:
        if task != "spatial":
            raise InputError(f"tool_axis needs the spatial task, not {task!r}",
                             parameter="tool_axis")
        return task
    free = {"spatial": "position", "planar": "planar-position"}.get(task, task)
    if free not in ("position", "planar-position"):
        raise InputError(f"a per-point map needs a task with a position, not {task!r}",
                         parameter="task")
    return free
