"""Locked-joint failure sets whose rho is 0 at every configuration (structural zeros).

rho_S(q)^2 = det(J_S' J_S'^T) / det(J J^T), J_S' the Jacobian without the columns of S.
The numerator is a trigonometric polynomial in the revolute angles (a polynomial in the
prismatic coordinates): an analytic function of q. It is either 0 everywhere (the kept
columns cannot span the task space at any configuration: a column that is always 0, such
as the last joint of an arm for the position of a point on its axis; three parallel
revolute axes for a point's position; the elbow of an S-R-S arm, which the self-motion
never moves) or 0 only on a set of measure zero. So the test is to evaluate rho_S at
:data:`SAMPLES` independent random regular configurations of the joint box:

* rho_S > 0 at one of them certifies that S is *not* structural (that configuration is the
  certificate);
* rho_S = 0 (below :data:`~fault_tolerance.core.numerics.ZERO_TOL`) at all of them means S
  is structurally zero, with probability 1 (a nonzero analytic function vanishes at a
  random point with probability 0). The result records the largest rho of a zero set seen
  (``certificate``, rounding: about 1e-8 or exactly 0) and the smallest "largest rho" of
  the other sets (``margin``), so the gap between the two is on record.

Every superset of a zero set is a zero set (removing columns cannot raise the rank), so
the result names the *minimal* zero sets of each level. Levels f > r are all zero (bound 0).
Used by ``map``, ``search`` and ``analyze`` (issue 25: sampled "critical joints" were noise,
and ``search ur5 --task position`` called f = 2, 3 "optimized" at rho = 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import comb

import numpy as np

from fault_tolerance.batch.kernel import singular_mask
from fault_tolerance.core.analysis import null_spaces_batch, rho_from_null_space
from fault_tolerance.core.numerics import ZERO_TOL
from fault_tolerance.core.schema import json_clean
from fault_tolerance.core.subsets import failable_subsets
from fault_tolerance.core.validate import (
    check_exclude,
    check_max_failures,
    check_mechanism,
    check_whole,
)
from fault_tolerance.errors import InputError, NotRedundantError, ProblemTooLarge
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.sampling.box import joint_box
from fault_tolerance.sampling.seeds import generator

__all__ = ["SAMPLES", "StructuralLevel", "StructuralZeros", "structural_zeros"]

#: Random configurations of the test (regular ones are kept).
SAMPLES = 24
#: Bytes the test's per-sample arrays may hold (see :func:`_check_sample_memory`).
SAMPLE_MEMORY = 2**30


@dataclass(frozen=True, eq=False)
class StructuralLevel:
    """The zero sets of one level f.

    Attributes:
        f: number of failed joints.
        zero: (Z, f) the f-subsets whose rho is 0 at every configuration (joint indices).
        total: the f-subsets tested (C(n, f), less those with a joint that cannot fail).
        minimal: the zero sets none of whose proper subsets is a zero set (joint indices).
    """

    f: int
    zero: np.ndarray
    total: int
    minimal: tuple[tuple[int, ...], ...]

    @property
    def every(self) -> bool:
        """Every f-subset is a zero set (f > r, or structurally)."""
        return len(self.zero) == self.total

    def to_dict(self, names: Sequence[str]) -> dict:
        """JSON-ready: counts and the minimal sets by joint name."""
        return {"f": self.f, "zero_sets": len(self.zero), "total": self.total,
                "every_set": self.every,
                "minimal": [[names[i] for i in s] for s in self.minimal]}


@dataclass(frozen=True, eq=False)
class StructuralZeros:
    """The structural zero sets of a mechanism, level by level.

    Attributes:
        joint_names: the joints.
        r: degree of redundancy.
        levels: one :class:`StructuralLevel` per f = 1..K.
        samples: regular configurations tested.
        certificate: the largest rho of a zero set at any tested configuration (0 to
            rounding; NaN when there is none).
        margin: the smallest, over the other sets, of their largest rho (how clearly
            they are not zero; NaN when there is none).
    """

    joint_names: tuple[str, ...]
    r: int
    levels: tuple[StructuralLevel, ...]
    samples: int
    certificate: float
    margin: float

    def level(self, f: int) -> StructuralLevel:
        """The level of f failures."""
        return self.levels[f - 1]

    def critical_joints(self) -> tuple[str, ...]:
        """Joints whose failure alone leaves rho = 0 at every configuration."""
        return tuple(self.joint_names[int(s[0])] for s in self.levels[0].zero) if \
            self.levels else ()

    def describe(self, f: int) -> str:
        """One sentence on level f ("" when it has no zero set)."""
        lvl = self.level(f)
        if not len(lvl.zero):
            return ""
        if f > self.r:
            return f"f = {f} > r = {self.r}: every set of {f} failed joints leaves rho = 0"
        sets = "; ".join(", ".join(self.joint_names[i] for i in s) for s in lvl.minimal[:6])
        more = f" and {len(lvl.minimal) - 6} more" if len(lvl.minimal) > 6 else ""
        whole = "every one" if lvl.every else f"{len(lvl.zero)} of {lvl.total}"
        return (f"f = {f}: {whole} of the {f}-joint failure sets leave rho = 0 at every "
                f"configuration (structural: the kept columns never span the task space); "
                f"minimal sets: {sets}{more}")

    def to_dict(self) -> dict:
        """JSON-ready (NaN ``certificate`` and ``margin`` as None: no set to measure)."""
        return json_clean({"samples": self.samples, "certificate": self.certificate,
                           "margin": self.margin,
                           "levels": [lvl.to_dict(self.joint_names) for lvl in self.levels]})


def _minimal(zero_by_level: list[np.ndarray]) -> list[tuple[tuple[int, ...], ...]]:
    """Per level, the zero sets that contain no zero set of a lower level."""
    found: list[frozenset[int]] = []
    out = []
    for zero in zero_by_level:
        mine = [tuple(int(i) for i in s) for s in zero
                if not any(z <= frozenset(s) for z in found)]
        out.append(tuple(mine))
        found += [frozenset(s) for s in mine]
    return out


def _no_regular_sample(mech: Mechanism, jacobians: np.ndarray) -> None:
    """Raise why no sampled (B, m, n) Jacobian is regular: the task, or too few samples.

    Raises:
        InputError: always: the task, when the Jacobian's rank is below m at every sample
            (the arm cannot move in some task direction: a planar arm and a 3-D task),
            else too few samples (``parameter`` "samples").
    """
    from fault_tolerance.robot.evaluate import singular_hint

    B, m = jacobians.shape[:2]
    finite = jacobians[np.isfinite(jacobians).all(axis=(1, 2))]
    rank = int(np.linalg.matrix_rank(finite).max()) if len(finite) else 0
    if rank < m:
        hint = singular_hint(mech, finite[0]) if len(finite) else ""
        raise InputError(
            f"{mech.name} is singular at every one of {B} sampled configurations with "
            f"task={mech.task!r} (the Jacobian's rank is at most {rank} < m = {m}): the arm "
            "cannot move in some direction of this task anywhere; "
            + (hint or "choose a task of fewer directions"))
    raise InputError(f"none of the {B} sampled configurations is regular: which failure "
                     f"sets are zero everywhere cannot be decided; use more samples (the "
                     f"structural test's, default {SAMPLES})", parameter="samples")


def _check_sample_memory(mech: Mechanism, max_failures: int, samples: int) -> None:
    """Refuse, before drawing them, more samples than :data:`SAMPLE_MEMORY` holds.

    Per configuration the test holds its joint values, frames, Jacobian, null space,
    projector and the rho of the largest level: about 8 (n + 16 (n + 1) + m n + n r + n^2
    + max C(n, f)) bytes.

    Raises:
        ProblemTooLarge: over the limit; names the memory, the limit and the most samples.
    """
    n, m, r = mech.n, mech.m, mech.r
    sets = max(comb(n, f) for f in range(1, max_failures + 1))
    per_sample = 8 * (n + 16 * (n + 1) + m * n + n * r + n * n + sets)
    fits = SAMPLE_MEMORY // per_sample
    if samples > fits:
        raise ProblemTooLarge(
            f"samples = {samples:,} would hold about {samples * per_sample / 2**30:,.3g} GiB "
            f"of configurations, Jacobians, null spaces and rho ({per_sample:,} bytes each), "
            f"more than the {SAMPLE_MEMORY / 2**30:g} GiB supported; use samples <= {fits:,}",
            count=samples, limit=fits, parameter="samples")


def structural_zeros(mech: Mechanism, max_failures: int, samples: int = SAMPLES,
                     exclude: tuple[int, ...] | None = None) -> StructuralZeros:
    """The failure sets of up to ``max_failures`` joints that are zero at every configuration.

    Only the sets without a joint of ``exclude`` (columns of joints that cannot fail;
    default the mechanism's :attr:`~fault_tolerance.Mechanism.cannot_fail_columns`) are
    tested and counted.

    The configurations are uniform in the joint box, drawn from the ``"pilot"`` stream
    (seed 0, a numpy generator: no scipy import in ``analyze``): the answer does not depend
    on a command's seed.

    Raises:
        NotRedundantError: n <= m (every failure set is zero).
        InputError: ``mech`` not a Mechanism, ``max_failures`` not in 1..n, ``samples``
            not a whole number >= 1, or an unknown or repeated joint in ``exclude`` (names
            or column indices).
        ProblemTooLarge: more ``samples`` than :data:`SAMPLE_MEMORY` holds.
    """
    check_mechanism(mech, "structural_zeros")
    n, r = mech.n, mech.r
    if r < 1:
        raise NotRedundantError(n, mech.m)
    K = check_max_failures(max_failures, n)
    samples = check_whole(samples, "samples", 1)
    _check_sample_memory(mech, K, samples)
    skip = tuple(mech.cannot_fail_columns) if exclude is None else check_exclude(
        exclude, mech.joint_names)
    qs = joint_box(mech).scale(generator(0, "pilot").random((samples, n)))
    every = mech.jacobians(qs)
    Js = every[~singular_mask(every)]
    if not len(Js):
        _no_regular_sample(mech, every)
    N = null_spaces_batch(Js) if len(Js) else np.zeros((0, n, max(r, 0)))
    zeros, cert, margin = [], 0.0, np.inf
    for f in range(1, K + 1):
        idx = failable_subsets(n, f, skip)[0]
        if f > r or not len(Js):
            zeros.append(idx)
            continue
        top = rho_from_null_space(N, f, idx).max(axis=0)  # (C,) largest rho of each set
        zero = top <= ZERO_TOL
        zeros.append(idx[zero])
        if zero.any():
            cert = max(cert, float(top[zero].max()))
        if (~zero).any():
            margin = min(margin, float(top[~zero].min()))
    levels = tuple(StructuralLevel(f, z, len(failable_subsets(n, f, skip)[0]), m) for f, z, m in
                   zip(range(1, K + 1), zeros, _minimal(zeros)))
    return StructuralZeros(tuple(mech.joint_names), r, levels, len(Js),
                           cert if any(len(z) for z in zeros[: max(min(K, r), 0)]) else
                           float("nan"), float(margin) if np.isfinite(margin) else float("nan"))
