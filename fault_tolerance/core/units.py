"""Degrees and radians: converting the revolute joints of a configuration.

A configuration is in radians (revolute joints) and metres (prismatic joints). These
helpers convert the revolute entries from or to degrees and leave the others alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_mechanism


def revolute_mask(mech: Any) -> np.ndarray:
    """(n,) True for the revolute and continuous joints of a mechanism."""
    return np.array([t in ("revolute", "continuous") for t in mech.joint_types], dtype=bool)


def q_from_degrees(mech: Any, values: Any) -> np.ndarray:
    """The configuration (n,) in radians/metres from revolute values in degrees.

    Args:
        mech: the mechanism (its joint types).
        values: (n,) joint values: degrees for revolute joints, metres for prismatic ones.

    Raises:
        InputError: ``mech`` not a Mechanism (a robot name: load it with ``ft.load``).
        ConfigurationError: wrong length or non-finite values (see ``Mechanism.check_q``).
    """
    check_mechanism(mech, "q_from_degrees")
    q = mech.check_q(values).copy()
    rot = revolute_mask(mech)
    q[rot] = np.deg2rad(q[rot])
    return q


def q_to_degrees(mech: Any, q: Any) -> np.ndarray:
    """The configuration (n,) with its revolute entries converted from radians to degrees.

    Raises:
        InputError: ``mech`` not a Mechanism (a robot name: load it with ``ft.load``).
        ConfigurationError: wrong length or non-finite values (see ``Mechanism.check_q``).
    """
    check_mechanism(mech, "q_to_degrees")
    out = mech.check_q(q).copy()
    rot = revolute_mask(mech)
    out[rot] = np.rad2deg(out[rot])
    return out


__all__ = ["q_from_degrees", "q_to_degrees", "revolute_mask"]
