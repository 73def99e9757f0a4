"""Search for optimally fault-tolerant configurations (Section V of Roberts et al. 2008).

:func:`search` maximizes the worst-case relative manipulability index lexicographically
(single failures first, then pairs, ...) from many starts, optionally while the tip holds a
pose; it returns a :class:`SearchResult`.
"""

from .driver import DEFAULT_STARTS, LEVEL_TOL, search
from .result import LevelResult, NullSpaceShape, SearchResult, null_space_shape

__all__ = [
    "DEFAULT_STARTS",
    "LEVEL_TOL",
    "LevelResult",
    "NullSpaceShape",
    "SearchResult",
    "null_space_shape",
    "search",
]
