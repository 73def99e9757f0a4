"""The candidate robots of one optimal Jacobian: column orders, sign patterns, equivalences.

Permuting the columns of a line Jacobian J (6, n) or flipping their signs keeps its null space
up to a signed permutation of rows, so every local property at the design point (rho of every
subset) is kept; the serial arms that realize the reordered columns are different robots.

Which candidates are distinct robots (joints revolute, sampled within +-pi):

- **Sign patterns never give a distinct robot.** Flipping column i reverses the direction of
  joint i's axis; turning by q about -d is turning by -q about d, so the arm with signs S
  reaches at q exactly the pose the unsigned arm reaches at S q, with Jacobian J(S q) S.
  w(J), sigma_min(J) and every rho are the same at corresponding samples, and the map
  q -> S q preserves the sampling box [-pi, pi]^n and its uniform measure: all 2^(n-1)
  patterns (2^n, the global flip included) are one robot. With ``signs=True`` they are
  generated and, with ``dedupe=True``, removed as equivalent.
- **Column orders are distinct robots in general**, except when the line set has a symmetry:
  two ordered line sets whose Gram matrices (below) agree are congruent (a rigid motion, up to
  the orientation of all lines, maps one onto the other), hence the same arm.
- **Mirror images** (a reflection of the whole arm; moment Gram matrix negated) have the same
  measures at q -> -q and are merged too.
- **Reversed orders are different robots**, kept: the reversed arm's forward kinematics is the
  inverse of the original's (up to constant transforms and q -> -reversed(q)), so w(J) and every
  rho have the same distribution, but sigma_min, which depends on where the tip is, differs.

The Gram matrices of the oriented lines (d_i, m_i) in arm order are
A_ij = d_i . d_j and K_ij = d_i . m_j + d_j . m_i (the reciprocal product, Klein form). They
determine the ordered lines up to a rigid motion and a global orientation flip when the
columns span R^6 (the linear map taking one line set to the other preserves both forms, hence
is a rigid motion acting on Plucker coordinates). The dedupe key is (A, K) brought to a
canonical sign pattern (S A S, S K S) and mirror sign (K or -K), rounded; candidates with
equal keys are provably equivalent, the first one (lowest index) is kept. The rounding makes
the dedupe conservative: an equivalence lost to rounding keeps both, never merges two
different robots beyond the tolerance.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from fault_tolerance.core.validate import real_array
from fault_tolerance.design.realize import lines_from_jacobian
from fault_tolerance.errors import InputError, ProblemTooLarge
from fault_tolerance.sampling.seeds import generator

#: Relative tolerance of the Gram-matrix equivalence key.
KEY_DECIMALS = 7
#: Upper limit on the number of candidates generated at once (memory of the order table).
MAX_CANDIDATES = 5_000_000


@dataclass(frozen=True, eq=False)
class CandidateSet:
    """The candidate robots: column orders and column signs of one Jacobian.

    Attributes:
        orders: (C, n) int, orders[c, k] = the (0-based) column of J realized by joint k + 1.
        signs: (C, n) +-1, signs[c, j] multiplies column j of J before ordering.
        generated: number of candidates generated before removing equivalent ones.
        duplicates: (C,) number of generated candidates merged into each kept one.
        twins: (C,) the candidate that is provably the reversed arm of each (the same w and
            rho distributions, see the module docstring), -1 when it is not a candidate;
            a candidate congruent to its own reversal is its own twin.
    """

    orders: np.ndarray
    signs: np.ndarray
    generated: int
    duplicates: np.ndarray
    twins: np.ndarray | None = None

    def __len__(self) -> int:
        """Number of (distinct) candidates."""
        return int(self.orders.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.orders.shape[1])


#: What ``orders`` may be, for the messages.
ORDERS_FORMS = "'all', a number of orders or a (C, n) array of 0-based column orders"


def explicit_orders(n: int, orders: Any) -> np.ndarray:
    """An explicit (C, n) array of 0-based column orders, checked, as int64.

    Raises:
        InputError: not a (C, n) array with C >= 1, values that are not whole column
            indices, or a row that is not a permutation of 0..n-1 (the first one named).
    """
    arr = real_array(orders, "orders", f"orders as a (C, {n}) array of 0-based column orders")
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != n:
        raise InputError(f"orders must be {ORDERS_FORMS.replace('(C, n)', f'(C, {n})')} "
                         f"with C >= 1, got an array of shape {arr.shape}", parameter="orders")
    whole = np.isfinite(arr) & (arr == np.round(arr))
    if not whole.all():
        row = int(np.flatnonzero(~whole.all(axis=1))[0])
        raise InputError(f"each order must be whole column indices 0..{n - 1}, got "
                         f"{arr[row].tolist()} (row {row})", parameter="orders")
    ints = arr.astype(np.int64)
    bad = np.flatnonzero(np.any(np.sort(ints, axis=1) != np.arange(n), axis=1))
    if bad.size:
        raise InputError(f"each order must be a permutation of 0..{n - 1}, got "
                         f"{ints[bad[0]].tolist()} (row {int(bad[0])})", parameter="orders")
    return ints


def order_count(n: int, orders: Any) -> int:
    """The number of column orders ``orders`` asks for (``"all"``: n!; N: min(N, n!)).

    Raises:
        InputError: another string, a count that is not a whole number >= 1, or a bad
            explicit array (:func:`explicit_orders`).
    """
    if isinstance(orders, str):
        if orders != "all":
            raise InputError(f"orders must be {ORDERS_FORMS}, got {orders!r}",
                             parameter="orders")
        return math.factorial(n)
    if isinstance(orders, (list, tuple, np.ndarray)) and np.ndim(orders) != 0:
        return int(explicit_orders(n, orders).shape[0])
    number = isinstance(orders, (int, np.integer)) or (
        isinstance(orders, (float, np.floating)) and math.isfinite(orders))
    if isinstance(orders, (bool, np.bool_)) or not number or int(orders) != orders \
            or orders < 1:
        raise InputError(f"the number of orders must be a whole number >= 1 (or orders "
                         f"'all' or a (C, {n}) array), got {orders!r}", parameter="orders")
    return min(int(orders), math.factorial(n))


def check_candidate_count(n: int, orders: Any, signs: bool) -> int:
    """The number of candidates generated (orders x sign patterns), refused above the limit.

    Counted, not generated: 30 columns with signs are 2^29 patterns per order.

    Raises:
        ProblemTooLarge: more than :data:`MAX_CANDIDATES` (names the largest order count
            that fits).
    """
    count = order_count(n, orders)
    patterns = 2 ** (n - 1) if signs else 1
    if count * patterns <= MAX_CANDIDATES:
        return count * patterns
    fits = MAX_CANDIDATES // patterns
    what = f"{n}! = {count:,} orders" if orders == "all" else f"{count:,} orders"
    way_out = (f"use orders <= {fits:,}" if fits else "drop signs (every sign pattern is the "
               "same robot)")
    if signs and fits:
        way_out += " or drop signs (every sign pattern is the same robot)"
    raise ProblemTooLarge(
        f"{what} x {patterns:,} sign pattern{'s' if patterns > 1 else ''} = "
        f"{count * patterns:,} candidates, more than the {MAX_CANDIDATES:,} supported; "
        f"{way_out}", count=count * patterns, limit=MAX_CANDIDATES, parameter="orders")


def all_orders(n: int) -> np.ndarray:
    """All n! column orders, (n!, n), in lexicographic order (the identity first)."""
    check_candidate_count(n, "all", False)
    return np.array(list(itertools.permutations(range(n))), dtype=np.int64).reshape(-1, n)


def random_orders(n: int, count: int, seed: int = 0) -> np.ndarray:
    """``count`` distinct column orders: the identity first, then seeded random ones.

    The identity is the source's own order (``design``'s default arm, Table II for eq. 11).
    ``count`` >= n! gives all orders (lexicographic).
    """
    if int(count) != count or count < 1:
        raise InputError(f"the number of orders must be an integer >= 1, got {count!r}")
    total = math.factorial(n)
    if count >= total:
        return all_orders(n)
    rng = generator(seed, "rank.orders")
    seen = {tuple(range(n))}
    out = [tuple(range(n))]
    while len(out) < count:
        p = tuple(int(k) for k in rng.permutation(n))
        if p not in seen:
            seen.add(p)
            out.append(p)
    return np.array(out, dtype=np.int64)


def sign_patterns(n: int) -> np.ndarray:
    """The 2^(n-1) sign patterns with the first column positive, (2^(n-1), n)."""
    rest = np.array(list(itertools.product((1, -1), repeat=n - 1)), dtype=np.int64)
    return np.hstack([np.ones((rest.shape[0], 1), dtype=np.int64), rest.reshape(-1, n - 1)])


def line_gram(d: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gram matrices (A, K) of oriented lines: A = D D^T, K = D M^T + M D^T (n, n)."""
    return d @ d.T, d @ m.T + m @ d.T


def _canonical_signs(A: np.ndarray, K: np.ndarray, tol: float) -> np.ndarray | None:
    """Canonical signs s (s_0 = 1), or None when the sign graph is disconnected.

    s_j makes the first significant entry linking line j to an earlier line positive.
    """
    n = A.shape[0]
    s = np.zeros(n)
    s[0] = 1.0
    for j in range(1, n):
        for i in range(j):
            v = A[i, j] if abs(A[i, j]) > tol else (K[i, j] if abs(K[i, j]) > tol else 0.0)
            if v != 0.0:
                s[j] = s[i] * np.sign(v)
                break
        else:
            return None
    return s


@functools.lru_cache(maxsize=16)
def _upper(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the strict upper triangle of an (n, n) matrix (cached: one per n)."""
    return np.triu_indices(n, 1)


def equivalence_key(A: np.ndarray, K: np.ndarray, decimals: int = KEY_DECIMALS) -> bytes | None:
    """A key equal for congruent, sign-flipped or mirrored ordered line sets (or None).

    Args:
        A: (n, n) direction Gram matrix of the lines in arm order.
        K: (n, n) reciprocal-product Gram matrix.
        decimals: rounding of the entries (relative to the largest entry of K, or 1).

    Returns:
        Bytes of the canonical (A, +-K), or None when no canonical sign pattern exists.
    """
    tol = 10.0 ** (-decimals + 2)
    s = _canonical_signs(A, K, tol)
    if s is None:
        return None
    A2, K2 = s[:, None] * A * s, s[:, None] * K * s
    flat = K2[_upper(K2.shape[0])]
    big = flat[np.abs(flat) > tol]
    if big.size and big[0] < 0:  # mirror image: K -> -K
        K2 = -K2
    scale = max(1.0, float(np.max(np.abs(K2))))
    key = np.round(np.concatenate([A2.ravel(), K2.ravel() / scale]), decimals) + 0.0
    return key.tobytes()  # (+ 0.0 turns -0.0 into 0.0)


def make_candidates(
    J: np.ndarray,
    orders: str | int | np.ndarray = "all",
    *,
    signs: bool = False,
    seed: int = 0,
    dedupe: bool = True,
    tol: float = 1e-6,
) -> CandidateSet:
    """The candidate robots of a line Jacobian.

    Args:
        J: (6, n) line Jacobian [d_i; m_i].
        orders: ``"all"`` for the n! orders, a number N of seeded random orders (the
            identity first), or an explicit (C, n) array of 0-based orders.
        signs: also every sign pattern of the columns (2^(n-1) per order; all equivalent
            to the unsigned robot, see the module docstring, so removed by ``dedupe``).
        seed: seed of the random orders.
        dedupe: remove candidates provably equivalent to an earlier one.
        tol: line tolerance of :func:`~fault_tolerance.design.realize.lines_from_jacobian`.

    Returns:
        A :class:`CandidateSet`.
    """
    d, m = lines_from_jacobian(J, tol)
    n = d.shape[0]
    check_candidate_count(n, orders, signs)  # before any order or pattern is generated
    if isinstance(orders, str):
        order_arr = all_orders(n)  # check_candidate_count refused another string
    elif isinstance(orders, (list, tuple, np.ndarray)) and np.ndim(orders) != 0:
        order_arr = explicit_orders(n, orders)
    else:  # a count (random_orders refuses one that is not a whole number >= 1)
        order_arr = random_orders(n, cast(int, orders), seed)
    sign_arr = sign_patterns(n) if signs else np.ones((1, n), dtype=np.int64)
    all_o = np.repeat(order_arr, sign_arr.shape[0], axis=0)
    all_s = np.tile(sign_arr, (order_arr.shape[0], 1))
    generated = all_o.shape[0]
    A0, K0 = line_gram(d, m)
    if not dedupe:
        return CandidateSet(all_o, all_s, generated, np.zeros(generated, dtype=np.int64),
                            reversed_twins(A0, K0, all_o, all_s))
    keep: list[int] = []
    first: dict[bytes, int] = {}
    dup = np.zeros(generated, dtype=np.int64)
    for c in range(generated):
        key = _key(A0, K0, all_o[c], all_s[c])
        if key is not None and key in first:
            dup[first[key]] += 1
            continue
        if key is not None:
            first[key] = c
        keep.append(c)
    idx = np.array(keep, dtype=np.int64)
    return CandidateSet(all_o[idx], all_s[idx], generated, dup[idx],
                        reversed_twins(A0, K0, all_o[idx], all_s[idx]))


def _key(A0: np.ndarray, K0: np.ndarray, order: np.ndarray, sign: np.ndarray) -> bytes | None:
    """The equivalence key of the arm turning joint k about column order[k] (signs first)."""
    s = sign[order]
    sa = s[:, None] * s
    ix = (order[:, None], order[None, :])
    return equivalence_key(A0[ix] * sa, K0[ix] * sa)


def reversed_twins(A0: np.ndarray, K0: np.ndarray, orders: np.ndarray, signs: np.ndarray
                   ) -> np.ndarray:
    """(C,) the index of each candidate's reversed arm among the candidates, or -1.

    Candidate c' is the twin of c when its equivalence key is that of c's order reversed
    (the reversed arm, up to congruence, sign patterns and mirror images): w(J) and every
    rho have the same distribution over the sampling box (module docstring), so the
    w- and rho-based measures of a pair differ by sampling noise alone.
    """
    keys: dict[bytes, int] = {}
    for c in range(orders.shape[0]):
        key = _key(A0, K0, orders[c], signs[c])
        if key is not None:
            keys.setdefault(key, c)
    twins = np.full(orders.shape[0], -1, dtype=np.int64)
    for c in range(orders.shape[0]):
        key = _key(A0, K0, orders[c][::-1], signs[c])
        if key is not None and key in keys:
            twins[c] = keys[key]
    return twins


def candidate_jacobian(J: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """J with column j multiplied by sign[j] (the order is applied by the realization)."""
    return np.asarray(J, dtype=float) * np.asarray(sign, dtype=float)[None, :]


__all__ = [
    "CandidateSet",
    "all_orders",
    "candidate_jacobian",
    "check_candidate_count",
    "equivalence_key",
    "explicit_orders",
    "line_gram",
    "make_candidates",
    "order_count",
    "random_orders",
    "reversed_twins",
    "sign_patterns",
]
