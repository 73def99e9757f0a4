"""Fault-tolerant paths: plan the redundancy along a task path for locked joints.

:func:`plan_path` samples every station's self-motion manifold, computes for every sample
which joints may lock there with the path still finished, and picks one sample per
station by dynamic programming; the pseudoinverse and null-space gradient baselines and
every motion's exact event table come with it (docs/path.md).
"""

from fault_tolerance.paths.path import TaskPath, arc_path, line_path, values_path
from fault_tolerance.paths.plan import OBJECTIVES, plan_path
from fault_tolerance.paths.result import EventTable, FrontPoint, Motion, PathPlan, Recovery

__all__ = [
    "OBJECTIVES",
    "EventTable",
    "FrontPoint",
    "Motion",
    "PathPlan",
    "Recovery",
    "TaskPath",
    "arc_path",
    "line_path",
    "plan_path",
    "values_path",
]
