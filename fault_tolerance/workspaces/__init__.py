"""The failure-tolerant workspace: where a task survives any locked joint.

FTW(A) = W(A) intersected with every post-failure workspace W_i(c), c in A_i: the task
points that some configuration inside the artificial limits A reaches, and that stay
reachable wherever any one joint locks inside its artificial range (docs/ftw.md).
:func:`ftw` evaluates it (closed forms for the planar 3R, the manifold engine otherwise),
optimizes the limits and designs, and gives the probability of task completion.
"""

from fault_tolerance.workspaces.result import (
    Boundary,
    Cells,
    FTWResult,
    LimitOptimum,
    Measure,
    Optimization,
    TaskCompletion,
)
from fault_tolerance.workspaces.run import ftw

__all__ = ["Boundary", "Cells", "FTWResult", "LimitOptimum", "Measure", "Optimization",
           "TaskCompletion", "ftw"]
