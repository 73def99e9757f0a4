"""fault-tolerance: locked-joint failure analysis, search and design for redundant robots.

The relative manipulability index rho = w(reduced J) / w(J) of Roberts, Yu and
Maciejewski (IEEE T-RO 2008) for every combination of failed joints, computed from the
principal minors of the null-space projector.
"""

from .analysis import (
    FailureLevel,
    Report,
    analyze,
    bound,
    manipulability,
    null_space,
    principal_minors,
    projector,
    relative_manipulability,
    rho_from_null_space,
    subsets,
    worst_case_batch,
)
from .errors import (
    ConfigurationError,
    DesignError,
    FaultToleranceError,
    FrameNotFound,
    InputError,
    JointNotFound,
    ModelError,
    NotRedundantError,
    SearchError,
    SingularConfigurationError,
    SourceNotFound,
    TableFormatError,
    ViewerError,
)
from .loaders import builtin_robots, load, robot_names
from .mechanism import Mechanism
from .viewer import ViewScene, view

__version__ = "0.1.0"

__all__ = [
    "ConfigurationError",
    "DesignError",
    "FailureLevel",
    "FaultToleranceError",
    "FrameNotFound",
    "InputError",
    "JointNotFound",
    "Mechanism",
    "ModelError",
    "NotRedundantError",
    "Report",
    "SearchError",
    "SingularConfigurationError",
    "SourceNotFound",
    "TableFormatError",
    "ViewScene",
    "ViewerError",
    "__version__",
    "analyze",
    "bound",
    "builtin_robots",
    "load",
    "manipulability",
    "null_space",
    "principal_minors",
    "projector",
    "relative_manipulability",
    "rho_from_null_space",
    "robot_names",
    "subsets",
    "view",
    "worst_case_batch",
]
