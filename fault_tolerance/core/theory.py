"""What the theory of Roberts et al. (2008) says about a design request, before any search.

For n joints, task dimension m (6 for a spatial arm) and up to K failures:

- the bounds (9) and (10) per f: worst <= sqrt(C(r, f) / C(n, f)) <= best;
- whether equal fault tolerance (eq. 13: every rho equal to the bound) is possible: always for
  f = 1 (equal row norms of N); for f >= 3 only when m = 1 (Theorem 3); for f = 2 and r = 2
  only when m = 1 (Theorem 2); for f = 2 and r >= 3, the projector P_N must have the form (16),
  which requires the integer q = (1 - 2a)/b of eqs. (20)-(22) (q^2 = (m - r)^2 (n - 1)/(r m))
  and the parity n1 = (q + n)/2 of eq. (20); for m = 6 this leaves r in {6, 10}, which
  Theorem 4 removes (r = 10: the paper omits the proof; the null space exists, and every line
  Jacobian with it found numerically is singular, see docs/theory.md). Beyond the paper:
  n = 6, m = 3 is decided by the icosahedral frame (possible) and, for all-revolute planar
  arms, by a vector a with a . u_i = +-1 (impossible);
- the dimension count of Section II-B: 24 - 2r free parameters for a spatial Jacobian with a
  prescribed null space (the paper's count), of which 7 are a gauge (the rigid motions of the
  lines and the length unit), so 17 - 2r are effective: a generic null space is realizable
  only for r <= 8 (special ones go further); 9 - 2r if it must also be orthogonal (the paper's
  count; one of the 15 orthogonality conditions is implied by the line conditions, since
  (J J^T)_{14} + (J J^T)_{25} + (J J^T)_{36} = sum_i d_i . m_i, so 10 - 2r are independent),
  generalized to m(m - c) - c r with c conditions per column;
- the speed ratio rho^(1/m) per level (the paper's speed retained, Section VI: the
  geometric mean over the task directions).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import isqrt

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.schema import document, level_dict
from fault_tolerance.core.validate import check_max_failures, short_int
from fault_tolerance.errors import DesignError, InputError, ProblemTooLarge

#: Conditions per Jacobian column by task: a spatial line (|d| = 1, d . m = 0), a planar
#: revolute column (unit angular part), a unit rotation axis, an unconstrained position column.
COLUMN_CONDITIONS = {
    "spatial": 2, "planar": 1, "orientation": 1, "position": 0, "planar-position": 0,
}
TASK_DIMENSION = {
    "spatial": 6, "planar": 3, "orientation": 3, "position": 3, "planar-position": 2,
}
#: Dimension of the gauge group acting on the Jacobians with a prescribed null space without
#: changing the mechanism's shape: rigid motions of the lines (6) and the length unit (1) for a
#: spatial arm; planar motions (3) and the unit for a planar arm; rotations (3) for the
#: orientation task; rotations (3) and the unit for the position task; the in-plane rotation
#: and the unit for the planar position task.
GAUGE_DIMENSION = {
    "spatial": 7, "planar": 4, "orientation": 3, "position": 4, "planar-position": 2,
}
#: The verdicts of :func:`equal_fault_tolerance` as words.
VERDICTS = {True: "possible", False: "impossible", None: "open"}


@dataclass(frozen=True)
class Integrality:
    """The necessary conditions of eqs. (20)-(22) for equal fault tolerance to two failures.

    Attributes:
        q_squared: q^2 = (m - r)^2 (n - 1) / (r m) as an exact fraction.
        q: q when it is an integer, else None, with the sign of eq. (22) (b < 0 there:
            q = (r - m) sqrt((n - 1)/(r m)), so q = -2 at n = 9, m = 6 as in Section IV;
            the sign of b is a choice, so parity does not depend on it).
        integer: q is an integer (eq. 22).
        parity: q + n is even, so that n1 = (q + n)/2 is an integer (the parity argument).
    """

    q_squared: Fraction
    q: int | None
    integer: bool
    parity: bool

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "q_squared": float(self.q_squared),
            "q": self.q,
            "integer": self.integer,
            "parity": self.parity,
        }


def integrality(n: int, m: int) -> Integrality:
    """Check eqs. (20)-(22): q = (1 - 2a)/b with a = r/n, b = -sqrt(r (n - r)/(n - 1))/n.

    For m = 6 this is q = (r - 6) sqrt((r + 5)/(6 r)) (eq. 22), an integer only for
    r = 1, 3, 6, 10; r = 3 gives q = -2, of the wrong parity.
    """
    _check_request(n, m, None, None)
    r = n - m
    q2 = Fraction((m - r) ** 2 * (n - 1), r * m)
    q = None
    if q2.denominator == 1:
        root = isqrt(q2.numerator)
        if root * root == q2.numerator:
            q = root if r >= m else -root  # the sign of (r - m), eq. (22)
    return Integrality(
        q_squared=q2, q=q, integer=q is not None, parity=q is not None and (q + n) % 2 == 0
    )


#: The column kind of a task dimension no named task has (m = 1, 4, 5, 7, ...): columns
#: anywhere in R^m, no condition on them; the gauge is the rotations of R^m and the unit.
UNCONSTRAINED = "unconstrained"


def default_task(m: int) -> str:
    """The task assumed for a task dimension m.

    Spatial (6), position (3), planar position (2), else :data:`UNCONSTRAINED` columns in R^m.
    """
    return {6: "spatial", 3: "position", 2: "planar-position"}.get(m, UNCONSTRAINED)


def gauge_dimension(kind: str, m: int) -> int:
    """The gauge dimension of a column kind in R^m (:data:`GAUGE_DIMENSION`).

    m (m - 1) / 2 + 1 (the rotations of R^m and the unit) for :data:`UNCONSTRAINED` columns.
    """
    if kind == UNCONSTRAINED:
        return m * (m - 1) // 2 + 1
    return GAUGE_DIMENSION[kind]


def equal_fault_tolerance(
    n: int, m: int, f: int, task: str | None = None
) -> tuple[bool | None, str]:
    """Whether some (m, n) Jacobian can be equally fault tolerant to f failures (eq. 13).

    Args:
        n: joints.
        m: task dimension.
        f: number of failures.
        task: the kind of Jacobian columns (see :data:`COLUMN_CONDITIONS`); it matters only for
            n = 6, m = 3, where a planar all-revolute arm cannot do what a null space can.

    Returns:
        (possible, reason): True, False, or None when neither the paper's theorems nor the
        checks past the paper decide it (the reason names the theorem or argument).

    Raises:
        InputError: n, m or f not a whole number, or f > n (more failures than joints).
        DesignError: n <= m, m < 1, f < 1 or an unknown task.
    """
    f = _check_request(n, m, f, task, parameter="f")
    r = n - m
    kind = task or default_task(m)
    if f > r:
        return False, f"f = {f} > r = {r}: every rho is 0 (full motion is lost)"
    if f == 1:
        return True, "equal row norms sqrt(r/n) of N exist for every r < n (Section III)"
    if m == 1:
        return True, "m = 1: J = [+-a ... +-a] is equally fault tolerant to every f <= r " \
            "(Theorems 2, 3)"
    if f >= 3:
        return False, "Theorem 3: equal fault tolerance to f >= 3 failures needs m = 1"
    if r == 2:
        return False, "Theorem 2: with r = 2, equal fault tolerance to two failures needs " \
            "n = 3, m = 1"
    check = integrality(n, m)
    if not check.integer:
        return False, f"eqs. (20)-(22): q^2 = {check.q_squared} is not the square of an integer"
    if not check.parity:
        return False, f"parity (Section IV): q = {check.q} and n = {n} differ in parity, " \
            "so n1 = (q + n)/2 is not an integer"
    if m == 6 and r == 6:
        return False, "Theorem 4: the row structure of N^T gives a non-integer count (n3 = 5/2)"
    if m == 6 and r == 10:
        return False, (
            "Theorem 4 (the paper omits the r = 10 proof, and its row-structure argument "
            "cannot work: the Clebsch-graph frame gives a 16 x 10 N with every pair rho = "
            "sqrt(3/8), the bound); the statement holds numerically: every line Jacobian "
            "with that null space has its moments in the row space of its directions, "
            "rank [D; M] = 3, so J is singular (docs/theory.md)"
        )
    if n == 6 and m == 3:
        if kind == "planar":
            return False, (
                "n = 6, m = 3, planar revolute arm: the yaw row of J is all +-1, so a . u_i = "
                "+-1 for the six unit equiangular lines u_i of the row space; then their parts "
                "normal to a are six vectors in a plane at mutual angles arccos(0.1708): "
                "impossible (docs/theory.md)"
            )
        return True, (
            "n = 6, m = 3: the six diagonals of the icosahedron are equiangular lines, a "
            "tight frame whose null space has every pair at the bound (docs/theory.md)"
        )
    return None, (
        f"open: integrality (|q| = {check.q}) and parity hold; it is "
        f"possible exactly when the rows of N form a real equiangular tight frame of {n} "
        f"vectors in R^{r} realizable in this task"
    )


@dataclass(frozen=True)
class TheoryLevel:
    """What the theory says about f failures.

    Attributes:
        f: number of failed joints.
        bound: sqrt(C(r, f) / C(n, f)): upper bound (9) on the worst rho and lower bound (10)
            on the best rho.
        equal_possible: equal fault tolerance to f failures is possible (None: open).
        reason: the theorem or argument behind ``equal_possible``.
        optimum: the proven lexicographic optimum of the worst rho, or None when not known
            (f = 1: the bound; r = 2, f = 2: (2/n) sin(pi/n), Theorem 5; equal fault tolerance
            possible: the bound).
        speed_bound: bound^(1/m), the speed ratio at the bound (Section VI's speed retained).
        speed_optimum: optimum^(1/m) (None when the optimum is unknown).
    """

    f: int
    bound: float
    equal_possible: bool | None
    reason: str
    optimum: float | None
    speed_bound: float
    speed_optimum: float | None

    @property
    def verdict(self) -> str:
        """``"possible"``, ``"impossible"`` or ``"open"`` (equal fault tolerance, eq. 13)."""
        return VERDICTS[self.equal_possible]

    def to_dict(self) -> dict:
        """JSON-ready level (:func:`~fault_tolerance.core.schema.level_dict`).

        ``worst`` is the proven optimal worst rho (None when unknown), ``worst_joints`` is
        None (no subset is meant), ``gap`` = bound - worst (None when unknown).
        """
        return level_dict(
            self.f, self.optimum, None, self.bound, verdict=self.verdict,
            equal_possible=self.equal_possible, reason=self.reason, optimum=self.optimum,
            speed_bound=self.speed_bound, speed_optimum=self.speed_optimum,
        )


@dataclass(frozen=True)
class TheoryReport:
    """The theory checks of a design request (n joints, task dimension m, K failures).

    Attributes:
        n, m, r: joints, task dimension, degree of redundancy.
        task: the task kind used for the dimension count.
        levels: one :class:`TheoryLevel` per f = 1..K.
        free_parameters: m (m - c) - c r (24 - 2r for a spatial arm, Section II-B: the
            paper's count).
        gauge: dimension of the group that changes the Jacobian but not the mechanism's shape
            (7 for a spatial arm: rigid motions and the length unit).
        free_parameters_effective: ``free_parameters - gauge`` (17 - 2r for a spatial arm): a
            generic null space is realizable only when it is >= 0 (r <= 8 for m = 6).
        free_parameters_orthogonal: the paper's count with J J^T diagonal too, minus
            m (m - 1)/2 (9 - 2r for a spatial arm).
        free_parameters_orthogonal_independent: the same counting only independent
            conditions (10 - 2r for a spatial arm; equal to the paper's count otherwise).
        integrality: eqs. (20)-(22) for two failures (None when r < 3 or m = 1).
        warnings: messages for negative counts and impossible requests.
    """

    n: int
    m: int
    r: int
    task: str
    levels: tuple[TheoryLevel, ...]
    free_parameters: int
    free_parameters_orthogonal: int
    free_parameters_orthogonal_independent: int
    integrality: Integrality | None
    warnings: tuple[str, ...]
    gauge: int = 0
    free_parameters_effective: int = 0

    def level(self, f: int) -> TheoryLevel:
        """The :class:`TheoryLevel` of f failures."""
        for lvl in self.levels:
            if lvl.f == f:
                return lvl
        raise DesignError(f"no theory level f = {f}; the report covers f = 1..{len(self.levels)}")

    def to_document(self) -> dict:
        """The ``theory --json`` document: the levels under ``failures``, with ``max_failures``."""
        body = self.to_dict()
        levels = body.pop("levels")
        return document("theory", {**body, "max_failures": len(levels), "failures": levels})

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the levels under ``levels``)."""
        return {
            "n": self.n,
            "m": self.m,
            "r": self.r,
            "task": self.task,
            "levels": [lvl.to_dict() for lvl in self.levels],
            "free_parameters": self.free_parameters,
            "free_parameters_paper": self.free_parameters,
            "gauge": self.gauge,
            "free_parameters_effective": self.free_parameters_effective,
            "free_parameters_orthogonal": self.free_parameters_orthogonal,
            "free_parameters_orthogonal_independent": self.free_parameters_orthogonal_independent,
            "integrality": None if self.integrality is None else self.integrality.to_dict(),
            "warnings": list(self.warnings),
        }

    def summary(self) -> list[str]:
        """Human-readable lines."""
        out = [
            f"n = {self.n}, m = {self.m}, r = {self.r} ({self.task}): {self.free_parameters} "
            f"free parameters for a Jacobian with a prescribed null space ("
            + ("the paper's count, Section II-B" if self.task == "spatial" else
               "Section II-B's count generalized")
            + f"), {self.free_parameters_effective} effective after the "
            f"{self.gauge}-dimensional gauge (rigid motions and the length unit); "
            f"{self.free_parameters_orthogonal_independent} if also orthogonal"
            + (f" (the paper's count: {self.free_parameters_orthogonal})" if self.task ==
               "spatial" else "")
        ]
        for lvl in self.levels:
            opt = "unknown" if lvl.optimum is None else f"{lvl.optimum:.4f}"
            eq = lvl.verdict
            out.append(
                f"f = {lvl.f}: bound {lvl.bound:.4f}, optimum {opt}, equal fault tolerance "
                f"{eq} ({lvl.reason})"
            )
        return out + [f"warning: {w}" for w in self.warnings]


def dimension_count(n: int, m: int = 6, task: str | None = None) -> tuple[int, int, int]:
    """Section II-B: free parameters of a Jacobian with a prescribed null space.

    Returns:
        (free, orthogonal (the paper's count), orthogonal with independent conditions only).
        Spatial: (24 - 2r, 9 - 2r, 10 - 2r).
    """
    kind = task or default_task(m)
    c = COLUMN_CONDITIONS.get(kind, 0)
    r = n - m
    free = m * (m - c) - c * r
    ortho = free - m * (m - 1) // 2
    implied = 1 if c == 2 else 0  # tr(D M^T) = sum_i d_i . m_i for line columns
    return free, ortho, ortho + implied


def effective_count(n: int, m: int = 6, task: str | None = None) -> tuple[int, int]:
    """(gauge, effective free parameters): the count of Section II-B minus the gauge.

    The paper's 24 - 2r counts Jacobians; rigid motions of the lines and a change of the
    length unit (7 parameters) map a line Jacobian with null space N to another one of the same
    shape, so 17 - 2r parameters are left to satisfy design constraints (r <= 8 generically).
    """
    kind = task or default_task(m)
    gauge = gauge_dimension(kind, m)
    return gauge, dimension_count(n, m, kind)[0] - gauge


#: Up to this many joints the bounds are exact ratios of binomial coefficients (math.comb);
#: past it C(n, f) has thousands of digits (C(100000, 50000) has 30,101) and the bounds come
#: from a sum of log1p terms instead (relative error ~1e-13).
EXACT_BOUND_JOINTS = 1000

#: The most levels one theory report holds (each is a dataclass and an output line).
MAX_LEVELS = 100_000


def level_bounds(n: int, r: int, max_failures: int) -> np.ndarray:
    """Bound (9) sqrt(C(r, f) / C(n, f)) for f = 1..K, shape (K,), in O(K) operations.

    C(r, f) / C(n, f) = prod_{i < f} (r - i) / (n - i) = exp(sum_{i < f} log1p(-m / (n - i)))
    with m = n - r: every term is accurate to a rounding error, so the bound keeps ~13 digits
    for any n, where the exact ratio of binomials costs milliseconds per level once n is large.
    Levels f > r are 0.
    """
    K = int(max_failures)
    if n <= EXACT_BOUND_JOINTS:
        return np.array([bound(n, r, f) for f in range(1, K + 1)], dtype=float)
    m = n - r
    i = np.arange(min(K, r), dtype=float)
    logs = np.cumsum(np.log1p(-m / (n - i)))
    out = np.zeros(K)
    out[: len(logs)] = np.exp(0.5 * logs)
    return out


def optimum(
    n: int, m: int, f: int, task: str | None = None, level_bound: float | None = None
) -> float | None:
    """The proven optimal worst rho of level f in the lexicographic sense, or None if unknown.

    ``level_bound`` is bound (9) for this level when the caller has it (:func:`level_bounds`).
    """
    r = n - m
    if f > r:
        return 0.0
    b = bound(n, r, f) if level_bound is None else float(level_bound)
    if f == 1:
        return b
    possible, _ = equal_fault_tolerance(n, m, f, task)
    if possible:
        return b
    if r == 2 and f == 2:
        return float(2.0 / n * np.sin(np.pi / n))
    return None


#: Largest n and m (integers are exact as floats up to 2^53; 1e300 overflowed a division).
MAX_JOINTS = 2**53


def theory(
    n: int, m: int = 6, max_failures: int | None = None, task: str | None = None
) -> TheoryReport:
    """The theory checks of Sections II-VI for n joints, task dimension m and K failures.

    Args:
        n: number of joints.
        m: task dimension (6: spatial).
        max_failures: K (default min(r, 3)); levels f = 1..K are reported.
        task: "spatial", "planar", "orientation", "position" or "planar-position" for the
            dimension count and the n = 6, m = 3 verdict (default: spatial when m = 6,
            planar-position when m = 2, else position, i.e. unconstrained columns).

    Raises:
        InputError: n, m or K not a whole number, or K > n (more failures than joints).
        DesignError: n <= m, m < 1, K < 1 or an unknown task.
    """
    K = _check_request(n, m, max_failures, task)
    r = n - m
    levels = tuple(_theory_level(n, m, f, b, task)
                   for f, b in zip(range(1, K + 1), level_bounds(n, r, K)))
    free, ortho, ortho_ind = dimension_count(n, m, task)
    gauge, effective = effective_count(n, m, task)
    check = integrality(n, m) if (r >= 3 and m > 1) else None
    return TheoryReport(
        n=n,
        m=m,
        r=r,
        task=task or default_task(m),
        levels=levels,
        free_parameters=free,
        free_parameters_orthogonal=ortho,
        free_parameters_orthogonal_independent=ortho_ind,
        integrality=check,
        warnings=_count_warnings(free, ortho, ortho_ind, gauge, effective, r, K),
        gauge=gauge,
        free_parameters_effective=effective,
    )


def _check_request(n: int, m: int, max_failures: int | None, task: str | None,
                   parameter: str = "max_failures") -> int:
    """K (default min(r, 3)) after n, m, the task and K are checked.

    Raises:
        InputError: n or m not a whole number (an int or a numpy integer, not a bool), K
            not one (2.0 is taken as 2, as every entry point takes it).
        DesignError: n <= m, m < 1, K < 1, K > n (more failures than joints) or an
            unknown task.
        ProblemTooLarge: more than :data:`MAX_LEVELS` levels.
    """
    for name, value in (("n", n), ("m", m)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise InputError(f"n and m must be integers, got n = {n!r}, m = {m!r}",
                             parameter=name)
    if max_failures is not None:  # its type first, as before n <= m is looked at
        check_max_failures(max_failures, None, parameter, error=DesignError)
    if m < 1:
        raise DesignError(f"the task dimension must be >= 1, got m = {m}")
    if n > MAX_JOINTS or m > MAX_JOINTS:
        raise DesignError(f"n and m must be at most 2^53 = {MAX_JOINTS:,} (the bounds use n "
                          f"and r as floats, exact up to there), got n = {short_int(n)}, "
                          f"m = {short_int(m)}")
    if n <= m:
        raise DesignError(
            f"n = {n} joints are not redundant for a task of dimension m = {m}; need n >= {m + 1}"
        )
    if task is not None and task not in COLUMN_CONDITIONS:
        raise DesignError(f"unknown task {task!r}; use {', '.join(COLUMN_CONDITIONS)}")
    if task is not None and TASK_DIMENSION[task] != m:
        raise DesignError(f"task {task!r} has dimension {TASK_DIMENSION[task]}, not m = {m}")
    r = n - m
    K = min(r, 3) if max_failures is None else check_max_failures(
        max_failures, n, parameter, error=DesignError)  # K <= n: no more failures than joints
    if K > MAX_LEVELS:
        raise ProblemTooLarge(
            f"max_failures = {K} asks for {K} levels, one report line each; the limit is "
            f"{MAX_LEVELS} (levels past r = {r} are all 0)",
            count=K, limit=MAX_LEVELS, parameter="max_failures",
        )
    return K


def _theory_level(n: int, m: int, f: int, b: float, task: str | None) -> TheoryLevel:
    """Level f: the bound b, whether equal fault tolerance is possible, the optimum."""
    possible, reason = equal_fault_tolerance(n, m, f, task)
    opt = optimum(n, m, f, task, level_bound=b)
    return TheoryLevel(
        f=f,
        bound=float(b),
        equal_possible=possible,
        reason=reason,
        optimum=opt,
        speed_bound=float(b ** (1.0 / m)),
        speed_optimum=None if opt is None else float(opt ** (1.0 / m)),
    )


def _count_warnings(free: int, ortho: int, ortho_ind: int, gauge: int, effective: int,
                    r: int, K: int) -> tuple[str, ...]:
    """Warnings on negative dimension counts and on K > r."""
    warnings = []
    if free < 0:
        warnings.append(
            f"the dimension count is negative ({free}): a Jacobian with a prescribed null space "
            "is not expected to exist in general"
        )
    elif effective < 0:
        warnings.append(
            f"the effective dimension count is negative ({free} - {gauge} gauge = {effective}): "
            "a generic null space is not expected to be realizable (the paper's count "
            f"{free} ignores the gauge); special null spaces can be (a harmonic frame at "
            "n = 15, m = 6)"
        )
    if ortho_ind < 0:
        warnings.append(
            f"the orthogonal dimension count is negative ({ortho_ind}; the paper: {ortho}): an "
            "orthogonal Jacobian with this null space is not expected to exist in general"
        )
    if r < K:
        warnings.append(f"K = {K} > r = {r}: any {r + 1} failures lose full motion")
    return tuple(warnings)


def spatial_integrality_candidates(r_max: int = 200) -> list[int]:
    """The r <= r_max for which q of eq. (22) (m = 6) is an integer: [1, 3, 6, 10]."""
    return [r for r in range(1, r_max + 1) if integrality(r + 6, 6).integer]

