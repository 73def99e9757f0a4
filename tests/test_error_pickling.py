"""Every exception survives pickling (a Dask worker's error reaches the driver as itself)."""

from __future__ import annotations

import pickle

import pytest

from fault_tolerance import errors
from fault_tolerance.engine.cluster import EngineError, worker_import_error
from fault_tolerance.io.files import OutputError
from fault_tolerance.manifolds.reach import SingularTarget, UnreachableTarget
from fault_tolerance.paths.graph import DisconnectedPath
from fault_tolerance.paths.plan import PlanTimeout, UnreachableStation

UNREACHABLE = UnreachableTarget("0.9, 0, 0.5", 0.25, 64, index=3)

CASES = [
    errors.InputError("bad cell", parameter="cell"),
    errors.ProblemTooLarge("too many subsets", 10**9, 10**7, parameter="max_failures"),
    errors.SourceNotFound("pandaa", ["panda", "xarm7"]),
    errors.FrameNotFound("tool", ["panda_hand", "panda_link8"]),
    errors.JointNotFound("joint9", ["joint1", "joint2"]),
    errors.TableFormatError("arm.csv", "expected 4 columns", line=3),
    errors.ConfigurationError("expected 7 angles", ["j1", "j2"]),
    errors.SingularConfigurationError(5, 6, [1e-12, 0.3], hint="move joint 4"),
    errors.NotRedundantError(6, 6),
    errors.SearchError("unreachable pose"),
    UNREACHABLE,
    SingularTarget("0, 0, 1", 1e-9, 12, 64, index=1),
    UnreachableStation(4, UNREACHABLE),
    DisconnectedPath(2, 0.1, "the self-motions do not meet"),
    DisconnectedPath(0, 0.1, "none of its nodes is inside them", outside=True),
    PlanTimeout("stations", 30.0),
    OutputError("/no/such/dir/x.json", "no such directory", parameter="out"),
    EngineError("no scheduler at tcp://1.2.3.4:8786"),
    worker_import_error("tcp://1.2.3.4:8786", "ModuleNotFoundError: No module named 'x'"),
]


@pytest.mark.parametrize("error", CASES, ids=lambda e: type(e).__name__)
def test_an_error_pickles_to_itself(error: errors.FaultToleranceError) -> None:
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert str(back) == str(error)
    assert back.args == error.args
    assert vars(back) == vars(error)
    assert isinstance(back, errors.FaultToleranceError)


def test_an_error_raised_in_a_worker_keeps_its_data() -> None:
    back = pickle.loads(pickle.dumps(UnreachableStation(4, UNREACHABLE)))
    assert back.station == 4 and back.parameter == "path"
    assert str(UNREACHABLE) in str(back)
