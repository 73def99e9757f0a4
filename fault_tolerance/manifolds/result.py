"""Results of the manifold engine: components, joint ranges, critical points, limit runs.

Each result writes its JSON-ready form (``to_dict``); a :class:`SelfMotion` writes the
``smm`` document (``to_document``, :func:`motions_document` for many targets) and the table
of its stations (``station_columns``, :func:`station_columns` for many targets).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fault_tolerance.core.schema import document, level_dict
from fault_tolerance.io.documents import mechanism_fields
from fault_tolerance.manifolds.coverage import miss_probabilities
from fault_tolerance.manifolds.torus import TWO_PI, inside_limits
from fault_tolerance.robot.task import TARGET_FORMS


@dataclass(frozen=True, eq=False)
class Sheet:
    """Where the documents put revolute angles: the 2 pi shift inside the joint limits.

    The engine keeps revolute joints wrapped to [-pi, pi) (it works on the torus); a limited
    joint's angle inside its limits is shown as the equivalent in [lower, upper] instead
    (the Panda's joint 6: 3.444, not -2.839), as ``search``, ``map --optimize`` and
    :meth:`fault_tolerance.Mechanism.canonical` give it, so a configuration read from the
    JSON or a table is the one to command. Angles with no equivalent inside the limits, and
    prismatic joints, are kept.

    Attributes:
        lower, upper: (n,) the limits the runs were computed for.
        revolute: (n,) the joints on the circle.
    """

    lower: np.ndarray
    upper: np.ndarray
    revolute: np.ndarray

    def q(self, q: np.ndarray) -> np.ndarray:
        """The configuration(s) (..., n) on the limits' sheet."""
        from fault_tolerance.sampling.box import canonical_angles

        kinds = ["revolute" if r else "prismatic" for r in self.revolute]
        return canonical_angles(q, kinds, self.lower, self.upper)

    def range(self, r: JointRange) -> JointRange:
        """A range inside the limits moved by whole turns with its lower end onto the sheet."""
        if r.full or not self.revolute[r.joint]:
            return r
        q = np.zeros(self.lower.shape)
        q[r.joint] = r.lower
        shift = float(self.q(q)[r.joint] - r.lower)
        return replace(r, lower=r.lower + shift, upper=r.upper + shift) if shift else r


@dataclass(frozen=True)
class JointRange:
    """The values a joint takes over a set of configurations.

    Attributes:
        joint: joint (column) index.
        lower: the smallest value; for a revolute joint wrapped to [-pi, pi).
        upper: the largest value, ``lower + width`` (it may exceed pi for an interval that
            contains the angle pi).
        full: True where the joint takes every angle (a revolute joint that turns fully
            around along the component); then lower = -pi, upper = pi.
        certified: both ends are critical points (rho_joint = 0) or limits, located to
            rounding; False for a range read from samples (an inner approximation).
        exact: the range is the joint's whole range over the set: its ends are the
            extremes (r = 1: of a closed traced curve; a full circle). False for an inner
            approximation, which the true range can exceed: a sampled component's (r >= 2;
            certified ends are then local extremes, reached by a climb from the samples)
            or any range whose ends are not certified (always False then).
    """

    joint: int
    lower: float
    upper: float
    full: bool = False
    certified: bool = True
    exact: bool = True

    def __post_init__(self) -> None:
        """Uncertified ends are never exact (the range is then the samples' or traced part's)."""
        if self.exact and not self.certified and not self.full:
            object.__setattr__(self, "exact", False)  # uncertified ends: inner

    @property
    def width(self) -> float:
        """Upper - lower (2 pi for a full circle)."""
        return float(self.upper - self.lower)

    def contains(self, value: float, periodic: bool, tol: float = 0.0) -> bool:
        """Whether ``value`` lies in the range (on the circle for a periodic joint)."""
        if self.full:
            return True
        if periodic:
            u = (value - self.lower) % TWO_PI
            return bool(u <= self.width + tol or u >= TWO_PI - tol)
        return bool(self.lower - tol <= value <= self.upper + tol)

    def unwrap(self, value: float, periodic: bool, tol: float = 1e-9) -> float:
        """``value`` of a revolute joint moved by whole turns onto this range's sheet.

        Onto [lower, lower + 2 pi) ([-pi, pi) for a full circle), so that a value in the
        range prints between ``lower`` and ``upper``; a prismatic value is returned as is.
        """
        if not periodic:
            return float(value)
        lo = -np.pi if self.full else self.lower
        return float(lo + (value - lo + tol) % TWO_PI - tol)

    def to_dict(self, names: tuple[str, ...]) -> dict:
        """JSON-ready: joint, lower, upper, width, full, certified, exact."""
        return {"joint": names[self.joint], "lower": self.lower, "upper": self.upper,
                "width": self.width, "full": self.full, "certified": self.certified,
                "exact": self.exact}


@dataclass(frozen=True, eq=False)
class CriticalPoint:
    """A configuration of a component where joint ``joint`` turns back (rho_joint = 0).

    Attributes:
        joint: joint index.
        q: (n,) the configuration (revolute joints wrapped to [-pi, pi)).
        arc: arc length along the component (joint units).
        rho: rho of that joint's failure at q, the certificate (0 to rounding).
        value: q[joint] on the unwrapped curve (the extreme value).
        kind: ``"max"`` or ``"min"``: the joint's value is a local maximum or minimum.
    """

    joint: int
    q: np.ndarray
    arc: float
    rho: float
    value: float
    kind: str

    def to_dict(self, names: tuple[str, ...], sheet: Sheet | None = None) -> dict:
        """JSON-ready (``q`` on the ``sheet``, when given)."""
        q = self.q if sheet is None else sheet.q(self.q)
        return {"joint": names[self.joint], "kind": self.kind, "value": self.value,
                "arc": self.arc, "rho": self.rho, "q": q.tolist()}


@dataclass(frozen=True, eq=False)
class SingularPoint:
    """A point of a component where the Jacobian loses rank.

    Attributes:
        q: (n,) the configuration.
        arc: arc length along the component.
        sigma_min: the smallest singular value of J there (task units).
    """

    q: np.ndarray
    arc: float
    sigma_min: float

    def to_dict(self, sheet: Sheet | None = None) -> dict:
        """JSON-ready (``q`` on the ``sheet``, when given)."""
        q = self.q if sheet is None else sheet.q(self.q)
        return {"arc": self.arc, "sigma_min": self.sigma_min, "q": q.tolist()}


@dataclass(frozen=True, eq=False)
class Run:
    """A maximal arc of a component inside the joint limits.

    Attributes:
        start: arc length where the run starts (``None``: the whole closed component).
        end: arc length where it ends.
        start_limit: (joint, ``"lower"``/``"upper"``) whose limit bounds the start, or None.
        end_limit: the same for the end.
        length: arc length of the run.
        ranges: one :class:`JointRange` per joint over the run.
    """

    start: float | None
    end: float | None
    start_limit: tuple[int, str] | None
    end_limit: tuple[int, str] | None
    length: float
    ranges: tuple[JointRange, ...]

    def to_dict(self, names: tuple[str, ...], sheet: Sheet | None = None) -> dict:
        """JSON-ready (the ranges on the ``sheet``, when given)."""
        def lim(x: tuple[int, str] | None) -> dict | None:
            return None if x is None else {"joint": names[x[0]], "limit": x[1]}
        ranges = self.ranges if sheet is None else tuple(sheet.range(r) for r in self.ranges)
        return {"start": self.start, "end": self.end, "start_limit": lim(self.start_limit),
                "end_limit": lim(self.end_limit), "length": self.length,
                "ranges": [r.to_dict(names) for r in ranges]}


@dataclass(frozen=True, eq=False)
class BestLevel:
    """The best worst case for f failures along a component: where it is most fault tolerant.

    The level of the station whose worst-case rho for f failed joints is the largest.

    Attributes:
        f: number of failed joints.
        worst: the worst-case rho at that station (the largest along the component).
        worst_joints: the joints of its worst-case f-subset.
        bound: the bound (9) sqrt(C(r, f) / C(n, f)).
        station: the station's index (a row of the component's ``points``).
        arc: its arc length (joint units; NaN on a sampled component, r >= 2).
        q: (n,) the configuration (revolute joints wrapped to [-pi, pi)).
        inside_limits: q is within the joint limits of the self-motion's runs.
    """

    f: int
    worst: float
    worst_joints: tuple[str, ...] | None
    bound: float
    station: int
    arc: float
    q: np.ndarray
    inside_limits: bool = True

    @property
    def gap(self) -> float:
        """Bound - worst: how far the best worst case along the component is from (9)."""
        return self.bound - self.worst

    def to_dict(self, sheet: Sheet | None = None, **extras: Any) -> dict:
        """The level (:func:`~fault_tolerance.core.schema.level_dict`) and its place.

        The level keys, then ``extras`` (``component=i`` for a target's best), then
        ``station``, ``arc``, ``q`` (on the ``sheet``, when given) and ``inside_limits``.
        """
        q = self.q if sheet is None else sheet.q(self.q)
        return level_dict(self.f, self.worst, self.worst_joints, self.bound, **extras,
                          station=self.station, arc=self.arc, q=q.tolist(),
                          inside_limits=self.inside_limits)


def best_station(worst: np.ndarray, f: int = 1, among: np.ndarray | None = None) -> int:
    """The row of ``worst`` (K, F) with the largest worst-case rho for f failures (NaN last).

    ``among`` (K,): only the rows where it is True (-1 where none is).
    """
    v = np.nan_to_num(worst[:, f - 1], nan=-1.0)
    if among is None:
        return int(np.argmax(v))
    if not among.any():
        return -1
    return int(np.argmax(np.where(among, v, -np.inf)))


@dataclass(frozen=True, eq=False)
class Component:
    """One connected component of the self-motion manifold of a target (r = 1: a curve).

    Attributes:
        points: (K, n) stations along the component, revolute joints wrapped to [-pi, pi).
        arc: (K,) arc length of each station (joint units: rad, m).
        closed: the component closes on itself (then points[-1] is points[0]).
        reason: ``"closed"``, or why tracing stopped (``"stuck"``: at a singular point,
            ``"length"``: longer than the trace allows).
        rho: (K, n) rho of each single failure at each station (|t_i|).
        worst: (K, F) worst-case rho for f = 1..F at each station.
        sigma_min: (K,) smallest singular value of J.
        manipulability: (K,) w(J).
        ranges: one :class:`JointRange` per joint over the whole component.
        critical: the critical points of every joint, in arc order (none of a
            ``stationary`` joint).
        singular: points where J loses rank (normally none).
        runs: the arcs inside the joint limits (empty: the component is outside them).
        seeds: how many inverse-kinematics seeds landed on this component.
        residual: the largest task residual of any station (metres and radians).
        best_levels: per f = 1..F the station with the best worst case (a
            :class:`BestLevel`, with its worst-case joints), filled by the engine.
        best_levels_within: the same among the stations inside the joint limits (where a
            user can work), per f; () where no station is inside them.
        stationary: the joints that do not move along the component (the tangent's
            component below :data:`~fault_tolerance.manifolds.component.STATIONARY_TOL` at
            every station: rho_i = 0 all along, the joint critical everywhere; e.g. the
            elbow of an arm whose self-motion turns the elbow about the shoulder-wrist
            line). Their range is a single value; no critical points are listed for them.
    """

    points: np.ndarray
    arc: np.ndarray
    closed: bool
    reason: str
    rho: np.ndarray
    worst: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    ranges: tuple[JointRange, ...]
    critical: tuple[CriticalPoint, ...]
    singular: tuple[SingularPoint, ...]
    runs: tuple[Run, ...]
    seeds: int
    residual: float
    best_levels: tuple[BestLevel, ...] = ()
    best_levels_within: tuple[BestLevel, ...] = ()
    stationary: tuple[int, ...] = ()

    @property
    def sampled(self) -> bool:
        """True for a sampled component (r >= 2): no arc length, unordered samples."""
        return bool(self.arc.size) and bool(np.isnan(self.arc).all())

    @property
    def length(self) -> float:
        """Arc length (joint units)."""
        return float(self.arc[-1]) if self.arc.size else 0.0

    def best(self, f: int = 1) -> tuple[float, np.ndarray]:
        """(the largest worst-case rho for f failures along the component, that station)."""
        k = self.best_station(f)
        return float(self.worst[k, f - 1]), self.points[k]

    def best_station(self, f: int = 1) -> int:
        """The index of the station with the largest worst-case rho for f failures."""
        return best_station(self.worst, f)

    def to_dict(self, names: tuple[str, ...], index: int = 0, sheet: Sheet | None = None
                ) -> dict:
        """JSON-ready: what the component is, its ranges, critical points, runs and levels.

        The stations themselves are in the table (:meth:`SelfMotion.station_columns`).
        Configurations and the runs' ranges on the ``sheet``, when given.
        """
        return {
            "index": index, "closed": self.closed, "reason": self.reason,
            "sampled": self.sampled, "length": None if self.sampled else self.length,
            "stations": int(self.points.shape[0]), "seeds": self.seeds,
            "residual": self.residual,
            "ranges": [r.to_dict(names) for r in self.ranges],
            "critical": [c.to_dict(names, sheet) for c in self.critical],
            "stationary": [names[j] for j in self.stationary],
            "singular": [s.to_dict(sheet) for s in self.singular],
            "runs": [run.to_dict(names, sheet) for run in self.runs],
            "failures": [lv.to_dict(sheet) for lv in self.best_levels],
            "failures_within_limits": [lv.to_dict(sheet) for lv in self.best_levels_within],
        }


@dataclass(frozen=True, eq=False)
class SelfMotion:
    """The self-motion manifold of one task target.

    Attributes:
        mechanism: the mechanism's name.
        joint_names: the joints (columns), in order.
        task: the task space.
        target: the target's numbers, as given.
        r: degree of redundancy (the manifold's dimension).
        components: the components found, in order of discovery.
        lower: (n,) the joint limits the runs were computed for (-inf/inf: none).
        upper: (n,) upper limits.
        limits: ``"physical"``, ``"none"`` or ``"given"``.
        seeds: inverse-kinematics seeds tried (every round: a target where the first were
            thin gets more); ``converged`` of them reached the target.
        converged: seeds that reached the target.
        periodic: (n,) the joints on the circle (revolute).
        singular_seeds: converged seeds at configurations where J loses rank, not traced
            from (near them the configurations reaching the target need not be a manifold).
        length_scale: metres per radian of the prismatic columns (rho depends on it where
            revolute and prismatic joints mix).
    """

    mechanism: str
    joint_names: tuple[str, ...]
    task: str
    target: np.ndarray
    r: int
    components: tuple[Component, ...]
    lower: np.ndarray
    upper: np.ndarray
    limits: str
    seeds: int
    converged: int
    periodic: np.ndarray
    singular_seeds: int = 0
    length_scale: float = 1.0

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def joint_range(self, joint: int, within_limits: bool = True) -> tuple[JointRange, ...]:
        """Theta_joint: the values of a joint over the manifold, as disjoint ranges.

        Over every run inside the limits (``within_limits``) or every whole component;
        on the circle for a revolute joint.
        """
        parts: list[JointRange] = []
        for c in self.components:
            if within_limits:
                parts.extend(run.ranges[joint] for run in c.runs)
            else:
                parts.append(c.ranges[joint])
        return merge_ranges(parts, bool(self.periodic[joint]))

    @property
    def open_components(self) -> int:
        """Traced components (r = 1) that did not close: stuck, too long or out of steps.

        Each is the part of a curve that one seed's trace reached, so pieces of one curve
        traced from different seeds may be counted as different components: with any open,
        the count and :attr:`miss_probabilities` are not certain.
        """
        return sum(1 for c in self.components if not c.closed and not c.sampled)

    @property
    def miss_probabilities(self) -> tuple[float, float]:
        """(average, smallest): how likely a component like the found ones escaped every seed.

        :func:`fault_tolerance.manifolds.coverage.miss_probabilities` of the solutions on
        each component: one as large as the average found one, one as small as the
        smallest (independent seeds; estimates, not bounds).
        """
        return miss_probabilities([c.seeds for c in self.components])

    def best(self, f: int = 1) -> tuple[float, np.ndarray | None]:
        """The largest worst-case rho for f failures over all components (and where)."""
        best, where = -1.0, None
        for c in self.components:
            v, q = c.best(f)
            if v > best:
                best, where = v, q
        return best, where

    def best_levels(self, within_limits: bool = False) -> tuple[tuple[int, BestLevel], ...]:
        """Per f = 1..F: (component index, its :class:`BestLevel`) of the best component.

        The component whose best station has the largest worst-case rho for f failures
        (the first of equals); () without components. ``within_limits``: among the stations
        inside the joint limits (:attr:`Component.best_levels_within`; () where none is).
        """
        out = []
        levels = [c.best_levels_within if within_limits else c.best_levels
                  for c in self.components]
        F = max((len(lv) for lv in levels), default=0)
        for f in range(1, F + 1):
            cands = [(i, lv[f - 1]) for i, lv in enumerate(levels) if lv]
            out.append(max(cands, key=lambda item: np.nan_to_num(item[1].worst, nan=-1.0)))
        return tuple(out)

    @property
    def sheet(self) -> Sheet:
        """Where the documents put revolute angles (:class:`Sheet`)."""
        return Sheet(self.lower, self.upper, self.periodic)

    def to_dict(self, index: int = 0) -> dict:
        """JSON-ready: the target, its components, the best levels, the joint ranges.

        Configurations and ranges inside the limits are on the limits' sheet (:class:`Sheet`).
        """
        names, sheet = self.joint_names, self.sheet
        form = TARGET_FORMS.get(self.task, {}).get(int(self.target.size))
        return {
            "index": index, "target": self.target.tolist(), "target_form": form,
            "seeds": self.seeds, "converged": self.converged,
            "singular_seeds": self.singular_seeds,
            "count": len(self.components), "open": self.open_components,
            "miss_probability": dict(zip(("average", "smallest"), self.miss_probabilities)),
            "components": [c.to_dict(names, i, sheet) for i, c in enumerate(self.components)],
            "failures": [lv.to_dict(sheet, component=i) for i, lv in self.best_levels()],
            "failures_within_limits": [lv.to_dict(sheet, component=i)
                                       for i, lv in self.best_levels(within_limits=True)],
            "joint_ranges": [
                {"joint": names[j],
                 "within_limits": [sheet.range(r).to_dict(names)
                                   for r in self.joint_range(j, True)],
                 "whole": [r.to_dict(names) for r in self.joint_range(j, False)]}
                for j in range(self.n)],
        }

    def to_document(self, mechanism: Any = None) -> dict:
        """The ``fault-tolerance/smm/1`` document of this target (:func:`motions_document`)."""
        return motions_document((self,), mechanism)

    def station_columns(self, index: int = 0) -> dict[str, np.ndarray]:
        """The stations as a table, one row per station (:func:`station_columns`)."""
        return station_columns((self,), first=index)


def _max_failures(motions: Sequence[SelfMotion]) -> int:
    return max((len(c.best_levels) or c.worst.shape[1] for sm in motions
                for c in sm.components), default=0)


def motions_document(motions: Sequence[SelfMotion], mechanism: Any = None) -> dict:
    """The ``smm`` document of self-motions of one mechanism (docs/schema.md).

    Args:
        motions: the :class:`SelfMotion` of each target, in order.
        mechanism: the mechanism, for ``robot``, ``source``, ``task`` and ``tip`` (else
            the robot's name and the task alone).
    """
    first = motions[0]
    head = mechanism_fields(mechanism) or {"robot": first.mechanism, "task": first.task}
    return document("smm", {
        **head, "joints": list(first.joint_names), "n": first.n, "m": first.n - first.r,
        "r": first.r, "max_failures": _max_failures(motions),
        "length_scale": float(first.length_scale),
        "limits": {"kind": first.limits, "lower": first.lower.tolist(),
                   "upper": first.upper.tolist()},
        "targets": [sm.to_dict(b) for b, sm in enumerate(motions)],
    })


def station_columns(motions: Sequence[SelfMotion], first: int = 0) -> dict[str, np.ndarray]:
    """Every station of every component as table columns, one row per station.

    ``target`` (index, from ``first``), ``component``, ``station``, ``arc`` (NaN on sampled
    components), ``q_<joint>`` (on the limits' sheet, :class:`Sheet`) and ``rho_<joint>`` per
    joint, ``worst_f<f>`` per f,
    ``sigma_min``, ``manipulability`` and ``inside_limits`` (every joint within the limits
    the runs were computed for).
    """
    names = motions[0].joint_names
    F = _max_failures(motions)
    parts: list[dict[str, np.ndarray]] = []
    for b, sm in enumerate(motions):
        for i, c in enumerate(sm.components):
            K = c.points.shape[0]
            part = {"target": np.full(K, first + b), "component": np.full(K, i),
                    "station": np.arange(K), "arc": c.arc}
            points = sm.sheet.q(c.points)
            part.update({f"q_{n}": points[:, j] for j, n in enumerate(names)})
            part.update({f"rho_{n}": c.rho[:, j] for j, n in enumerate(names)})
            part.update({f"worst_f{f}": c.worst[:, f - 1] for f in range(1, F + 1)})
            inside = inside_limits(c.points, sm.lower, sm.upper, sm.periodic)
            part.update(sigma_min=c.sigma_min, manipulability=c.manipulability,
                        inside_limits=np.asarray(inside.all(axis=1)))
            parts.append(part)
    if not parts:
        return {}
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


def merge_ranges(parts: list[JointRange], periodic: bool) -> tuple[JointRange, ...]:
    """Union of ranges of one joint as disjoint ranges, in order of their lower end.

    On the circle (``periodic``), each range is (start in [-pi, pi), width); the union is
    merged on the line over two turns and the copies folded back. A merged range is
    certified (exact) only where every part it merges is (an inner approximation among them
    may reach beyond the others' certified ends); a full circle is exact either way.
    """
    if not parts:
        return ()
    joint = parts[0].joint
    if any(p.full for p in parts):
        return (JointRange(joint, -np.pi, np.pi, True),)
    if periodic:
        starts = [(p.lower + np.pi) % TWO_PI - np.pi for p in parts]
        ivs = sorted((a, a + p.width, p.certified, p.exact) for a, p in zip(starts, parts))
        ivs += [(lo + TWO_PI, hi + TWO_PI, c, e) for lo, hi, c, e in ivs]
    else:
        ivs = sorted((p.lower, p.upper, p.certified, p.exact) for p in parts)
    merged: list[list] = []
    for lo, hi, cert, ex in ivs:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
            merged[-1][2] = merged[-1][2] and cert
            merged[-1][3] = merged[-1][3] and ex
        else:
            merged.append([lo, hi, cert, ex])
    if not periodic:
        return tuple(JointRange(joint, lo, hi, certified=bool(c), exact=bool(e))
                     for lo, hi, c, e in merged)
    if any(hi - lo >= TWO_PI for lo, hi, _, _ in merged):
        return (JointRange(joint, -np.pi, np.pi, True),)
    first = [m for m in merged if m[0] < np.pi]
    # a range whose copy one turn up lies inside another is the wrapped end of that one
    keep = [(lo, hi, c, e) for lo, hi, c, e in first
            if not any(a <= lo + TWO_PI and hi + TWO_PI <= b and b - a > hi - lo + 1e-12
                       for a, b, _, _ in merged)]
    return tuple(JointRange(joint, lo, hi, certified=bool(c), exact=bool(e))
                 for lo, hi, c, e in keep)
