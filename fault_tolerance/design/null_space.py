"""Optimally fault-tolerant null spaces (Sections III and V of Roberts et al. 2008, and beyond).

A null-space matrix N (n, r) with orthonormal columns determines every relative manipulability
index (eq. 3). The design goal is lexicographic (Section V): first the best worst case for one
failure (equal row norms sqrt(r/n), the bound (9)), then, among those, the best worst case for
two failures, and so on up to K failures.

- r = 1: the null vector with equal magnitudes 1/sqrt(n) (Section III).
- r = 2: Theorem 5, rows on the half circle of radius sqrt(2/n) at angles pi k / n (eq. 24).
- K = 1, any r: a real harmonic frame (equal row norms, orthonormal columns).
- any r and K: a numerical lexicographic max-min over the Stiefel manifold (multi-start SLSQP
  with the worst case as an epigraph variable; rho values come from :mod:`..analysis`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fault_tolerance.batch.threads import single_threaded_blas
from fault_tolerance.core.analysis import bound, rho_from_null_space, rho_from_orthonormal
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.invariant import present
from fault_tolerance.core.minors import adjugate, principal_minors
from fault_tolerance.core.subsets import subsets
from fault_tolerance.core.validate import (
    check_max_failures,
    check_problem_size,
    check_seed,
    check_whole,
    real_array,
)
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import DesignError
from fault_tolerance.optimize.lexicographic import StartReport, maximize
from fault_tolerance.optimize.problem import Problem, SolverOptions

#: A candidate within this (relative, on rho^2) of the best value of a level stays a candidate.
KEEP_TOL = 1e-9
#: SLSQP iterations per start and level (default of :func:`numerical_null_space`).
MAX_ITER = 400
#: SLSQP tolerance on -t (merit units, ~1). SLSQP cannot meet a tolerance below the rounding
#: of the minors: at 1e-15 about a third of the solves ended on "Positive directional
#: derivative for linesearch" (status 8) at the optimum, in scipy 1.15 and 1.17 alike.
FTOL = 1e-12
#: SLSQP exit statuses of a settled level solve: converged, or the iteration limit (the end
#: is retracted onto the equal-norm frames, so its values are true rho either way).
SETTLED = (0, 9)


def check_integer(value: Any, parameter: str) -> None:
    """Refuse a count that is not a whole number: only an int or a numpy integer passes.

    :func:`fault_tolerance.core.validate.check_whole` without bounds (the design checks the
    ranges itself, with its own reasons).

    Raises:
        InputError: a bool, a float (even 7.0: the design's counts index arrays), a string,
            None or anything else ("``parameter`` must be a whole number, got ...").
    """
    check_whole(value, parameter, least=None)


def check_request(n: int, r: int, failures: Any) -> int:
    """Validate (n, r, K) for a null-space design; returns K as an int.

    K is checked as every entry point checks it (2.0 taken as 2), with K <= r: more
    failures than degrees of redundancy cannot be designed for.

    Raises:
        InputError: n or r not a whole number (an int or a numpy integer, not a bool), K
            not one.
        DesignError: r < 1, n <= r, K < 1 or K > r.
        ProblemTooLarge: more failure subsets than an analysis supports (the design's
            verification is one).
    """
    for name, value in (("n", n), ("r", r)):
        check_integer(value, name)
    check_max_failures(failures, None, error=DesignError)  # its type first, as before
    if r < 1:
        raise DesignError(
            f"the degree of redundancy r = n - m must be >= 1, got r = {r}; "
            "use more joints than the task dimension"
        )
    if n <= r:
        raise DesignError(f"n = {n} joints cannot have r = {r} degrees of redundancy (need n > r)")
    K = check_max_failures(failures, n, most=r, error=DesignError,
                           most_why=f"r = {r} degrees of redundancy: any {r + 1} failures "
                           "leave rho = 0, so no design tolerates them")
    # the m = n - r of the designed Jacobian: the same refusal (and limit) as its analysis
    check_problem_size(n, n - r, K)
    return K


def equal_null_vector(n: int) -> np.ndarray:
    """The r = 1 optimum: the null vector with all components 1/sqrt(n), shape (n, 1)."""
    return np.full((n, 1), 1.0 / np.sqrt(n))


def half_circle(n: int) -> np.ndarray:
    """Theorem 5 (eq. 24): row i is sqrt(2/n) [cos(pi (i-1)/n), sin(pi (i-1)/n)], shape (n, 2).

    Optimally fault tolerant for up to two failures: rho_i = sqrt(2/n), worst pair
    (2/n) sin(pi/n).
    """
    phi = np.pi * np.arange(n) / n
    return np.sqrt(2.0 / n) * np.column_stack([np.cos(phi), np.sin(phi)])


def harmonic_frame(n: int, r: int) -> np.ndarray:
    """A real harmonic frame: orthonormal columns, every row norm sqrt(r/n), shape (n, r).

    Columns sqrt(2/n) cos(2 pi j k/n), sqrt(2/n) sin(2 pi j k/n) for j = 1..floor(r/2), plus the
    constant column 1/sqrt(n) when r is odd. Optimal for one failure (bound (9) attained).
    """
    k = np.arange(n)
    cols = []
    if r % 2:
        cols.append(np.full(n, 1.0 / np.sqrt(n)))
    for j in range(1, r // 2 + 1):
        cols.append(np.sqrt(2.0 / n) * np.cos(2 * np.pi * j * k / n))
        cols.append(np.sqrt(2.0 / n) * np.sin(2 * np.pi * j * k / n))
    return np.column_stack(cols)


def icosahedral_frame() -> np.ndarray:
    """The six diagonals of the icosahedron as a null space, shape (6, 3).

    Rows sqrt(1/2) u_i with u_i the unit vectors along (0, +-1, phi) and their cyclic shifts
    (phi the golden ratio): equiangular lines (|u_i . u_j| = 1/sqrt(5)) forming a tight
    frame, so N has orthonormal columns and every pair of failures gives the bound
    sqrt(C(3, 2)/C(6, 2)) = 1/sqrt(5): equal fault tolerance to two failures for n = 6, m = 3.
    """
    phi = (1.0 + np.sqrt(5.0)) / 2.0
    base = np.array([[0.0, 1.0, phi], [0.0, -1.0, phi]])
    rows = np.vstack([np.roll(base, k, axis=1) for k in range(3)])
    return rows / np.linalg.norm(rows, axis=1, keepdims=True) / np.sqrt(2.0)


def level_values(N: np.ndarray, failures: int) -> tuple[float, ...]:
    """Worst-case rho for f = 1..failures of a null-space matrix (via :mod:`..analysis`)."""
    return tuple(float(rho_from_null_space(N, f).min()) for f in range(1, failures + 1))


def _polar(X: np.ndarray) -> np.ndarray:
    """The closest matrix with orthonormal columns (polar factor), shape of X (or a stack)."""
    u, _, vt = np.linalg.svd(X, full_matrices=False)
    return u @ vt


def equal_norm_frame(X: np.ndarray, iterations: int = 300) -> np.ndarray:
    """Alternate row normalization and the polar factor: a unit-norm tight frame near X.

    Args:
        X: (n, r) matrix, or a (B, n, r) stack (one frame per member, in one batched pass).
        iterations: alternations.

    Returns:
        The frame(s), shape of X: orthonormal columns, rows of norm sqrt(r / n).
    """
    n, r = X.shape[-2:]
    target = np.sqrt(r / n)
    N = _polar(X)
    for _ in range(iterations):
        norms = np.linalg.norm(N, axis=-1, keepdims=True)
        N = _polar(N * (target / np.maximum(norms, 1e-300)))
    return N


def equalize(X: np.ndarray, tol: float = 1e-15, iterations: int = 300) -> np.ndarray:
    """The polar factor of X (n, r), then row normalization and polar factors until equal.

    The retraction of the numerical design: an SLSQP end that stopped early (iteration
    limit, time limit) has orthonormal columns and equal row norms only approximately; its
    polar factor alone would leave level 1 below its optimum sqrt(r/n).

    Args:
        X: (n, r) matrix near an equal-norm tight frame.
        tol: stop when every row norm is within this of sqrt(r/n).
        iterations: at most this many alternations.

    Returns:
        (n, r) orthonormal columns with row norms sqrt(r/n) (to ``tol`` once converged).
    """
    n, r = X.shape
    target = np.sqrt(r / n)
    N = _polar(X)
    for _ in range(iterations):
        norms = np.linalg.norm(N, axis=1, keepdims=True)
        if np.max(np.abs(norms - target)) <= tol:
            break
        N = _polar(N * (target / np.maximum(norms, 1e-300)))
    return N


def minors_and_gradients(N: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """rho^2 = det(N_S N_S^T) for each subset S and its gradient with respect to N.

    Args:
        N: (n, r) matrix.
        idx: (C, f) subsets.

    Returns:
        values (C,) (:func:`fault_tolerance.core.minors.principal_minors`) and gradients
        (C, n, r).
    """
    n, r = N.shape
    C, f = idx.shape
    values = principal_minors(N @ N.T, f, idx)
    NS = N[idx]  # (C, f, r)
    G = NS @ np.swapaxes(NS, 1, 2)
    local = 2.0 * adjugate(G) @ NS  # d det / d N_S, (C, f, r)
    grad = np.zeros((C, n, r))
    rows = np.repeat(np.arange(C), f)
    np.add.at(grad, (rows, idx.ravel()), local.reshape(C * f, r))
    return values, grad


def abs_dets_and_gradients(N: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The values rho = |det N_S| of the r-subsets S (f = r) and their one-sided gradients.

    Unlike rho^2 = det^2, whose gradient vanishes where det N_S = 0, |det N_S| has the gradient
    sign(det) adj(N_S)^T (sign 1 at det = 0), which is nonzero unless N_S has rank < r - 1: the
    top level f = r can leave rho = 0.

    Args:
        N: (n, r) matrix.
        idx: (C, r) subsets.

    Returns:
        values (C,) and gradients (C, n, r).
    """
    n, r = N.shape
    C, f = idx.shape
    if f != r:
        raise DesignError(f"|det N_S| needs square blocks: subsets of size {f}, r = {r}")
    NS = N[idx]  # (C, r, r)
    det = np.linalg.det(NS)
    sign = np.where(det < 0, -1.0, 1.0)
    local = sign[:, None, None] * np.swapaxes(adjugate(NS), 1, 2)
    grad = np.zeros((C, n, r))
    rows = np.repeat(np.arange(C), f)
    np.add.at(grad, (rows, idx.ravel()), local.reshape(C * f, r))
    return np.abs(det), grad


@dataclass(frozen=True, eq=False)
class NullSpaceResult:
    """A lexicographic max-min null-space design.

    Attributes:
        matrix: (n, r) null-space matrix N (orthonormal columns).
        n: joints; r: degree of redundancy; failures: K, the levels designed.
        worst: (K,) worst-case rho per level f = 1..K.
        bounds: (K,) the bound (9) per level.
        method: "equal null vector", "theorem 5", "harmonic frame" or "numerical".
        seed: random seed of the multi-start (numerical method).
        starts: number of random starts (numerical method).
        start_values: (starts, K) worst-case rho per level for each start's final candidate,
            NaN where a start was dropped at an earlier level (numerical method).
        success: False when the optimizer did not converge for any start.
        message: how the result was obtained.
        timed_out: the deadline stopped the numerical search early (best found so far).
    """

    matrix: np.ndarray
    n: int
    r: int
    failures: int
    worst: np.ndarray
    bounds: np.ndarray
    method: str
    seed: int | None = None
    starts: int = 0
    start_values: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    success: bool = True
    message: str = ""
    timed_out: bool = False

    @property
    def gaps(self) -> np.ndarray:
        """The bound (9) minus the worst rho per level, shape (K,)."""
        return self.bounds - self.worst


class NullSpaceProblem(Problem):
    """The lexicographic max-min over (n, r) frames for the driver (:mod:`..optimize`).

    Variables x = vec(N) (n r,). Level k (f = k + 1 failures) has the value worst rho_f and
    the merit rho_S^2 / b_f^2 for every f-subset S; at the top level f = r it is rho_S / b_f
    with rho_S = |det N_S| instead (the gradient of rho^2 = det^2 vanishes at rho = 0, so an
    optimizer on rho^2 cannot leave a zero worst case there). The equality constraints keep
    the columns orthonormal and the first n - 1 row norms at sqrt(r/n) (so every row norm,
    and level 1 stays optimal: ``first_level`` is 1); every solve ends with the polar factor.
    The lower levels keep rho_g^2 / b_g^2 >= best^2 / b_g^2 - :data:`KEEP_TOL`.
    """

    first_level = 1

    def __init__(self, n: int, r: int, failures: int, maxiter: int = MAX_ITER):
        """The problem for n joints, redundancy r and K = ``failures`` levels."""
        self.n, self.r, self.failures = int(n), int(r), int(failures)
        self.options = SolverOptions(max_iter=int(maxiter), ftol=FTOL)
        self.idx = {f: subsets(n, f) for f in range(1, failures + 1)}
        self.bounds_ = {f: bound(n, r, f) for f in range(1, failures + 1)}

    @property
    def depth(self) -> int:
        """K, the levels."""
        return self.failures

    def _scale(self, f: int) -> float:
        """1 / b_f (top level) or 1 / b_f^2: the merit normalization of level f."""
        return 1.0 / max(self.bounds_[f] ** (1 if f == self.r else 2), 1e-300)

    def values(self, x: np.ndarray) -> tuple[float, ...]:
        """Worst-case rho per level f = 1..K."""
        return level_values(x.reshape(self.n, self.r), self.failures)

    def merit(self, x: np.ndarray, level: int) -> tuple[np.ndarray, np.ndarray]:
        """rho_S^2 / b^2 (rho_S / b at the top level) of every subset, gradients (C, n r)."""
        f = level + 1
        N, idx = x.reshape(self.n, self.r), self.idx[f]
        pieces = abs_dets_and_gradients if f == self.r else minors_and_gradients
        v, g = pieces(N, idx)
        return v * self._scale(f), g.reshape(len(idx), -1) * self._scale(f)

    def merit_values(self, x: np.ndarray, level: int) -> np.ndarray:
        """The values of :meth:`merit` without the gradients."""
        f = level + 1
        N, idx = x.reshape(self.n, self.r), self.idx[f]
        top = f == self.r
        values = np.abs(np.linalg.det(N[idx])) if top else principal_minors(N @ N.T, f, idx)
        return values * self._scale(f)

    def merit_floor(self, level: int, value: float) -> float:
        """(value / b_f)^2 - :data:`KEEP_TOL` (rho / b_f - KEEP_TOL at the top level)."""
        f = level + 1
        return (value if f == self.r else value**2) * self._scale(f) - KEEP_TOL

    def lower(self, level: int, value: float) -> float:
        """The rho whose square is :data:`KEEP_TOL` b_f^2 below ``value`` squared."""
        b2 = self.bounds_[level + 1] ** 2
        return float(np.sqrt(max(value**2 - KEEP_TOL * b2, 0.0)))

    def equality_values(self, x: np.ndarray) -> np.ndarray:
        """N^T N - I (upper triangle) and |N_i|^2 - r/n for i < n - 1."""
        n, r = self.n, self.r
        N = x.reshape(n, r)
        gram = N.T @ N - np.eye(r)
        return np.concatenate([gram[np.triu_indices(r)], np.sum(N**2, axis=1)[:-1] - r / n])

    def equality(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`equality_values` and their Jacobian (the frame constraints)."""
        n, r = self.n, self.r
        N = x.reshape(n, r)
        iu = np.triu_indices(r)
        J1 = np.zeros((len(iu[0]), n, r))
        # d(N^T N)_{ab} / dN_{ij} = delta_{ja} N_{ib} + delta_{jb} N_{ia}
        for c, (a, b) in enumerate(zip(*iu)):
            J1[c, :, a] += N[:, b]
            J1[c, :, b] += N[:, a]
        J2 = np.zeros((n - 1, n, r))
        J2[np.arange(n - 1), np.arange(n - 1), :] = 2 * N[:-1]
        return self.equality_values(x), np.concatenate([J1, J2]).reshape(-1, n * r)

    def retract(self, x: np.ndarray) -> np.ndarray:
        """Back onto the equal-norm frames (:func:`equalize`), so the values are true rho."""
        return equalize(x.reshape(self.n, self.r)).ravel()

    def feasible(self, x: np.ndarray) -> bool:
        """Level 1 (equal row norms) still optimal, to :data:`KEEP_TOL` on rho^2."""
        if not np.all(np.isfinite(x)):  # an optimizer's step gone astray: not feasible
            return False
        worst1 = float(rho_from_orthonormal(x.reshape(self.n, self.r), 1,
                                            subsets(self.n, 1)).min())
        return worst1 >= self.lower(0, self.bounds_[1])


@single_threaded_blas()
def numerical_null_space(
    n: int,
    r: int,
    failures: int,
    *,
    seed: int = 0,
    starts: int = 12,
    maxiter: int = MAX_ITER,
    progress: Progress | None = None,
    deadline: Deadline | None = None,
) -> NullSpaceResult:
    """Lexicographic max-min of the worst-case rho over (n, r) orthonormal matrices.

    Each random start is first made an equal-norm tight frame (optimal for one failure); then
    the multi-start driver (:func:`fault_tolerance.optimize.maximize` on a
    :class:`NullSpaceProblem`) refines it level by level, f = 2..K: level f maximizes the worst
    rho over f-subsets while the row norms stay equal and levels 2..f-1 stay within
    :data:`KEEP_TOL` of the values this start reached; a start below that line of the best
    result so far is not refined further, and the result is the lexicographic choice with
    the same tolerance.

    Args:
        n: joints.
        r: degree of redundancy.
        failures: K (1 <= K <= r).
        seed: seed of the random starts (the result is reproducible).
        starts: number of random starts.
        maxiter: SLSQP iterations per start and level.
        progress: called as ``progress(done, total, stage="null space", unit="runs")``
            after each start, counting its K - 1 level runs (total = starts (K - 1); a
            pruned start counts its skipped levels); starts the deadline skipped are not
            counted (:mod:`fault_tolerance.engine.progress`).
        deadline: past it the search stops with the best found so far (``timed_out``).

    Returns:
        A :class:`NullSpaceResult` (``start_values`` holds each start's level values).

    Raises:
        InputError: ``seed`` not a whole number >= 0 (None too: the result is reproducible).
    """
    failures = check_request(n, r, failures)
    seed = check_seed(seed)
    if starts < 1:
        raise DesignError(f"starts must be >= 1, got {starts}", parameter="starts")
    report = check_progress(progress)
    rng = np.random.default_rng(seed)
    frames = equal_norm_frame(rng.standard_normal((starts, n, r)))
    problem = NullSpaceProblem(n, r, failures, maxiter)
    levels = max(failures - 1, 0)

    def observe(start: StartReport) -> None:
        if levels:
            report(start.done * levels, starts * levels, stage="null space", unit="runs")

    run = maximize(problem, (N.ravel() for N in frames), deadline, observe)
    best = present(run.best, "every frame is acceptable")
    values = np.full((starts, failures), np.nan)
    values[: len(run.rows)] = run.rows
    for rec in run.records:  # levels above where a start was dropped were not optimized
        values[rec.start, max(rec.reached, 1):] = np.nan
    ok = failures == 1 or run.timed_out or all(s in SETTLED for s in best.statuses)
    return NullSpaceResult(
        matrix=best.x.reshape(n, r),
        n=n,
        r=r,
        failures=failures,
        worst=np.array(level_values(best.x.reshape(n, r), failures)),
        bounds=np.array([bound(n, r, f) for f in range(1, failures + 1)]),
        method="numerical",
        seed=seed,
        starts=starts,
        start_values=values,
        success=ok,
        message=(
            f"lexicographic max-min over the Stiefel manifold, {starts} starts (seed {seed})"
            + ("" if ok else "; SLSQP did not report convergence for the best start "
               f"(exit status {', '.join(map(str, best.statuses))})")
            + ("; time limit reached: the best found so far" if run.timed_out else "")
        ),
        timed_out=run.timed_out,
    )


def design_null_space(
    n: int,
    r: int,
    failures: int = 1,
    *,
    method: str = "auto",
    seed: int = 0,
    starts: int = 12,
    progress: Progress | None = None,
    deadline: Deadline | None = None,
) -> NullSpaceResult:
    """The optimal null space with the details of how it was found.

    Args:
        n: joints.
        r: degree of redundancy (n - m).
        failures: K, levels to optimize.
        method: "auto" (closed form when known: r = 1, r = 2 with K <= 2, K = 1; else
            numerical), "closed-form" (raise if none is known) or "numerical".
        seed: see :func:`numerical_null_space`.
        starts: see :func:`numerical_null_space`.
        progress: see :func:`numerical_null_space`.
        deadline: see :func:`numerical_null_space`.

    Raises:
        InputError: ``seed`` not a whole number >= 0 (checked for every method).
        DesignError: a bad request (K > r, K < 1, n <= r) or an unknown method.
    """
    failures = check_request(n, r, failures)
    seed = check_seed(seed)
    if method not in ("auto", "closed-form", "numerical"):
        raise DesignError(f"unknown method {method!r}; use auto, closed-form or numerical")
    if method == "numerical":
        return numerical_null_space(n, r, failures, seed=seed, starts=starts, progress=progress,
                                    deadline=deadline)
    if r == 1:
        N, how = equal_null_vector(n), "equal null vector"
    elif r == 2:
        N, how = half_circle(n), "theorem 5"
    elif failures == 1:
        N, how = harmonic_frame(n, r), "harmonic frame"
    elif method == "closed-form":
        raise DesignError(
            f"no closed form is known for r = {r} and {failures} failures; use method numerical"
        )
    else:
        return numerical_null_space(n, r, failures, seed=seed, starts=starts, progress=progress,
                                    deadline=deadline)
    bounds = np.array([bound(n, r, f) for f in range(1, failures + 1)])
    return NullSpaceResult(
        matrix=N,
        n=n,
        r=r,
        failures=failures,
        worst=np.array(level_values(N, failures)),
        bounds=bounds,
        method=how,
        message={
            "equal null vector": "r = 1: all null-vector components 1/sqrt(n) (Section III)",
            "theorem 5": "rows on the half circle at angles pi k/n (Theorem 5, eq. 24)",
            "harmonic frame": "real harmonic frame: equal row norms sqrt(r/n) (optimal for f = 1)",
        }[how],
    )


def given_null_space(N: np.ndarray, failures: int = 1) -> NullSpaceResult:
    """A user-supplied null space (any basis, shape (n, r)) as a :class:`NullSpaceResult`.

    The columns are orthonormalized (QR); the worst rho per level is that of the given space.

    Raises:
        InputError: complex or non-numeric entries.
        DesignError: not a finite 2-D array with n > r >= 1, rank-deficient columns, or a bad
            number of failures.
    """
    A = real_array(N, "the null space", "a numeric (n, r) null-space matrix")
    if A.ndim == 1:
        A = A[:, None]
    if A.ndim != 2 or A.shape[1] < 1 or not np.all(np.isfinite(A)):
        raise DesignError(
            f"the null space must be a finite (n, r) matrix with r >= 1, got shape {A.shape}"
        )
    n, r = A.shape
    failures = check_request(n, r, failures)
    s = np.linalg.svd(A, compute_uv=False)
    if s[-1] <= 1e-10 * s[0]:
        raise DesignError(
            f"the {r} null-space columns are linearly dependent (singular values "
            f"{', '.join(f'{v:.3g}' for v in s)}); give r independent columns"
        )
    Q, _ = np.linalg.qr(A)
    return NullSpaceResult(
        matrix=Q,
        n=n,
        r=r,
        failures=failures,
        worst=np.array(level_values(Q, failures)),
        bounds=np.array([bound(n, r, f) for f in range(1, failures + 1)]),
        method="given",
        message=f"given null space ({n} x {r}, columns orthonormalized)",
    )


def optimal_null_space(
    n: int,
    r: int,
    max_failures: int = 1,
    *,
    method: str = "auto",
    seed: int = 0,
    starts: int = 12,
) -> np.ndarray:
    """An optimally fault-tolerant null-space matrix N, shape (n, r).

    Lexicographically optimal for up to ``max_failures`` failures: closed form for r = 1 and
    r = 2 (Theorem 5) and for one failure, numerical otherwise (see :func:`design_null_space`).

    Example:
        >>> N = optimal_null_space(8, 2, max_failures=2)  # Theorem 5, eq. (25)
    """
    return design_null_space(n, r, max_failures, method=method, seed=seed,
                             starts=starts).matrix

