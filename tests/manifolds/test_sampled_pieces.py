"""r >= 2: the pieces of a sampled component inside the joint limits stay apart.

Stop 37's audit: the walks that group the samples inside the limits could leave the limits'
box, so two pieces apart inside the limits were joined, their range reported across the gap
as certified, and the FTW engine (which reads these ranges) counted a cell as failure
tolerant that a lock of joint 2 at 0 cannot reach.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

import fault_tolerance as ft

X = np.array([0.4, -0.2, 0.1])


def _locked_reach(mech, joint: int, value: float, starts: int = 40) -> float:
    """Oracle: the least tip distance to X with ``joint`` held at ``value`` (bounded IK)."""
    free = [j for j in range(mech.n) if j != joint]
    lo, hi = mech.lower[free], mech.upper[free]
    rng = np.random.default_rng(0)

    def residual(z):
        q = np.empty(mech.n)
        q[free], q[joint] = z, value
        return mech.tip_positions(q[None])[0] - X

    best = np.inf
    for _ in range(starts):
        z0 = lo + rng.random(len(free)) * (hi - lo)
        best = min(best, float(np.linalg.norm(least_squares(residual, z0, bounds=(lo, hi)).fun)))
    return best


@pytest.mark.slow
def test_a_gap_inside_the_limits_is_not_bridged():
    mech = ft.load("panda").with_task("position")
    for seeds in (32, 64):  # 32 seeds joined the pieces before the fix
        sm = ft.self_motions(mech, X[None], limits="physical", seeds=seeds, seed=0)[0]
        ranges = sm.joint_range(1)
        assert len(ranges) == 2, ranges
        assert ranges[0].upper < -0.1 and ranges[1].lower > 0.1
    assert _locked_reach(mech, 1, 0.0) > 1e-3  # joint 2 locked at 0 cannot reach X
    assert _locked_reach(mech, 1, 0.4) < 1e-9  # inside the second range it can
