"""Global fault tolerance: ``ft.map`` over sampled joint space and the workspace.

Samples come from :mod:`fault_tolerance.sampling` (Sobol chunks from (seed, chunk)).
Modules: :mod:`.settings` (:class:`MapSettings`), :mod:`.plan` (the checks and the
:class:`~.chunk.ChunkPlan` before any chunk), :mod:`.chunk` (one chunk task),
:mod:`.reductions` (exact joint-space partial statistics), :mod:`.voxels` (the workspace
voxel table), :mod:`.result` (the frozen :class:`MapResult`), :mod:`.run` (:func:`map`, the
keyword layer of :func:`run_map`, and the reduction), :mod:`.output` (``--out`` files).
"""

from fault_tolerance.mapping.result import SCHEMA, MapLevel, MapResult, WorkspaceMap
from fault_tolerance.mapping.run import map, run_map
from fault_tolerance.mapping.settings import MapSettings

__all__ = ["SCHEMA", "MapLevel", "MapResult", "MapSettings", "WorkspaceMap", "map", "run_map"]
