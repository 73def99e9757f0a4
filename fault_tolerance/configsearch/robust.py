"""Robustness of a configuration: the worst-case rho over a ball of joint perturbations.

The best worst-case rho of real arms often sits next to a singularity, where a small joint
error loses most of it. :func:`robust_worst` samples ``samples`` perturbations uniformly in
the box |dq_i| <= radius (each joint independently; seeded; clipped into the joint limits,
periodic joints wrapped) and evaluates them with the batch kernel
(:func:`fault_tolerance.kernel.worst_case`). The robust value of level f is the *sampled*
minimum of worst_f over the perturbed configurations (a sampled estimate, an upper bound
on the true minimum over the ball). A singular perturbed configuration counts as rho = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernel import worst_case
from ..mechanism import Mechanism
from .sampling import SearchSpace

#: Default radius of the perturbation ball (radians, metres for prismatic joints).
DEFAULT_RADIUS = 0.01
#: Default number of sampled perturbations.
DEFAULT_SAMPLES = 2000


@dataclass(frozen=True, eq=False)
class Robustness:
    """The sampled worst case of a configuration over a ball of joint perturbations.

    Attributes:
        radius: half-width of the box |dq_i| <= radius (rad or m).
        samples: number of sampled perturbations.
        seed: the seed of the perturbations.
        worst: (K,) sampled minimum over the perturbations of the worst-case rho, f = 1..K.
        median: (K,) median over the perturbations of the worst-case rho.
        min_manipulability: the sampled minimum of w(J).
        singular: how many perturbed configurations were singular.
    """

    radius: float
    samples: int
    seed: int
    worst: np.ndarray
    median: np.ndarray
    min_manipulability: float
    singular: int

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "radius": self.radius,
            "samples": self.samples,
            "seed": self.seed,
            "method": "sampled",
            "worst": self.worst.tolist(),
            "median": self.median.tolist(),
            "min_manipulability": self.min_manipulability,
            "singular": self.singular,
        }


def perturbations(space: SearchSpace, q: np.ndarray, radius: float, samples: int,
                  seed: int) -> np.ndarray:
    """(samples, n) configurations q + dq, dq uniform in [-radius, radius]^n, in the space."""
    rng = np.random.default_rng(int(seed))
    dq = rng.uniform(-radius, radius, size=(int(samples), space.n))
    out = np.asarray(q, dtype=float)[None, :] + dq
    p = space.periodic
    out[:, p] = (out[:, p] + np.pi) % (2.0 * np.pi) - np.pi
    b = space.bounded
    out[:, b] = np.clip(out[:, b], space.lower[b], space.upper[b])
    return out


def robust_worst(
    mech: Mechanism,
    space: SearchSpace,
    q: np.ndarray,
    max_failures: int,
    radius: float = DEFAULT_RADIUS,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
) -> Robustness:
    """The sampled worst case over the perturbation box around q (see the module docstring).

    Args:
        mech: the mechanism.
        space: the search space (limits, periodic joints).
        q: (n,) the configuration.
        max_failures: K; levels f > r have rho = 0.
        radius: half-width of the box, rad (m for prismatic joints); 0 evaluates q only.
        samples: number of perturbations (>= 1).
        seed: seed of the perturbations.
    """
    K = int(max_failures)
    Q = perturbations(space, q, float(radius), int(samples), seed) if radius > 0 else (
        np.asarray(q, dtype=float)[None, :]
    )
    Kr = min(K, mech.r)
    wc = worst_case(mech, Q, max_failures=Kr)
    worst = np.zeros((len(Q), K))
    worst[:, :Kr] = np.nan_to_num(wc.worst, nan=0.0)
    return Robustness(
        radius=float(radius),
        samples=int(len(Q)),
        seed=int(seed),
        worst=worst.min(axis=0),
        median=np.median(worst, axis=0),
        min_manipulability=float(np.nanmin(np.where(wc.singular, 0.0, wc.manipulability))),
        singular=int(np.sum(wc.singular)),
    )
