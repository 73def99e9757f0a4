"""Robots side by side: ``ft.compare`` and ``fault-tolerance compare`` (issue 25).

Modules: :mod:`.robots` (names and arm spellings such as ``pr2-left-arm``), :mod:`.run`
(:func:`compare`), :mod:`.result` (the frozen :class:`Comparison`).
"""

from fault_tolerance.comparison.result import Comparison, RobotSummary
from fault_tolerance.comparison.robots import ARMS, robot_of
from fault_tolerance.comparison.run import compare

__all__ = ["ARMS", "Comparison", "RobotSummary", "compare", "robot_of"]
