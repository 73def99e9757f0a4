"""Realizations of a line Jacobian: a standard DH serial arm and a Gough-Stewart strut table.

The designed Jacobian J (6, n) has columns c_i = [d_i; m_i]: a unit direction d_i and a moment
m_i = p_i x d_i of a line (paper layout, as the rows of J^T in eqs. 11 and 26).

- Platform (Tables I, III): strut i along n_i = d_i through r_i = d_i x m_i, the point of the
  line closest to the origin; its inverse-Jacobian row [n_i, r_i x n_i] is c_i again.
- Serial arm (Tables II, IV): at q = 0, joint k turns about the line of column order[k]. The
  standard DH frames (T_k = Rz(theta_k) Tz(d_k) Tx(a_k) Rx(alpha_k); joint k turns about z of
  frame k-1) follow from the common normals of successive axes: x_k along z_{k-1} x z_k (signed
  a_k; intersecting axes give a_k = 0), the normal through the previous origin for parallel
  axes (d_k = 0), and x_k = x_{k-1} for coincident axes. Frame 0 sits at the foot of the first
  common normal on the first axis with x_0 along it (theta_1 = d_1 = 0), given to the loader as
  the ``# base:`` transform. Pinocchio's Jacobian of the loaded arm at q = 0 is then L J P with
  L invertible (tip point and frame) and P the column order: the same rho for every subset.
  Nearly parallel (not parallel) successive axes have far-away, ill-conditioned common normals
  (errors grow like eps / sine^2, standard DH's known weakness); :func:`verify_dh` measures the
  result, and a different ``order`` avoids such pairs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.validate import real_array
from fault_tolerance.errors import DesignError

#: Axes whose directions have |z_{k-1} x z_k| below this are treated as parallel.
PARALLEL_TOL = 1e-9
#: Largest |tip_length| (the design's length unit: its lines' moments are of order 1, and a
#: tip 1e300 away made the reloaded Jacobian singular in floating point).
MAX_TIP_LENGTH = 1e6


def check_tip_length(tip_length: Any) -> float:
    """The tip offset d_n of a DH realization: a finite number within +-:data:`MAX_TIP_LENGTH`.

    Returns it as a float (length unit of the design).

    Raises:
        DesignError: a bool, a string, NaN, infinity or a length beyond the limit.
    """
    if isinstance(tip_length, (bool, np.bool_)) or not isinstance(
            tip_length, (int, float, np.integer, np.floating)) or not (
            abs(tip_length) <= MAX_TIP_LENGTH):
        raise DesignError(f"tip_length must be a finite length within +-{MAX_TIP_LENGTH:g} "
                          f"(the designed lines have unit directions and lengths of order "
                          f"1), got {tip_length!r}", parameter="tip_length")
    return float(tip_length)


def lines_from_jacobian(J: np.ndarray, tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions and moments of the line columns of a (6, n) Jacobian [d; m].

    Directions are normalized and moments made exactly orthogonal to them, after checking that
    the columns are lines within ``tol`` (use about 2e-3 for the paper's 3-decimal tables).

    Returns:
        (d, m): (n, 3) directions and (n, 3) moments.

    Raises:
        DesignError: J is not (6, n), not finite, or a column is not a line within ``tol``.
    """
    J = real_array(J, "the Jacobian", "a real (6, n) line Jacobian")
    if J.ndim != 2 or J.shape[0] != 6:
        raise DesignError(
            f"a line Jacobian is (6, n) with columns [direction; moment], got shape {J.shape}"
        )
    if not np.all(np.isfinite(J)):
        raise DesignError("the Jacobian has non-finite entries")
    d, m = J[:3].T.copy(), J[3:].T.copy()
    norms = np.linalg.norm(d, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > tol)
    if bad.size:
        i = int(bad[0])
        raise DesignError(
            f"column {i + 1} is not a line: its direction has norm {norms[i]:.6g}, not 1 "
            f"(tolerance {tol:g})"
        )
    d /= norms[:, None]
    dots = np.sum(d * m, axis=1)
    bad = np.flatnonzero(np.abs(dots) > tol * np.maximum(1.0, np.linalg.norm(m, axis=1)))
    if bad.size:
        i = int(bad[0])
        raise DesignError(
            f"column {i + 1} is not a line: direction . moment = {dots[i]:.6g}, not 0 "
            f"(tolerance {tol:g})"
        )
    m -= dots[:, None] * d
    return d, m


def struts_from_jacobian(J: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Strut table (n, 6) rows [n_i, r_i] of a line Jacobian (6, n); r_i closest to the origin.

    The inverse Jacobian row [n_i, r_i x n_i] of strut i is column i of J.
    """
    d, m = lines_from_jacobian(J, tol)
    return np.hstack([d, np.cross(d, m)])


def _check_order(order: Sequence[int] | None, n: int) -> tuple[int, ...]:
    if order is None:
        return tuple(range(n))
    try:
        out = tuple(int(k) for k in order)
    except (TypeError, ValueError) as e:
        raise DesignError(f"the column order must be integers, got {order!r}") from e
    if sorted(out) != list(range(n)):
        raise DesignError(
            f"the column order must be a permutation of 0..{n - 1} (each column once), got "
            f"{list(out)}"
        )
    return out


@dataclass(frozen=True, eq=False)
class DHTable:
    """A standard DH table realizing the lines of a Jacobian at q = 0.

    Attributes:
        alpha, a, theta, d: (n,) DH parameters (radians, length unit of the moments).
        base: (4, 4) transform of frame 0 in the world (the ``# base:`` line of the file).
        order: column of J turned about by joint k = 1..n (0-based), length n.
        frames: (n + 1, 4, 4) frames 0..n at q = 0 (joint k turns about z of frame k-1).
        directions, points: (n, 3) the realized axis of each joint (in table order) and the
            point of it closest to the origin.
    """

    alpha: np.ndarray
    a: np.ndarray
    theta: np.ndarray
    d: np.ndarray
    base: np.ndarray
    order: tuple[int, ...]
    frames: np.ndarray
    directions: np.ndarray
    points: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.alpha.size)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names ``joint<c>`` with c the 1-based designed column each joint realizes."""
        return tuple(f"joint{c + 1}" for c in self.order)

    def to_csv(self, name: str | None = None, comments: Sequence[str] = ()) -> str:
        """The DH file text (standard convention, full precision, with the base transform)."""
        from fault_tolerance.robot.loaders.dh import format_dh_table

        return format_dh_table(
            self.alpha,
            self.a,
            self.theta,
            self.d,
            types=["R"] * self.n,
            names=list(self.joint_names),
            convention="standard",
            name=name,
            base=self.base,
            comments=comments,
        )

    def mechanism(self, name: str = "dh-arm") -> Any:
        """The :class:`~fault_tolerance.robot.mechanism.Mechanism` of this table, built in memory.

        The same model as writing :meth:`to_csv` and loading the file (unlimited revolute
        joints named by :attr:`joint_names`, the base transform, the tip frame).
        """
        from fault_tolerance.robot.loaders.dh import dh_mechanism

        n = self.n
        dh = {
            "convention": "standard",
            "alpha": self.alpha.copy(),
            "a": self.a.copy(),
            "theta": self.theta.copy(),
            "d": self.d.copy(),
            "type": ("R",) * n,
            "lower": np.full(n, -np.inf),
            "upper": np.full(n, np.inf),
            "names": self.joint_names,
            "base": self.base.copy(),
        }
        return dh_mechanism(dh, name)

    def to_dict(self) -> dict:
        """JSON-ready rows."""
        return {
            "convention": "standard",
            "order": [c + 1 for c in self.order],
            "alpha": self.alpha.tolist(),
            "a": self.a.tolist(),
            "theta": self.theta.tolist(),
            "d": self.d.tolist(),
            "base": self.base.tolist(),
        }


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (..., 3) arrays."""
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (..., 3) arrays (numpy's formula, without its overhead)."""
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


def _norm(u: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(u, u))


def _angle(u: np.ndarray, v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed angles from u to v about ``axis``, (C, 3) rows (unit, u and v orthogonal to axis)."""
    return np.arctan2(_dot(_cross(u, v), axis), _dot(u, v))


def _frames(x: np.ndarray, z: np.ndarray, o: np.ndarray) -> np.ndarray:
    """(C, 4, 4) frames with x and z axes and origin o, (C, 3) rows."""
    T = np.zeros(x.shape[:-1] + (4, 4))
    T[..., :3, 0], T[..., :3, 1], T[..., :3, 2], T[..., :3, 3] = x, _cross(z, x), z, o
    T[..., 3, 3] = 1.0
    return T


def _normal(z0: np.ndarray, o0: np.ndarray, z1: np.ndarray, p1: np.ndarray, x_prev: np.ndarray):
    """Common normals from axes (z0 through o0) to axes (z1 through p1), (C, 3) rows each.

    Returns (x, t, Q, a): normal directions (C, 3), offsets t (C,) of their feet along z0 from
    o0, their feet Q (C, 3) on the second axes, and the signed lengths a (C,) along x.
    Skew axes: the unique normal; parallel axes: the normal through o0 (t = 0); coincident
    axes: x = x_prev, a = 0.
    """
    w = p1 - o0
    cross = _cross(z0, z1)
    s = _norm(cross)
    skew = s > PARALLEL_TOL
    s = np.where(skew, s, 1.0)
    x_skew = cross / s[:, None]
    b, dd, e = _dot(z0, z1), _dot(z0, w), _dot(z1, w)
    t1 = (dd - b * e) / (s * s)
    t2 = (b * dd - e) / (s * s)
    P, Q_skew = o0 + t1[:, None] * z0, p1 + t2[:, None] * z1
    a_skew = _dot(Q_skew - P, x_skew)
    w_perp = w - _dot(w, z0)[:, None] * z0
    dist = _norm(w_perp)
    apart = ~skew & (dist > PARALLEL_TOL * np.maximum(1.0, _norm(w)))
    x_par = w_perp / np.where(apart, dist, 1.0)[:, None]
    x = np.where(skew[:, None], x_skew, np.where(apart[:, None], x_par, x_prev))
    t = np.where(skew, t1, 0.0)
    Q = np.where(skew[:, None], Q_skew, np.where(apart[:, None], o0 + w_perp, o0))
    a = np.where(skew, a_skew, np.where(apart, dist, 0.0))
    return x, t, Q, a


@dataclass(frozen=True, eq=False)
class DHTables:
    """The standard DH tables of C column orders of one Jacobian (:func:`dh_tables`).

    Attributes:
        alpha, a, theta, d: (C, n) DH parameters (radians, length unit of the moments).
        base: (C, 4, 4) transform of frame 0 in the world.
        orders: (C, n) the column realized by each joint (0-based).
        frames: (C, n + 1, 4, 4) frames 0..n at q = 0.
        directions, points: (C, n, 3) the realized axes (in table order) and their points
            closest to the origin.
    """

    alpha: np.ndarray
    a: np.ndarray
    theta: np.ndarray
    d: np.ndarray
    base: np.ndarray
    orders: np.ndarray
    frames: np.ndarray
    directions: np.ndarray
    points: np.ndarray

    def __len__(self) -> int:
        """Number of tables C."""
        return int(self.alpha.shape[0])

    def table(self, index: int) -> DHTable:
        """Table ``index`` as a :class:`DHTable`."""
        i = int(index)
        return DHTable(
            alpha=self.alpha[i].copy(),
            a=self.a[i].copy(),
            theta=self.theta[i].copy(),
            d=self.d[i].copy(),
            base=self.base[i].copy(),
            order=tuple(int(k) for k in self.orders[i]),
            frames=self.frames[i].copy(),
            directions=self.directions[i].copy(),
            points=self.points[i].copy(),
        )


def dh_tables(
    J: np.ndarray,
    orders: np.ndarray,
    *,
    signs: np.ndarray | None = None,
    tip_length: float = 0.0,
    tol: float = 1e-6,
) -> DHTables:
    """The standard DH tables of many column orders (and sign patterns) of one Jacobian.

    Row c is :func:`dh_from_jacobian` of J with column j multiplied by ``signs[c, j]`` and
    ``order=orders[c]`` (that function is this one with C = 1), computed for all rows at
    once: the frames are built joint by joint, each step vectorized over the C tables.

    Args:
        J: (6, n) line Jacobian [d_i; m_i].
        orders: (C, n) permutations of 0..n-1 (validated).
        signs: optional (C, n) column signs +-1 (flipping a column flips its line's
            direction and moment).
        tip_length: d_n of every table (length unit).
        tol: tolerance of the line check (see :func:`lines_from_jacobian`).

    Raises:
        InputError: J with complex or non-numeric entries.
        DesignError: J is not a line Jacobian, a row of ``orders`` is not a permutation, or
            ``tip_length`` is not a finite length within +-:data:`MAX_TIP_LENGTH`
            (:func:`check_tip_length`).
    """
    tip_length = check_tip_length(tip_length)
    d_all, m_all = lines_from_jacobian(J, tol)
    n = d_all.shape[0]
    perm = _permutations(orders, n)
    C = perm.shape[0]
    z = d_all[perm]
    mm = m_all[perm]
    if signs is not None:
        s = np.take_along_axis(np.asarray(signs, dtype=float).reshape(C, n), perm, axis=1)
        z, mm = z * s[..., None], mm * s[..., None]
    p = _cross(z, mm)  # closest points to the origin
    alpha, a, theta, dd, frames = _chain_frames(z, p)
    dd[:, n - 1] = float(tip_length)
    frames[:, n] = frames[:, n - 1]
    frames[:, n, :3, 3] += tip_length * z[:, n - 1]
    return DHTables(
        alpha=alpha,
        a=a,
        theta=theta,
        d=dd,
        base=frames[:, 0].copy(),
        orders=perm,
        frames=frames,
        directions=z,
        points=p,
    )


def _permutations(orders: Any, n: int) -> np.ndarray:
    """(C, n) int64 column orders, each checked to be a permutation of 0..n-1.

    Raises:
        DesignError: not (C, n) integers, or a row that is not a permutation.
    """
    try:
        perm = np.asarray(orders, dtype=np.int64).reshape(-1, n)
    except (TypeError, ValueError) as e:
        raise DesignError(f"the column orders must be (C, {n}) integers, got {orders!r}") from e
    bad = np.flatnonzero(np.any(np.sort(perm, axis=1) != np.arange(n), axis=1))
    if bad.size:
        _check_order(perm[bad[0]], n)  # raises with the message for that order
    return perm


def _chain_frames(z: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, ...]:
    """(alpha, a, theta, d, frames) of C chains of axes z (C, n, 3) through points p.

    Frames 0..n-1 at q = 0, built joint by joint and vectorized over the C chains; frame n
    and d_n (the tip) are the caller's.
    """
    C, n = z.shape[:2]
    alpha, a, theta, dd = (np.zeros((C, n)) for _ in range(4))
    # Frame 0: on the first axis, at the foot of the common normal to the second axis.
    ref = np.eye(3)[np.argmin(np.abs(z[:, 0]), axis=1)]
    x_guess = _cross(z[:, 0], ref)
    x_guess /= _norm(x_guess)[:, None]
    frames = np.empty((C, n + 1, 4, 4))
    if n > 1:
        first = _normal(z[:, 0], p[:, 0], z[:, 1], p[:, 1], x_guess)
        x0, t = first[0], first[1]
        o0 = p[:, 0] + t[:, None] * z[:, 0]
    else:
        x0, o0 = x_guess, p[:, 0]
    frames[:, 0] = _frames(x0, z[:, 0], o0)
    x_prev, o_prev = x0, o0
    for k in range(1, n):
        if k == 1:  # frame 0 is the foot of the first normal with x_0 along it
            x, _, Q, ak = first
            t = np.zeros(C)
            theta[:, 0] = 0.0
        else:
            x, t, Q, ak = _normal(z[:, k - 1], o_prev, z[:, k], p[:, k], x_prev)
            theta[:, k - 1] = _angle(x_prev, x, z[:, k - 1])
        dd[:, k - 1] = t
        a[:, k - 1] = ak
        alpha[:, k - 1] = _angle(z[:, k - 1], z[:, k], x)
        frames[:, k] = _frames(x, z[:, k], Q)
        x_prev, o_prev = x, Q
    return alpha, a, theta, dd, frames


def dh_from_jacobian(
    J: np.ndarray,
    *,
    order: Sequence[int] | None = None,
    tip_length: float = 0.0,
    tol: float = 1e-6,
) -> DHTable:
    """A standard DH table whose joint axes at q = 0 are the lines of the Jacobian columns.

    Args:
        J: (6, n) line Jacobian [d_i; m_i] (e.g. from :func:`.synthesize_jacobian`).
        order: order[k] = the (0-based) column realized by joint k + 1; default 0..n-1.
            Permuting columns changes the arm's geometry, not its fault tolerance.
        tip_length: d_n, the offset of the tip frame along the last axis (length unit).
        tol: tolerance of the line check (see :func:`lines_from_jacobian`).

    Returns:
        A :class:`DHTable`; ``to_csv()`` gives the file the loader reads. (Many orders at
        once: :func:`dh_tables`, of which this is the one-order case.)

    Raises:
        InputError: J with complex or non-numeric entries.
        DesignError: J is not a line Jacobian within ``tol``, ``order`` is not a
            permutation, or ``tip_length`` is not a finite length within
            +-:data:`MAX_TIP_LENGTH` (:func:`check_tip_length`).
    """
    d_all, _ = lines_from_jacobian(J, tol)
    perm = _check_order(order, d_all.shape[0])
    return dh_tables(J, np.array([perm]), tip_length=tip_length, tol=tol).table(0)


def parse_order(text: str, n: int) -> tuple[int, ...]:
    """Parse a 1-based column order like '1,3,5,7,2,4,6' into a 0-based permutation."""
    parts = [s for s in text.replace(",", " ").split() if s]
    try:
        order = [int(s) - 1 for s in parts]
    except ValueError as e:
        raise DesignError(
            f"order must be comma-separated joint numbers 1..{n}, got {text!r}",
            parameter="order",
        ) from e
    if sorted(order) != list(range(n)):
        raise DesignError(
            f"order must list each of the columns 1..{n} once, got {text!r}",
            parameter="order",
        )
    return tuple(order)


def verify_dh(table: DHTable, J: np.ndarray, failures: int) -> float:
    """Reload the DH file with the core loader and compare rho at q = 0 with the design.

    Writes :meth:`DHTable.to_csv` to a temporary file, loads it (a Pinocchio model), takes
    Pinocchio's Jacobian at q = 0 and returns max |rho_loaded - rho_designed| over every
    subset of f = 1..failures failed joints (columns matched through ``table.order``).
    """
    import os
    import tempfile

    from fault_tolerance.core.analysis import null_space, rho_from_null_space
    from fault_tolerance.robot.loaders import load

    fd, path = tempfile.mkstemp(suffix=".csv", prefix="design-check-")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(table.to_csv(name="design-check"))
        mech = load(path)
        loaded = null_space(mech.jacobian(mech.q0))
    finally:
        os.remove(path)
    designed = null_space(np.asarray(J, dtype=float)[:, list(table.order)])
    return float(
        max(
            np.max(np.abs(rho_from_null_space(loaded, f) - rho_from_null_space(designed, f)))
            for f in range(1, failures + 1)
        )
    )
