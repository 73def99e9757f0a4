"""Jacobians with a prescribed null space whose columns are lines (Section II-B, eqs. 11, 26).

A spatial Jacobian column c_i = [d_i; m_i] (paper layout: direction first, moment second, as
the rows of J^T in eqs. (11) and (26) and of a Gough-Stewart inverse Jacobian M) is a line when
|d_i| = 1 and d_i . m_i = 0: the axis of a revolute joint, or a strut. Every 6 x n J with
J N = 0 is J = A U^T, where U (n, 6) is an orthonormal basis of the complement of N and A is an
invertible 6 x 6 matrix, so the singular values of J are those of A. The 2n line conditions on
the 36 entries of A leave 36 - 2n = 24 - 2r free parameters; J J^T = A A^T diagonal (an
orthogonal GSP) takes 15 more (9 - 2r left). Among the solutions the condition number is
minimized (multi-start: min-norm Newton onto the constraints, then SLSQP).

Permuting or sign-flipping the rows of N does not change what can be reached: J is feasible for
N if and only if J S P^T is feasible for P S N (S a diagonal of signs, P a permutation), with
the same condition number; so those operations are not searched here. For a serial arm the
column order matters for the geometry only (see :mod:`.realize`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.batch.threads import single_threaded_blas
from fault_tolerance.core.validate import check_seed, real_array
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import DesignError

#: Line and orthogonality conditions hold to this residual in a feasible Jacobian.
FEASIBLE_TOL = 1e-10
#: Below this condition number, Newton steps onto an isotropic J (cond 1) are tried.
ISOTROPIC_TRY = 1.1
#: A Jacobian with a larger condition number counts as singular (not a solution).
MAX_COND = 1e8


@dataclass(frozen=True, eq=False)
class Synthesis:
    """A synthesized Jacobian.

    Attributes:
        jacobian: (6, n) J with J N = 0; column i = [d_i; m_i] (direction; moment).
        condition_number: numpy cond(J) (unit directions, moments in the same length unit).
        orthogonal: whether J J^T is diagonal (requested and reached).
        null_space_residual: max |J N|.
        line_residual: max over columns of ||d_i| - 1| and |d_i . m_i|.
        starts: number of random starts; feasible: how many reached the constraints.
        seed: random seed.
        success: a feasible J was found.
        message: what happened (why it failed, if it did).
    """

    jacobian: np.ndarray
    condition_number: float
    orthogonal: bool
    null_space_residual: float
    line_residual: float
    starts: int
    feasible: int
    seed: int
    success: bool
    message: str


def complement_basis(N: np.ndarray) -> np.ndarray:
    """Orthonormal basis U (n, n - r) of the orthogonal complement of the columns of N (n, r)."""
    N = np.asarray(N, dtype=float)
    _n, r = N.shape
    if not np.all(np.isfinite(N)):
        raise DesignError("the null-space matrix has non-finite entries")
    u, s, _ = np.linalg.svd(N, full_matrices=True)
    rank = int(np.sum(s > 1e-9 * max(float(s.max(initial=0.0)), 1.0)))
    if rank < r:
        raise DesignError(f"the null-space matrix has rank {rank} < r = {r}; its columns "
                          "must be an orthonormal basis")
    return u[:, r:]


def line_residuals(J: np.ndarray) -> np.ndarray:
    """Residuals of the line conditions |d_i|^2 - 1 and d_i . m_i for a (6, n) J, shape (2n,)."""
    d, mo = J[:3], J[3:]
    return np.concatenate([np.sum(d * d, axis=0) - 1.0, np.sum(d * mo, axis=0)])


#: Off-diagonal entries of J J^T set to zero for an orthogonal J. Entry (2, 5) is left out:
#: (J J^T)_{03} + (J J^T)_{14} + (J J^T)_{25} = tr(D M^T) = sum_i d_i . m_i, which the line
#: conditions already make zero, so only 14 of the 15 conditions are independent.
ORTHO_PAIRS = tuple((i, j) for i in range(6) for j in range(i + 1, 6) if (i, j) != (2, 5))


def _residuals(A: np.ndarray, U: np.ndarray, orthogonal: bool) -> np.ndarray:
    res = line_residuals(A @ U.T)
    if orthogonal:
        S = A @ A.T
        res = np.concatenate([res, [S[i, j] for i, j in ORTHO_PAIRS]])
    return res


def _residual_jacobian(A: np.ndarray, U: np.ndarray, orthogonal: bool) -> np.ndarray:
    """Derivative of the residuals by vec(A) (row-major), shape (len(res), 36)."""
    n = U.shape[0]
    C = A @ U.T  # (6, n)
    rows = []
    # |d_i|^2: d/dA_{kl} = 2 d_{ik} u_{il} for k < 3
    g1 = np.zeros((n, 6, 6))
    g1[:, :3, :] = 2 * C[:3].T[:, :, None] * U[:, None, :]
    rows.append(g1.reshape(n, 36))
    # d_i . m_i: d/dA_{kl} = m_{ik} u_{il} (k < 3) + d_{i,k-3} u_{il} (k >= 3)
    g2 = np.zeros((n, 6, 6))
    g2[:, :3, :] = C[3:].T[:, :, None] * U[:, None, :]
    g2[:, 3:, :] = C[:3].T[:, :, None] * U[:, None, :]
    rows.append(g2.reshape(n, 36))
    if orthogonal:
        g3 = np.zeros((len(ORTHO_PAIRS), 6, 6))
        for c, (i, j) in enumerate(ORTHO_PAIRS):
            g3[c, i, :] += A[j]
            g3[c, j, :] += A[i]
        rows.append(g3.reshape(-1, 36))
    return np.vstack(rows)


def _project(A: np.ndarray, U: np.ndarray, orthogonal: bool, iterations: int = 60) -> np.ndarray:
    """Min-norm Newton steps onto the constraint set from A; returns the last iterate."""
    x = A.ravel().copy()
    for _ in range(iterations):
        res = _residuals(x.reshape(6, 6), U, orthogonal)
        if np.max(np.abs(res)) < 1e-14:
            break
        Jr = _residual_jacobian(x.reshape(6, 6), U, orthogonal)
        step, *_ = np.linalg.lstsq(Jr, res, rcond=None)
        x -= step
        if not np.all(np.isfinite(x)):
            break
    return x.reshape(6, 6)


def _epigraph(A0: np.ndarray, U: np.ndarray, orthogonal: bool, maxiter: int) -> np.ndarray:
    """SLSQP on (A, lo, hi): minimize hi - lo with lo <= log eig(A A^T) <= hi and the lines."""
    lam0 = np.linalg.eigvalsh(A0 @ A0.T)
    x0 = np.concatenate([A0.ravel(), [np.log(lam0.min()), np.log(lam0.max())]])

    def eq(x: np.ndarray) -> np.ndarray:
        return _residuals(x[:36].reshape(6, 6), U, orthogonal)

    def eq_jac(x: np.ndarray) -> np.ndarray:
        Jr = _residual_jacobian(x[:36].reshape(6, 6), U, orthogonal)
        return np.hstack([Jr, np.zeros((Jr.shape[0], 2))])

    def ineq(x: np.ndarray) -> np.ndarray:
        A = x[:36].reshape(6, 6)
        lam = np.log(np.maximum(np.linalg.eigvalsh(A @ A.T), 1e-300))
        return np.concatenate([lam - x[36], x[37] - lam])

    def ineq_jac(x: np.ndarray) -> np.ndarray:
        A = x[:36].reshape(6, 6)
        lam, V = np.linalg.eigh(A @ A.T)
        # d log(lam_k) / dA = 2 v_k v_k^T A / lam_k
        g = 2 * np.einsum("ik,jk,jl->kil", V, V, A).reshape(6, 36)
        g /= np.maximum(lam, 1e-300)[:, None]
        Jm = np.zeros((12, 38))
        Jm[:6, :36], Jm[6:, :36] = g, -g
        Jm[:6, 36], Jm[6:, 37] = -1.0, 1.0
        return Jm

    grad = np.zeros(38)
    grad[36], grad[37] = -1.0, 1.0
    from scipy.optimize import minimize  # lazy: import fault_tolerance stays light
    res = minimize(
        lambda x: x[37] - x[36],
        x0,
        jac=lambda x: grad,
        method="SLSQP",
        constraints=[
            {"type": "eq", "fun": eq, "jac": eq_jac},
            {"type": "ineq", "fun": ineq, "jac": ineq_jac},
        ],
        options={"maxiter": maxiter, "ftol": 1e-15},
    )
    x = res.x if np.all(np.isfinite(res.x)) else x0
    return x[:36].reshape(6, 6)


def _isotropic_residuals(x: np.ndarray, U: np.ndarray) -> np.ndarray:
    A = x.reshape(6, 6)
    n = U.shape[0]
    G = A @ A.T - (n / 3.0) * np.eye(6)
    return np.concatenate([line_residuals(A @ U.T), G[np.triu_indices(6)]])


def _isotropic_jacobian(x: np.ndarray, U: np.ndarray) -> np.ndarray:
    A = x.reshape(6, 6)
    iu = np.triu_indices(6)
    g = np.zeros((len(iu[0]), 6, 6))
    for c, (i, j) in enumerate(zip(*iu)):
        g[c, i, :] += A[j]
        g[c, j, :] += A[i]
    return np.vstack([_residual_jacobian(A, U, False), g.reshape(-1, 36)])


def _isotropic_polish(A: np.ndarray, U: np.ndarray) -> np.ndarray | None:
    """Newton steps onto J J^T = (n/3) I (cond 1; trace of D D^T is n) from a near-isotropic A."""
    x = A.ravel().copy()
    for _ in range(30):
        res = _isotropic_residuals(x, U)
        if np.max(np.abs(res)) < 1e-14:
            return x.reshape(6, 6)
        step, *_ = np.linalg.lstsq(_isotropic_jacobian(x, U), res, rcond=None)
        x -= step
    return x.reshape(6, 6) if np.max(np.abs(_isotropic_residuals(x, U))) < 1e-12 else None


def _minimize_condition(
    A0: np.ndarray, U: np.ndarray, orthogonal: bool, maxiter: int = 300
) -> np.ndarray:
    """Minimize cond(A U^T) subject to the line (and orthogonality) conditions from A0.

    An epigraph SLSQP on the log-eigenvalues of A A^T; a near-isotropic result
    (cond < ISOTROPIC_TRY) is then polished onto J J^T = (n/3) I when Newton reaches it.
    """
    A = _epigraph(A0, U, orthogonal, maxiter)
    if np.linalg.cond(A) < ISOTROPIC_TRY:
        iso = _isotropic_polish(A, U)
        if iso is not None:
            return iso
    return A


def _quality(A: np.ndarray, U: np.ndarray, orthogonal: bool) -> tuple[float, float]:
    """(max constraint residual, cond) of A."""
    res = _residuals(A, U, orthogonal)
    scale = max(1.0, float(np.max(np.abs(A @ A.T))))
    viol = float(np.max(np.abs(res[: 2 * U.shape[0]])))
    if not np.linalg.cond(A) < MAX_COND:
        viol = max(viol, np.inf)  # a singular A satisfies the lines but is no Jacobian
    if orthogonal:
        off = A @ A.T - np.diag(np.diag(A @ A.T))
        viol = max(viol, float(np.max(np.abs(off))) / scale)
    return viol, float(np.linalg.cond(A))


@single_threaded_blas()
def synthesize(
    N: np.ndarray,
    *,
    orthogonal: bool = False,
    seed: int = 0,
    starts: int = 8,
    progress: Progress | None = None,
) -> Synthesis:
    """Find a 6 x n Jacobian with null space N whose columns are lines, of minimal cond.

    Args:
        N: (n, r) null-space matrix (orthonormal columns; r = n - 6).
        orthogonal: require J J^T diagonal (an orthogonal Gough-Stewart platform, as in the
            paper's eqs. 11 and 26).
        seed: random seed of the starts.
        starts: number of random starts.
        progress: called as ``progress(done, starts, stage="jacobian", unit="starts")``
            after each start (:mod:`fault_tolerance.engine.progress`).

    Returns:
        A :class:`Synthesis`; ``success`` is False (with the reason in ``message``) when no
        start reached the constraints.

    Raises:
        InputError: N with complex or non-numeric entries, or ``seed`` not a whole number
            >= 0.
        DesignError: N is not (n, n - 6) with n >= 7 and full column rank, or starts < 1.
    """
    seed = check_seed(seed)
    Nq, U = _checked_null_space(N, starts)
    n, r = Nq.shape
    report = check_progress(progress)
    rng = np.random.default_rng(seed)
    best: tuple[float, np.ndarray] | None = None
    feasible = 0
    closest = np.inf
    for k in range(starts):
        Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
        A0 = (np.sqrt(2.0 * n / 6.0) * np.exp(0.3 * rng.standard_normal(6)))[:, None] * Q
        found, near = _refine_start(A0, U, orthogonal)
        closest = min(closest, near)
        feasible += bool(found)
        for cond, A in found:
            if best is None or cond < best[0]:
                best = (cond, A)
        report(k + 1, starts, stage="jacobian", unit="starts")
    if best is None:
        return _infeasible(n, r, orthogonal, starts, seed, closest)
    cond, A = best
    J = A @ U.T
    return Synthesis(
        jacobian=J,
        condition_number=float(np.linalg.cond(J)),
        orthogonal=bool(orthogonal),
        null_space_residual=float(np.max(np.abs(J @ Nq))),
        line_residual=float(np.max(np.abs(line_residuals(J)))),
        starts=starts,
        feasible=feasible,
        seed=seed,
        success=True,
        message=f"{feasible} of {starts} starts feasible; best cond {cond:.6f}",
    )


def _checked_null_space(N: Any, starts: int) -> tuple[np.ndarray, np.ndarray]:
    """(Nq, U): N orthonormalized (n, r) and its (n, 6) orthonormal complement.

    Raises:
        InputError: complex or non-numeric entries.
        DesignError: N is not (n, n - 6) and of full column rank, or starts < 1.
    """
    N = real_array(N, "the null-space matrix", "a real (n, n - 6) null-space matrix")
    if N.ndim != 2:
        raise DesignError(f"the null-space matrix must be 2-D (n, r), got shape {N.shape}")
    n, r = N.shape
    if n - r != 6:
        raise DesignError(
            f"a spatial Jacobian has 6 rows: the null space must be (n, n - 6), got ({n}, {r})"
        )
    if starts < 1:
        raise DesignError(f"the number of starts must be >= 1, got {starts}")
    complement_basis(N)  # checks the rank of N
    Nq, _ = np.linalg.qr(N)
    return Nq, complement_basis(Nq)


def _refine_start(A0: np.ndarray, U: np.ndarray, orthogonal: bool
                  ) -> tuple[list[tuple[float, np.ndarray]], float]:
    """The feasible (cond, A) reached from one start, and the smallest residual seen.

    An isotropic J (J J^T = (n/3) I) is orthogonal too, and the unconstrained search reaches
    it more easily: it is tried first, and kept for ``orthogonal`` only if isotropic.
    """
    found = []
    closest = np.inf
    for constrained in ((False, True) if orthogonal else (False,)):
        A = _project(A0, U, constrained)
        viol, _ = _quality(A, U, constrained)
        closest = min(closest, float(np.max(np.abs(_residuals(A, U, constrained)))))
        if not viol < 1e-8:
            continue
        A = _project(_minimize_condition(A, U, constrained), U, constrained, iterations=20)
        viol, cond = _quality(A, U, orthogonal)
        if viol < FEASIBLE_TOL and np.isfinite(cond):
            found.append((cond, A))
    return found, closest


def _infeasible(n: int, r: int, orthogonal: bool, starts: int, seed: int,
                closest: float) -> Synthesis:
    """The unsuccessful :class:`Synthesis`, with the dimension count in its message."""
    kind = "orthogonal " if orthogonal else ""
    dof = (10 if orthogonal else 24) - 2 * r
    return Synthesis(
        jacobian=np.full((6, n), np.nan),
        condition_number=float("nan"),
        orthogonal=orthogonal,
        null_space_residual=float("nan"),
        line_residual=float(closest),
        starts=starts,
        feasible=0,
        seed=seed,
        success=False,
        message=(
            f"no full-rank {kind}Jacobian with lines as columns found for this null space in "
            f"{starts} starts (the constraints were met only by singular matrices, or not "
            f"at all: smallest residual {closest:.2e}); the dimension count "
            f"leaves {dof} free parameters" + (" (10 - 2r)" if orthogonal else " (24 - 2r)")
            + (" (negative: no solution is expected in general)" if dof < 0 else "")
            + ("" if orthogonal or dof < 0 else
               f", {dof - 7} after the 7-dimensional gauge of rigid motions and the length "
               "unit (17 - 2r)" + (": a generic null space is not realizable"
                                   if dof - 7 < 0 else ""))
        ),
    )


def synthesize_jacobian(
    N: np.ndarray, *, orthogonal: bool = False, seed: int = 0, starts: int = 8
) -> np.ndarray:
    """A (6, n) Jacobian with null space N, columns lines [d_i; m_i], minimal condition number.

    See :func:`synthesize`.

    Raises:
        InputError: N with complex or non-numeric entries, or ``seed`` not a whole number
            >= 0.
        DesignError: bad N, or no feasible Jacobian found (the message says why).
    """
    result = synthesize(N, orthogonal=orthogonal, seed=seed, starts=starts)
    if not result.success:
        raise DesignError(result.message)
    return result.jacobian
