"""fault-tolerance: locked-joint failure analysis, search and design for redundant robots.

The relative manipulability index rho = w(reduced J) / w(J) of Roberts, Yu and
Maciejewski (IEEE T-RO 2008) for every combination of failed joints, computed from the
principal minors of the null-space projector.

``__all__`` is the public API, one line per name in docs/api.md (tests/test_public_api.py
keeps the two equal); the option values and the building blocks are imported from their
modules. Every public name is importable from here; the modules behind them are imported on first
use (PEP 562 ``__getattr__``), so that ``import fault_tolerance`` (and every command, which
imports it first) loads only what it touches: the CLI's ``analyze`` does not load the
search, the design, the viewer or the ranking code.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

from fault_tolerance._version import __version__
from fault_tolerance.errors import (
    ConfigurationError,
    DesignError,
    FaultToleranceError,
    FrameNotFound,
    InputError,
    JointNotFound,
    ModelError,
    NotRedundantError,
    ProblemTooLarge,
    SearchError,
    SingularConfigurationError,
    SourceNotFound,
    TableFormatError,
    ViewerError,
)

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from fault_tolerance.batch.kernel import WorstCase, singular_mask, worst_case_batch
    from fault_tolerance.comparison import Comparison, compare
    from fault_tolerance.configsearch import SearchResult, TradeoffCurve, search, tradeoff
    from fault_tolerance.core.analysis import (
        FailureLevel,
        Report,
        analyze,
        bound,
        manipulability,
        null_space,
        projector,
        relative_manipulability,
        rho_from_null_space,
        subsets,
    )
    from fault_tolerance.core.theory import TheoryReport, equal_fault_tolerance, integrality, theory
    from fault_tolerance.core.units import q_from_degrees, q_to_degrees
    from fault_tolerance.design import (
        Design,
        DesignLevel,
        DHTable,
        design_robot,
        dh_from_jacobian,
        optimal_null_space,
        struts_from_jacobian,
        synthesize_jacobian,
    )
    from fault_tolerance.failures import (
        FailureReport,
        FreeLevel,
        ProbabilityReport,
        analyze_failures,
        free_swinging_jacobian,
        free_swinging_rho,
    )
    from fault_tolerance.failures.zero_sets import StructuralZeros, structural_zeros
    from fault_tolerance.manifolds.engine import self_motion, self_motions
    from fault_tolerance.manifolds.reach import SingularTarget, UnreachableTarget
    from fault_tolerance.manifolds.result import (
        BestLevel,
        Component,
        CriticalPoint,
        JointRange,
        Run,
        SelfMotion,
    )
    from fault_tolerance.mapping import MapResult, map
    from fault_tolerance.mapping.optimal import OptimalMap, optimal_map
    from fault_tolerance.paths import PathPlan, TaskPath, arc_path, line_path, plan_path
    from fault_tolerance.ranking import RankResult, rank
    from fault_tolerance.robot.evaluate import analyze_mechanism
    from fault_tolerance.robot.gradients import rho_gradient
    from fault_tolerance.robot.loaders import load, robot_names
    from fault_tolerance.robot.mechanism import Mechanism
    from fault_tolerance.robot.worst_case import worst_case
    from fault_tolerance.viewer import ViewScene, view
    from fault_tolerance.workspaces import FTWResult, ftw

#: Public name -> the module that defines it (imported on first access).
_LAZY: dict[str, str] = {
    "WorstCase": "fault_tolerance.batch.kernel",
    "singular_mask": "fault_tolerance.batch.kernel",
    "worst_case_batch": "fault_tolerance.batch.kernel",
    "Comparison": "fault_tolerance.comparison",
    "compare": "fault_tolerance.comparison",
    "SearchResult": "fault_tolerance.configsearch",
    "TradeoffCurve": "fault_tolerance.configsearch",
    "search": "fault_tolerance.configsearch",
    "tradeoff": "fault_tolerance.configsearch",
    "FailureLevel": "fault_tolerance.core.analysis",
    "Report": "fault_tolerance.core.analysis",
    "analyze": "fault_tolerance.core.analysis",
    "bound": "fault_tolerance.core.analysis",
    "manipulability": "fault_tolerance.core.analysis",
    "null_space": "fault_tolerance.core.analysis",
    "projector": "fault_tolerance.core.analysis",
    "relative_manipulability": "fault_tolerance.core.analysis",
    "rho_from_null_space": "fault_tolerance.core.analysis",
    "subsets": "fault_tolerance.core.analysis",
    "TheoryReport": "fault_tolerance.core.theory",
    "equal_fault_tolerance": "fault_tolerance.core.theory",
    "integrality": "fault_tolerance.core.theory",
    "theory": "fault_tolerance.core.theory",
    "q_from_degrees": "fault_tolerance.core.units",
    "q_to_degrees": "fault_tolerance.core.units",
    "Design": "fault_tolerance.design",
    "DesignLevel": "fault_tolerance.design",
    "DHTable": "fault_tolerance.design",
    "design_robot": "fault_tolerance.design",
    "dh_from_jacobian": "fault_tolerance.design",
    "optimal_null_space": "fault_tolerance.design",
    "struts_from_jacobian": "fault_tolerance.design",
    "synthesize_jacobian": "fault_tolerance.design",
    "FailureReport": "fault_tolerance.failures",
    "FreeLevel": "fault_tolerance.failures",
    "ProbabilityReport": "fault_tolerance.failures",
    "analyze_failures": "fault_tolerance.failures",
    "free_swinging_jacobian": "fault_tolerance.failures",
    "free_swinging_rho": "fault_tolerance.failures",
    "StructuralZeros": "fault_tolerance.failures.zero_sets",
    "structural_zeros": "fault_tolerance.failures.zero_sets",
    "self_motion": "fault_tolerance.manifolds.engine",
    "self_motions": "fault_tolerance.manifolds.engine",
    "SingularTarget": "fault_tolerance.manifolds.reach",
    "UnreachableTarget": "fault_tolerance.manifolds.reach",
    "BestLevel": "fault_tolerance.manifolds.result",
    "Component": "fault_tolerance.manifolds.result",
    "CriticalPoint": "fault_tolerance.manifolds.result",
    "JointRange": "fault_tolerance.manifolds.result",
    "Run": "fault_tolerance.manifolds.result",
    "SelfMotion": "fault_tolerance.manifolds.result",
    "MapResult": "fault_tolerance.mapping",
    "map": "fault_tolerance.mapping",
    "OptimalMap": "fault_tolerance.mapping.optimal",
    "optimal_map": "fault_tolerance.mapping.optimal",
    "PathPlan": "fault_tolerance.paths",
    "TaskPath": "fault_tolerance.paths",
    "arc_path": "fault_tolerance.paths",
    "line_path": "fault_tolerance.paths",
    "plan_path": "fault_tolerance.paths",
    "RankResult": "fault_tolerance.ranking",
    "rank": "fault_tolerance.ranking",
    "analyze_mechanism": "fault_tolerance.robot.evaluate",
    "rho_gradient": "fault_tolerance.robot.gradients",
    "load": "fault_tolerance.robot.loaders",
    "robot_names": "fault_tolerance.robot.loaders",
    "Mechanism": "fault_tolerance.robot.mechanism",
    "worst_case": "fault_tolerance.robot.worst_case",
    "ViewScene": "fault_tolerance.viewer",
    "view": "fault_tolerance.viewer",
    "FTWResult": "fault_tolerance.workspaces",
    "ftw": "fault_tolerance.workspaces",
}


def __getattr__(name: str) -> Any:
    """The public name ``name``, importing its module on first access (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        if name.isidentifier() and importlib.util.find_spec(f"{__name__}.{name}") is not None:
            return importlib.import_module(f"{__name__}.{name}")  # a subpackage, as before
        raise AttributeError(f"module 'fault_tolerance' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazy ones included."""
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "BestLevel",
    "Comparison",
    "Component",
    "ConfigurationError",
    "CriticalPoint",
    "DHTable",
    "Design",
    "DesignError",
    "DesignLevel",
    "FTWResult",
    "FailureLevel",
    "FailureReport",
    "FaultToleranceError",
    "FrameNotFound",
    "FreeLevel",
    "InputError",
    "JointNotFound",
    "JointRange",
    "MapResult",
    "Mechanism",
    "ModelError",
    "NotRedundantError",
    "OptimalMap",
    "PathPlan",
    "ProbabilityReport",
    "ProblemTooLarge",
    "RankResult",
    "Report",
    "Run",
    "SearchError",
    "SearchResult",
    "SelfMotion",
    "SingularConfigurationError",
    "SingularTarget",
    "SourceNotFound",
    "StructuralZeros",
    "TableFormatError",
    "TaskPath",
    "TheoryReport",
    "TradeoffCurve",
    "UnreachableTarget",
    "ViewScene",
    "ViewerError",
    "WorstCase",
    "__version__",
    "analyze",
    "analyze_failures",
    "analyze_mechanism",
    "arc_path",
    "bound",
    "compare",
    "design_robot",
    "dh_from_jacobian",
    "equal_fault_tolerance",
    "free_swinging_jacobian",
    "free_swinging_rho",
    "ftw",
    "integrality",
    "line_path",
    "load",
    "manipulability",
    "map",
    "null_space",
    "optimal_map",
    "optimal_null_space",
    "plan_path",
    "projector",
    "q_from_degrees",
    "q_to_degrees",
    "rank",
    "relative_manipulability",
    "rho_from_null_space",
    "rho_gradient",
    "robot_names",
    "search",
    "self_motion",
    "self_motions",
    "singular_mask",
    "structural_zeros",
    "struts_from_jacobian",
    "subsets",
    "synthesize_jacobian",
    "theory",
    "tradeoff",
    "view",
    "worst_case",
    "worst_case_batch",
]
