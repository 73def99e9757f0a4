"""The per-point optimal map (``map --optimize``): the best worst-case rho_1 of each cell.

Modules: :mod:`.settings` (:class:`OptimalSettings`, the cells' task), :mod:`.cells` (the
candidate cells and their targets), :mod:`.optimum` (the optimum over each target's
self-motion), :mod:`.starts` (the r >= 2 spread starts), :mod:`.neighbours` (seeding each
target from its neighbour cells' optima), :mod:`.chunk` (one engine task), :mod:`.lattice`
(the cells' integer lattice, face neighbours, the region fraction and its error),
:mod:`.adapt` (adaptive levels of the boundary cells), :mod:`.result` (the frozen
:class:`OptimalMap`), :mod:`.run` (:func:`optimal_map`).
"""

from fault_tolerance.mapping.optimal.result import OptimalGrid, OptimalMap, Refinement
from fault_tolerance.mapping.optimal.run import optimal_map, run_optimal_map
from fault_tolerance.mapping.optimal.settings import OptimalSettings

__all__ = ["OptimalGrid", "OptimalMap", "OptimalSettings", "Refinement", "optimal_map",
           "run_optimal_map"]
