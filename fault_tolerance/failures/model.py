"""The failure model: how a joint fails (locked, free-swinging, either) and how likely it is.

:class:`FailureMode` is the one spelling of the three modes; ``FailureMode.parse`` turns a
user's string into one (with the error message the CLI and the library give for a bad one),
and its properties say which worst cases a mode takes (``locked``: the locked-joint rho;
``free``: the free-swinging rho; both for :attr:`FailureMode.BOTH`).

:class:`FailureModel` is the option value that map, analyze, search and rank share: the mode,
the per-joint failure probabilities of a mission, the threshold rho_min of the keep
probability and the joints that cannot fail, checked once (:meth:`FailureModel.check`
against a mechanism).

Joints that cannot fail (``cannot_fail``: a joint with a brake, or one assumed reliable) take
no part in any failed set: every worst case, mean and count is over the failed sets without
them. A command applies them by passing :meth:`FailureModel.cannot_fail_columns` as
``exclude`` to the kernel (:func:`fault_tolerance.robot.worst_case.worst_case`,
:func:`fault_tolerance.core.analysis.analyze`, the search's evaluator).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_exclude, check_failable, real_array
from fault_tolerance.errors import InputError
from fault_tolerance.failures.probabilities import (
    default_thresholds,
    single_failure_weights,
)
from fault_tolerance.failures.structural import PILOT, structural_free_critical
from fault_tolerance.sampling.points import pilot_points

__all__ = ["FailureMode", "FailureModel"]


class FailureMode(str, Enum):
    """How a failed joint behaves.

    Members compare equal to their strings (``FailureMode.FREE == "free"``), so results and
    JSON keep the plain names.
    """

    LOCKED = "locked"
    FREE = "free"
    BOTH = "both"

    def __str__(self) -> str:
        """The plain name (``"locked"``, ``"free"``, ``"both"``)."""
        return self.value

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The valid spellings, in order: ``("locked", "free", "both")``."""
        return tuple(mode.value for mode in cls)

    @classmethod
    def parse(cls, value: str | FailureMode, parameter: str = "failure_mode") -> FailureMode:
        """The mode named by ``value``.

        Raises:
            InputError: not one of :meth:`names` (the message lists them).
        """
        try:
            return cls(value)
        except (TypeError, ValueError):
            raise InputError(f"unknown failure mode {value!r}; valid: {', '.join(cls.names())}",
                             parameter=parameter) from None

    @property
    def locked(self) -> bool:
        """The worst case includes locked-joint failures (locked, both)."""
        return self is not FailureMode.FREE

    @property
    def free(self) -> bool:
        """The worst case includes free-swinging failures (free, both)."""
        return self is not FailureMode.LOCKED


@dataclass(frozen=True)
class FailureModel:
    """How joints fail over a mission: the mode, the failure probabilities, the threshold.

    Attributes:
        mode: the :class:`FailureMode` of every failed joint.
        probabilities: (n,) independent per-joint failure probabilities in [0, 1], or None.
        rho_min: the threshold of the probability of keeping rho >= rho_min: one number,
            one per level f = 1..K, or None for
            :data:`~fault_tolerance.failures.probabilities.RHO_MIN_FRACTION` x the bound (9)
            of each level.
        cannot_fail: names of the joints that cannot fail (a brake, a joint assumed
            reliable), in the order given; their failure probability must be 0.
    """

    mode: FailureMode = FailureMode.LOCKED
    probabilities: tuple[float, ...] | None = None
    rho_min: float | tuple[float, ...] | None = None
    cannot_fail: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Parse the mode and the numbers (:meth:`check` checks them against a robot)."""
        object.__setattr__(self, "mode", FailureMode.parse(self.mode))
        if self.probabilities is not None:
            p = real_array(self.probabilities, "failure probabilities",
                           "failure probabilities: numbers in [0, 1]",
                           parameter="probabilities").reshape(-1)
            object.__setattr__(self, "probabilities", tuple(float(v) for v in p))
        if self.rho_min is not None:
            object.__setattr__(self, "rho_min", _threshold(self.rho_min))
        object.__setattr__(self, "cannot_fail", _names(self.cannot_fail))

    @classmethod
    def of(cls, failure_mode: str | FailureMode = FailureMode.LOCKED, probabilities: Any = None,
           rho_min: Any = None, exclude_failures: Any = None) -> FailureModel:
        """The model of the keyword arguments (``exclude_failures``: ``cannot_fail``).

        Raises:
            InputError: an unknown mode, probabilities outside [0, 1], a bad threshold, a
                joint list that is not names.
        """
        return cls(failure_mode, probabilities, rho_min,  # type: ignore[arg-type]
                   () if exclude_failures is None else exclude_failures)

    @property
    def extended(self) -> bool:
        """True when the model goes beyond the paper's locked joints with equal chances."""
        return self.mode is not FailureMode.LOCKED or self.probabilities is not None

    def cannot_fail_columns(self, mech: Any) -> tuple[int, ...]:
        """The sorted column indices of :attr:`cannot_fail` in ``mech`` (``exclude`` of the kernel).

        Raises:
            InputError: a name that is not one of the analyzed joints, or every joint.
        """
        if not self.cannot_fail:
            return ()
        return check_exclude(self.cannot_fail, mech.joint_names, parameter="exclude_failures")

    def apply(self, mech: Any) -> Any:
        """The mechanism whose joints :attr:`cannot_fail` cannot fail (itself when none).

        What a command that evaluates worst cases on a mechanism calls first
        (:meth:`~fault_tolerance.robot.mechanism.Mechanism.with_cannot_fail`): every worst
        case of :func:`~fault_tolerance.robot.worst_case.worst_case`,
        :func:`~fault_tolerance.robot.evaluate.analyze_mechanism` and the search then leaves
        them out. Joints the mechanism already excludes stay excluded.

        Raises:
            InputError: a name that is not one of the analyzed joints, or every joint.
        """
        if not self.cannot_fail:
            return mech
        self.cannot_fail_columns(mech)
        return mech.with_cannot_fail(tuple(dict.fromkeys((*mech.cannot_fail,
                                                          *self.cannot_fail))))

    def check(self, mech: Any, max_failures: int | None = None) -> FailureModel:
        """Check the model against a mechanism before any work; returns itself.

        ``max_failures``: the levels the command evaluates (K may not exceed the joints
        that can fail).

        Raises:
            ModelError: mode free or both on a source without link inertias.
            InputError: not one probability per joint, P(exactly one failure) = 0, an
                unknown joint that cannot fail, a joint that cannot fail with a failure
                probability > 0, or more failures than joints that can fail.
        """
        cannot = self.cannot_fail_columns(mech)
        if max_failures is not None:
            check_failable(int(max_failures), mech.n, cannot, parameter="max_failures")
        if self.mode.free:
            mech.mass_matrix(mech.q0)  # ModelError for sources without inertias
        if self.probabilities is not None:
            single_failure_weights(self.probabilities, mech.n, mech.joint_names)
            _check_reliable(self.probabilities, cannot, mech.joint_names)
        return self

    def thresholds(self, mech: Any, max_failures: int) -> tuple[float, ...]:
        """rho_min(f) for f = 1..K of a mechanism (the given one(s), or the default)."""
        return default_thresholds(mech, int(max_failures), self.rho_min)

    def excluded(self, mech: Any, space: Any, seed: int = 0) -> tuple[int, ...]:
        """The joints left out of the free-swinging worst case (none in mode locked).

        Those whose free-swinging rho is 0 at every configuration of the deterministic
        pilot sample of ``space`` (:mod:`fault_tolerance.failures.structural`).
        """
        if not self.mode.free:
            return ()
        return structural_free_critical(mech, pilot_points(space, PILOT, int(seed)))


def _names(joints: Any) -> tuple[str, ...]:
    """A list of joint names as a tuple of strings (a string is one name)."""
    if isinstance(joints, str):
        joints = [joints]
    try:
        names = tuple(joints)
    except TypeError:
        names = (joints,)
    if not all(isinstance(j, str) and j for j in names):
        raise InputError(f"exclude_failures takes joint names, got {joints!r}",
                         parameter="exclude_failures")
    return names


def _check_reliable(probabilities: Any, cannot: tuple[int, ...], names: Any) -> None:
    """A joint that cannot fail has failure probability 0."""
    bad = [i for i in cannot if probabilities[i] != 0]
    if bad:
        listed = ", ".join(f"{names[i]} ({probabilities[i]:g})" for i in bad)
        raise InputError(f"a joint that cannot fail has failure probability 0; given for "
                         f"{listed}: set it to 0 or let the joint fail",
                         parameter="exclude_failures")


def _threshold(rho_min: Any) -> float | tuple[float, ...]:
    """rho_min as one float or a tuple of floats, each finite and >= 0."""
    try:
        values = np.asarray(rho_min, dtype=float)
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if values.ndim > 1 or not np.all(np.isfinite(values) & (values >= 0)):
        raise InputError(f"rho_min must be finite and >= 0, got {rho_min!r}",
                         parameter="rho_min")
    return float(values) if values.ndim == 0 else tuple(float(v) for v in values)
