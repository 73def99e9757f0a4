"""The map's own numbers: :class:`MapSettings` (samples, K, seed, voxel, threshold).

The options a map shares with other commands are values of their own: the robot
(:class:`~fault_tolerance.robot.spec.RobotSpec`), the failure model
(:class:`~fault_tolerance.failures.model.FailureModel`), the dexterity floor
(:class:`~fault_tolerance.core.floor.DexterityFloor`) and the engine
(:class:`~fault_tolerance.engine.options.EngineOptions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_at_most, check_max_failures
from fault_tolerance.errors import InputError

__all__ = ["MAX_SAMPLES", "VOXEL", "MapSettings"]

#: Default voxel edge, metres.
VOXEL = 0.05
#: Most configurations of one map (stop 40's audit: with a time limit, which skips the work
#: estimate, --samples 1e20 overflowed the chunk range; counts are exact in floats below).
MAX_SAMPLES = 2**53


def _integer(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _number(name: str, value: Any) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise InputError(f"{name} must be a number, got {value!r}", parameter=name)
    return float(value)


@dataclass(frozen=True)
class MapSettings:
    """What a map samples and how it bins and summarizes the samples.

    Attributes:
        samples: configurations (>= 1).
        max_failures: K: statistics for f = 1..K failed joints (>= 1; <= n is checked
            against the robot).
        seed: the sampling seed (>= 0); chunk c depends on (seed, c) alone.
        voxel: voxel edge, metres (> 0).
        threshold: the workspace summary counts voxels whose best rho_1 is at least this
            fraction of the bound (9), in [0, 1].
    """

    samples: int = 100_000
    max_failures: int = 1
    seed: int = 0
    voxel: float = VOXEL
    threshold: float = 0.5

    def __post_init__(self) -> None:
        """Check the values (the messages name the parameters).

        Raises:
            InputError: a count that is not an integer in range (K: a whole number >= 1,
                2.0 taken as 2, as every entry point takes it), a size or fraction that is
                not a finite number in range.
            ProblemTooLarge: more than :data:`MAX_SAMPLES` samples.
        """
        if not _integer(self.samples) or self.samples < 1:
            raise InputError(f"samples must be an integer >= 1, got {self.samples!r}",
                             parameter="samples")
        check_at_most(self.samples, MAX_SAMPLES, "samples", "2^53, exact in the floats of "
                      "the statistics; at a microsecond each, 285 years")
        K = check_max_failures(self.max_failures, None)  # <= n: checked against the robot
        if not _integer(self.seed) or self.seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {self.seed!r}", parameter="seed")
        voxel, threshold = _number("voxel", self.voxel), _number("threshold", self.threshold)
        if not (np.isfinite(voxel) and voxel > 0):
            raise InputError(f"voxel must be a positive size in metres, got {self.voxel!r}")
        if not (np.isfinite(threshold) and 0 <= threshold <= 1):
            raise InputError(f"threshold must be a fraction of the bound in [0, 1], got "
                             f"{self.threshold!r}")
        for name, value in (("samples", int(self.samples)), ("max_failures", K),
                            ("seed", int(self.seed)),
                            ("voxel", voxel), ("threshold", threshold)):
            object.__setattr__(self, name, value)
