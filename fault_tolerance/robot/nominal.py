"""The nominal configuration of a robot: inside its joint limits and regular.

One rule for every kinematic source (URDF, example-robot-data, DH tables): the robot's
reference configuration (a URDF's neutral or SRDF posture, a DH table's q = 0) is clipped
into the joint limits; when the Jacobian is ill-conditioned there (the scaled Jacobian
has sigma_min < :data:`NOMINAL_RCOND` sigma_max: a straight arm, aligned wrist axes), the
nominal configuration is the nearest one that is regular by that rule, and the mechanism
says so (:attr:`~fault_tolerance.robot.mechanism.Mechanism.nominal_note`).

The scaled Jacobian divides each task row by a fixed scale, the root mean square of that
row over :data:`SCALE_SAMPLES` seeded configurations of the joint box (so metres and
radians weigh alike whatever the arm's size). The scales do not depend on q: unlike an
equilibration at q, which turns a row that vanishes at a straight arm and is tiny next to
it into a unit row, the measure is continuous and a configuration 1e-11 rad from a
singularity stays ill-conditioned.

The nearest regular configuration is found in three steps, deterministic and vectorized:
rays from the reference along the 2n joint axes (both signs) and :data:`RAY_COUNT` seeded
random directions, each probed at :data:`RADII` (clipped into the limits); bisection on the
:data:`REFINED` rays that become regular soonest; then, from the :data:`POLISHED` nearest
ray ends, linearized projections (minimum-norm steps onto the linearized boundary rcond =
:data:`NOMINAL_RCOND`, halved when they overshoot), each kept only when it is regular, inside
the limits and nearer, after a cone search around each (rays in a narrowing cone about its
direction, bisected: no gradient, so it also works where the two smallest singular values
meet). Distances are Euclidean in joint space (radians, metres). It is a
local method: ``tests/robot/test_nominal.py`` checks that no regular configuration lies in the
ball of 0.9 times its distance (4,000 samples) for the xArm7 and the iiwa.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.sampling.seeds import generator

__all__ = ["NOMINAL_RCOND", "nearest_regular", "row_scales", "scaled_rcond",
           "with_regular_nominal"]

#: A configuration is regular for the nominal rule when the scaled Jacobian has
#: sigma_min >= NOMINAL_RCOND x sigma_max (condition number <= 100).
NOMINAL_RCOND = 0.01
#: Configurations whose RMS rows give the row scales.
SCALE_SAMPLES = 256
#: Random ray directions (besides the 2n joint axes).
RAY_COUNT = 256
#: Probe radii along each ray (radians or metres).
RADII = np.geomspace(1e-3, np.pi, 40)
#: Rays refined by bisection, and the bisection steps.
REFINED, BISECTIONS = 16, 24
#: Ray ends polished by linearized projections, the steps of each, and the halvings of a
#: step that lands off the regular set or farther.
POLISHED, PROJECTIONS, HALVINGS = 2, 12, 4


def row_scales(mech: Any) -> np.ndarray:
    """(m,) the RMS of each task row of the Jacobian over the scale sample (1 for a zero row).

    :data:`SCALE_SAMPLES` uniform configurations of the joint box
    (:func:`~fault_tolerance.sampling.box.joint_box`), seed 0 of stream ``robot.nominal``.
    """
    from fault_tolerance.sampling.box import joint_box

    box = joint_box(mech)
    rng = generator(0, "robot.nominal", 1)
    qs = box.lower + (box.upper - box.lower) * rng.random((SCALE_SAMPLES, mech.n))
    rms = np.sqrt(np.mean(np.square(mech.jacobians(qs)), axis=(0, 2)) * mech.n)
    return np.where(rms > 0, rms, 1.0)


def scaled_rcond(jacobians: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """sigma_min / sigma_max of each (m, n) Jacobian of a (B, m, n) stack, rows / ``scales``.

    A non-finite member gives 0.
    """
    J = np.asarray(jacobians, dtype=float) / np.asarray(scales, dtype=float)[:, None]
    ok = np.isfinite(J).all(axis=(1, 2))
    out = np.zeros(J.shape[0])
    if ok.any():
        s = np.linalg.svd(J[ok], compute_uv=False)
        out[ok] = np.where(s[:, 0] > 0, s[:, -1] / np.where(s[:, 0] > 0, s[:, 0], 1.0), 0.0)
    return out


def _rcond(mech: Any, qs: np.ndarray) -> np.ndarray:
    return scaled_rcond(mech.jacobians(np.atleast_2d(qs)), _scales(mech))


def _scales(mech: Any) -> np.ndarray:
    """The row scales of ``mech`` (computed once per mechanism object)."""
    key = id(mech)
    hit = _SCALES.get(key)
    if hit is None or hit[0] is not mech:
        hit = (mech, row_scales(mech))
        _SCALES.clear()  # one mechanism at a time: the nominal rule runs at load
        _SCALES[key] = hit
    return hit[1]


_SCALES: dict[int, tuple[Any, np.ndarray]] = {}


def _first_regular(mech: Any, q: np.ndarray, dirs: np.ndarray, target: float
                   ) -> np.ndarray:
    """Per ray, the index of the first regular probe radius (len(RADII) when none)."""
    pts = np.clip(q + RADII[None, :, None] * dirs[:, None, :], mech.lower, mech.upper)
    ok = (_rcond(mech, pts.reshape(-1, q.size)) >= target).reshape(len(dirs), RADII.size)
    return np.where(ok.any(axis=1), np.argmax(ok, axis=1), RADII.size)


def _bisect(mech: Any, q: np.ndarray, dirs: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            target: float, steps: int = BISECTIONS) -> np.ndarray:
    """The regular end of [lo, hi] along each ray after ``steps`` halvings."""
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        pts = np.clip(q + mid[:, None] * dirs, mech.lower, mech.upper)
        ok = _rcond(mech, pts) >= target
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    return np.clip(q + hi[:, None] * dirs, mech.lower, mech.upper)


#: Rounds of the cone search, rays per round, and the cone's first and last half-width.
CONE_ROUNDS, CONE_RAYS, CONE_WIDTH = 6, 128, (0.6, 0.03)
#: Bisection steps of a cone ray (the interval is 1.5 times the current distance).
CONE_BISECTIONS = 14


def _cone(mech: Any, q: np.ndarray, best: np.ndarray, target: float, rng: Any) -> np.ndarray:
    """Rays in a narrowing cone around the direction of ``best``, each bisected; the nearest.

    Derivative-free, so it also works where the two smallest singular values meet (a
    straight iiwa has two), which a gradient step does not see.
    """
    for width in np.geomspace(CONE_WIDTH[0], CONE_WIDTH[1], CONE_ROUNDS):
        d = np.linalg.norm(best - q)
        if not d > 0:
            break
        u = (best - q) / d
        dirs = u + width * rng.standard_normal((CONE_RAYS, q.size))
        dirs /= np.linalg.norm(dirs, axis=1)[:, None]
        ends = _bisect(mech, q, dirs, np.zeros(CONE_RAYS), np.full(CONE_RAYS, 1.5 * d), target,
                       CONE_BISECTIONS)
        ends = ends[_rcond(mech, ends) >= target]
        if len(ends):
            k = int(np.argmin(np.linalg.norm(ends - q, axis=1)))
            if np.linalg.norm(ends[k] - q) < d:
                best = ends[k]
    return best


def _project(mech: Any, q: np.ndarray, best: np.ndarray, target: float) -> np.ndarray:
    """Linearized projections of ``best`` onto the boundary nearest ``q`` (kept if better).

    Each step goes to the point nearest ``q`` on the linearized boundary rcond = target
    (a minimum-norm correction); a step that lands off the regular set or no nearer is
    halved (up to :data:`HALVINGS` times) before the polish stops.
    """
    h = 1e-6
    goal = np.log(target * 1.001)
    for _ in range(PROJECTIONS):
        probe = np.vstack([best, best + h * np.eye(q.size)])
        phi = np.log(np.maximum(_rcond(mech, probe), 1e-300))
        g = (phi[1:] - phi[0]) / h
        gg = float(g @ g)
        if not (np.isfinite(gg) and gg > 0):
            break
        step = q + g * (goal - phi[0] - g @ (q - best)) / gg - best
        for _ in range(HALVINGS + 1):
            cand = np.clip(best + step, mech.lower, mech.upper)
            if (_rcond(mech, cand)[0] >= target
                    and np.linalg.norm(cand - q) < np.linalg.norm(best - q) - 1e-12):
                break
            step = 0.5 * step
        else:
            break
        best = cand
    return best


def nearest_regular(mech: Any, q: Any, target: float = NOMINAL_RCOND) -> np.ndarray | None:
    """The nearest configuration to ``q`` (inside the limits) with rcond >= ``target``.

    Args:
        mech: a mechanism with a kinematic model.
        q: (n,) the configuration to start from (clipped into the limits first).
        target: the rcond of the row-equilibrated Jacobian to reach.

    Returns:
        (n,) the configuration (``q`` itself when it is regular), or None when no probe
        of any ray is regular (an arm that never spans its task, e.g. a planar arm
        analyzed in the spatial task).
    """
    q = np.clip(np.asarray(q, dtype=float), mech.lower, mech.upper)
    if _rcond(mech, q)[0] >= target:
        return q
    n = q.size
    rng = generator(0, "robot.nominal")
    rand = rng.standard_normal((RAY_COUNT, n))
    dirs = np.vstack([np.eye(n), -np.eye(n), rand / np.linalg.norm(rand, axis=1)[:, None]])
    first = _first_regular(mech, q, dirs, target)
    if first.min() >= RADII.size:
        return None
    top = np.argsort(first, kind="stable")[:REFINED]
    top = top[first[top] < RADII.size]
    hi = RADII[first[top]]
    lo = np.where(first[top] > 0, RADII[np.maximum(first[top] - 1, 0)], 0.0)
    ends = _bisect(mech, q, dirs[top], lo, hi, target)
    ends = ends[_rcond(mech, ends) >= target]
    near = ends[np.argsort(np.linalg.norm(ends - q, axis=1), kind="stable")[:POLISHED]]
    polished = np.array([_project(mech, q, _cone(mech, q, e, target, rng), target)
                         for e in near])
    return polished[np.argmin(np.linalg.norm(polished - q, axis=1))]


def _describe(mech: Any, reference: np.ndarray, q: np.ndarray, rcond: float | None) -> str:
    """The note of a nominal configuration that differs from the reference.

    ``rcond``: the reference's (clipped) rcond when q is the nearest regular configuration,
    None when q is the reference clipped into the limits.
    """
    moved = np.flatnonzero(np.abs(q - reference) > 1e-12)
    shown = [i for i in moved if abs(q[i] - reference[i]) >= 1e-4] or list(moved)
    if rcond is None:
        return ("the reference configuration clipped into the joint limits ("
                + ", ".join(mech.joint_names[i] for i in moved) + ")")
    changes = ", ".join(f"{mech.joint_names[i]} {q[i] - reference[i]:+.3g}" for i in shown)
    return (f"the nearest regular configuration to the reference, which is "
            f"{'singular' if rcond < 1e-9 else 'ill-conditioned'} (rcond {rcond:.2g} < "
            f"{NOMINAL_RCOND:g} of J with rows at their RMS scale); "
            f"{np.linalg.norm(q - reference):.3g} away: {changes}")


def with_regular_nominal(mech: Any) -> Any:
    """The mechanism with q0 set by the nominal rule (module docstring) and a note on it.

    ``mech.q_reference`` (or, when unset, ``mech.q0``) is the reference. Constant-Jacobian
    mechanisms are returned as they are.
    """
    if not mech.has_kinematics:
        return mech
    reference = np.asarray(mech.q0 if mech.q_reference is None else mech.q_reference,
                           dtype=float)
    clipped = np.clip(reference, mech.lower, mech.upper)
    rcond = float(_rcond(mech, clipped)[0])
    q = None if rcond >= NOMINAL_RCOND else nearest_regular(mech, clipped)
    if q is None:  # regular, or nothing regular found: the reference within the limits
        q, rcond = clipped, None  # type: ignore[assignment]
    note = "" if np.array_equal(q, reference) else _describe(mech, reference, q, rcond)
    return mech.replacing(q0=q, q_reference=reference, nominal_note=note)
