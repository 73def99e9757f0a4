"""Search for optimally fault-tolerant configurations (Section V of Roberts et al. 2008).

:func:`search` maximizes the worst-case relative manipulability index lexicographically
(single failures first, then pairs, ...) from screened starts, optionally while the tip
holds a pose, above a dexterity floor on w(J) and sigma_min(J); it returns a
:class:`SearchResult` with the dexterity (sigma_min, w, condition number) and the sampled
worst case over joint perturbations. :func:`tradeoff` gives the best worst-case rho as a
function of the floor on w(J). :func:`run_search` is the search over checked option values
(:func:`search_options`: a :class:`~fault_tolerance.optimize.budget.Budget`, a
:class:`DexterityFloor`, a :class:`~fault_tolerance.failures.model.FailureModel`, ...).
"""

from fault_tolerance.configsearch.driver import (
    DEFAULT_STARTS,
    LEVEL_TOL,
    OBJECTIVES,
    run_search,
    search,
)
from fault_tolerance.configsearch.options import SearchOptions, search_options
from fault_tolerance.configsearch.result import (
    Dexterity,
    LevelResult,
    NullSpaceShape,
    SearchResult,
    null_space_shape,
)
from fault_tolerance.configsearch.robust import Robustness, robust_worst
from fault_tolerance.configsearch.tradeoff import TradeoffCurve, max_manipulability, tradeoff
from fault_tolerance.core.floor import DEFAULT_FLOOR_FRACTION, DexterityFloor, default_floor

__all__ = [
    "DEFAULT_FLOOR_FRACTION",
    "DEFAULT_STARTS",
    "LEVEL_TOL",
    "OBJECTIVES",
    "Dexterity",
    "DexterityFloor",
    "LevelResult",
    "NullSpaceShape",
    "Robustness",
    "SearchOptions",
    "SearchResult",
    "TradeoffCurve",
    "default_floor",
    "max_manipulability",
    "null_space_shape",
    "robust_worst",
    "run_search",
    "search",
    "search_options",
    "tradeoff",
]
