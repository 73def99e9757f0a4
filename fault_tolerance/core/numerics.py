"""The numerical constants of rho and the one rule that turns principal minors into rho.

rho^2 of a failed set F is the principal minor det(P_N[F, F]) of the null-space projector
(eqs. 3-5 of Roberts et al. 2008), in [0, 1] in exact arithmetic. Computed minors carry
rounding of about f * machine epsilon, so an exact zero comes out as +-1e-16 and a
projector's 1 as 1 + 1e-16. :func:`rho_from_minors` is the rule every locked-joint rho
path applies (the analysis, the batch kernel, its reference, the null-space design):
minors below :data:`MINOR_EPS` are 0, the rest at most 1, then the square root, so that
rho is either exactly 0 or at least :data:`ZERO_TOL`.

The optimizers (the configuration search) differentiate rho^2 and take its log, so they
see :func:`smooth_squares` instead: the same values in [0, 1], with the noise below
MINOR_EPS kept, so that the value stays continuous where the gradient is taken. Every
value that is reported goes through :func:`rho_from_minors` (or :func:`clip_squares`).
"""

from __future__ import annotations

import numpy as np

#: Relative rank tolerance: singular values below RANK_RTOL * s_max count as zero.
RANK_RTOL = 1e-9
#: Default absolute tolerance on rho for "equally fault tolerant" (eq. 13). Generous enough
#: for the paper's tables, which are printed with three decimals.
EQUAL_TOL = 1e-3
#: Principal minors (rho^2) below this are set to 0: for f >= 2 they are at the level of
#: the rounding of an exact zero (the minors of a projector are computed to about f *
#: machine epsilon, with cancellation); for f = 1, rho_i^2 = |N_i|^2 has no cancellation
#: and is accurate far below, but the one threshold is kept for every f, so that a reported
#: 0 means the same at every level: rho < ZERO_TOL, less than 1e-7 of w(J) left.
MINOR_EPS = 1e-14
#: rho below this counts as zero (a critical joint or subset): sqrt(MINOR_EPS).
ZERO_TOL = 1e-7
#: Above this condition number of the row-equilibrated J (rows scaled to unit norm, the
#: matrix the rank test reads), rho, w and sigma_min lose digits: their relative error
#: grows as about 1e-16 times it, up to about 1e-7 just inside RANK_RTOL (1 / 1e9).
#: ``analyze`` warns above it (:attr:`fault_tolerance.Report.condition`).
ILL_CONDITIONED = 1e6

#: Subsets whose rho is within this of the worst tie with it (rounding: rho of different
#: minors of one Jacobian differs by a few 1e-16 where the exact values are equal); the
#: worst case names the first of them in lexicographic order and counts them.
TIE_TOL = 1e-12


def clip_squares(squares: np.ndarray, bounded: bool = True) -> np.ndarray:
    """rho^2 from computed values: below :data:`MINOR_EPS` 0, and at most 1 if ``bounded``.

    Args:
        squares: rho^2 values of any shape (principal minors, or the free-swinging
            det(J_free J_free^T) / det(J J^T), which is not bounded by 1: ``bounded=False``).
        bounded: clip at 1 (the locked-joint rho^2 are minors of a projector).

    Returns:
        A new array of the same shape. NaN stays NaN.
    """
    kept = np.minimum(squares, 1.0) if bounded else squares
    return np.where(squares < MINOR_EPS, 0.0, kept)


def rho_from_minors(minors: np.ndarray) -> np.ndarray:
    """The rho of principal minors of P_N: sqrt of :func:`clip_squares` (any shape).

    The clip is monotone, so the minimum of the minors gives the minimum rho.
    """
    return np.sqrt(clip_squares(minors))


def smooth_squares(minors: np.ndarray) -> np.ndarray:
    """rho^2 for an optimizer: the minors clipped to [0, 1] only (any shape).

    Not :func:`clip_squares`: setting the values below :data:`MINOR_EPS` to 0 would make
    rho^2 jump where its gradient (Jacobi's formula) is not 0, and log(rho^2) (the
    post-failure objective) jump to -inf.
    """
    return np.clip(minors, 0.0, 1.0)


def first_worst(rho: np.ndarray, axis: int = -1) -> np.ndarray:
    """The index of the worst along ``axis``: the first value within :data:`TIE_TOL` of the min.

    The rule :class:`fault_tolerance.core.levels.FailureLevel` names its worst subset by, so
    a tie that rounding breaks (rho equal in exact arithmetic, a few 1e-16 apart) names the
    same joints in every command. ``rho``: any shape without NaN along ``axis``; returns
    its shape without ``axis`` (int64).
    """
    low = np.min(rho, axis=axis, keepdims=True)
    return np.argmax(rho <= low + TIE_TOL, axis=axis)


__all__ = ["EQUAL_TOL", "MINOR_EPS", "RANK_RTOL", "TIE_TOL", "ZERO_TOL", "clip_squares",
           "first_worst", "rho_from_minors", "smooth_squares"]
