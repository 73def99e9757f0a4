"""fault-tolerance: locked-joint failure analysis, search and design for redundant robots.

The relative manipulability index rho = w(reduced J) / w(J) of Roberts, Yu and
Maciejewski (IEEE T-RO 2008) for every combination of failed joints, computed from the
principal minors of the null-space projector.

``__all__`` is the public API, one line per name in docs/api.md (tests/test_public_api.py
keeps the two equal); the option values and the building blocks are imported from their
modules.
"""

from fault_tolerance._version import __version__
from fault_tolerance.batch.kernel import WorstCase, singular_mask, worst_case_batch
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
from fault_tolerance.failures import (
    FailureReport,
    FreeLevel,
    ProbabilityReport,
    analyze_failures,
    free_swinging_jacobian,
    free_swinging_rho,
)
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
from fault_tolerance.paths import PathPlan, TaskPath, arc_path, line_path, plan_path
from fault_tolerance.ranking import RankResult, rank
from fault_tolerance.robot.evaluate import analyze_mechanism
from fault_tolerance.robot.gradients import rho_gradient
from fault_tolerance.robot.loaders import load, robot_names
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.viewer import ViewScene, view
from fault_tolerance.workspaces import FTWResult, ftw

__all__ = [
    "BestLevel",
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
    "struts_from_jacobian",
    "subsets",
    "synthesize_jacobian",
    "theory",
    "tradeoff",
    "view",
    "worst_case",
    "worst_case_batch",
]
