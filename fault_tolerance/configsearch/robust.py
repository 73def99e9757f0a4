"""Robustness of a configuration: the worst-case rho over a ball of joint perturbations.

The best worst-case rho of real arms often sits next to a singularity, where a small joint
error loses most of it. :func:`robust_worst` samples ``samples`` perturbations uniformly in
the box |dq_i| <= radius (each joint independently; seeded; clipped into the joint limits,
periodic joints wrapped) and evaluates them with the batch kernel
(:func:`fault_tolerance.robot.worst_case.worst_case`). The robust value of level f is the *sampled*
minimum of worst_f over the perturbed configurations (a sampled estimate, an upper bound
on the true minimum over the ball). A singular perturbed configuration counts as rho = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import concatenate
from fault_tolerance.engine.budget import timed_slices
from fault_tolerance.optimize.level import solve_level
from fault_tolerance.optimize.problem import Problem, SolverOptions
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import JointBox
from fault_tolerance.sampling.seeds import generator

#: Default radius of the perturbation ball (radians, metres for prismatic joints).
DEFAULT_RADIUS = 0.01
#: Largest radius (a wider box is wrapped into the joint space anyway; 1e308 overflowed the
#: uniform draw).
MAX_RADIUS = 1e6
#: Default number of sampled perturbations.
DEFAULT_SAMPLES = 2000
#: Most perturbations of the robust worst case (held at once; stop 40's audit: 1e9 asked for
#: a (10^9, n) array).
MAX_ROBUST_SAMPLES = 1_000_000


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
        requested: the perturbations asked for (``samples`` is fewer where a time limit
            stopped the sampling; 0: not recorded).
    """

    radius: float
    samples: int
    seed: int
    worst: np.ndarray
    median: np.ndarray
    min_manipulability: float
    singular: int
    requested: int = 0

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "radius": self.radius,
            "samples": self.samples,
            "requested": self.requested or self.samples,
            "seed": self.seed,
            "method": "sampled",
            "worst": self.worst.tolist(),
            "median": self.median.tolist(),
            "min_manipulability": self.min_manipulability,
            "singular": self.singular,
        }


def perturbations(space: JointBox, q: np.ndarray, radius: float, samples: int,
                  seed: int, *index: int, name: str = "search.robust") -> np.ndarray:
    """(samples, n) configurations q + dq, dq uniform in [-radius, radius]^n, in the space.

    dq is drawn from stream ``(seed, name, *index)`` (:mod:`fault_tolerance.sampling.seeds`);
    the first rows of a larger draw are a smaller draw.
    """
    rng = generator(seed, name, *index)
    dq = rng.uniform(-radius, radius, size=(int(samples), space.n))
    return space.wrap(np.asarray(q, dtype=float)[None, :] + dq)


def robust_worst(
    mech: Mechanism,
    space: JointBox,
    q: np.ndarray,
    max_failures: int,
    radius: float = DEFAULT_RADIUS,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    deadline: float | None = None,
    *,
    check: bool = False,
) -> Robustness:
    """The sampled worst case over the perturbation box around q (see the module docstring).

    The perturbations are evaluated in chunks; past ``deadline`` (a ``time.perf_counter()``
    value) no further chunk starts, so a search's time limit also bounds this report, and
    :attr:`Robustness.samples` says how many perturbations were evaluated (at least one
    chunk, always including the first ones drawn from the seed).

    Args:
        mech: the mechanism.
        space: the search space (limits, periodic joints).
        q: (n,) the configuration.
        max_failures: K; levels f > r have rho = 0.
        radius: half-width of the box, rad (m for prismatic joints); 0 evaluates q only.
        samples: number of perturbations (>= 1).
        seed: seed of the perturbations (stream ``"search.robust"``).
        deadline: ``time.perf_counter()`` value after which no further chunk starts.
        check: draw from :func:`refine_robust`'s check stream instead (samples the
            scenario rounds never saw).
    """
    K = int(max_failures)
    if radius <= 0:
        Q = np.asarray(q, dtype=float)[None, :]
    elif check:
        Q = perturbations(space, q, float(radius), int(samples), seed, 0,
                          name="search.robust.refine")
    else:
        Q = perturbations(space, q, float(radius), int(samples), seed)
    Kr = min(K, mech.r)
    from fault_tolerance.configsearch.screen import _chunk

    chunk = _chunk(mech, tuple(range(1, Kr + 1)))
    parts = [worst_case(mech, Q[start:stop], max_failures=Kr, chunk_size=chunk,
                        singular_values=False)
             for start, stop in timed_slices(len(Q), chunk, deadline)]
    wc = concatenate(parts)
    requested = len(Q)
    Q = Q[: len(wc)]
    worst = np.zeros((len(Q), K))
    worst[:, :Kr] = np.nan_to_num(wc.worst, nan=0.0)
    return Robustness(
        radius=float(radius),
        samples=len(Q),
        requested=requested,
        seed=int(seed),
        worst=worst.min(axis=0),
        median=np.median(worst, axis=0),
        min_manipulability=float(np.nanmin(np.where(wc.singular, 0.0, wc.manipulability))),
        singular=int(np.sum(wc.singular)),
    )


#: Rounds of the scenario refinement of ``objective="robust"``.
ROBUST_ROUNDS = 3
#: Worst sampled perturbations added as scenarios per round.
ROBUST_SCENARIOS = 6


class ScenarioProblem(Problem):
    """One level: the worst rho1 over a set of perturbations dq of q (the scenarios).

    The merit stacks rho_S(q + dq)^2 / b^2 of every single failure S and scenario dq (one
    cached evaluator per scenario); the dexterity floor is kept at q itself.
    """

    options = SolverOptions(max_iter=100, ftol=1e-10)

    def __init__(self, mech: Mechanism, space: JointBox, floor: Any = None):
        """The scenario set starts with dq = 0."""
        from fault_tolerance.configsearch.evaluator import Evaluator

        self.mech, self.space = mech, space
        self.floor = floor if floor is not None and floor.active else None
        self.deltas: list[np.ndarray] = []
        self.evaluators: list[Evaluator] = []
        self.add(np.zeros(space.n))

    def add(self, delta: np.ndarray) -> None:
        """Add the scenario dq = ``delta``."""
        from fault_tolerance.configsearch.evaluator import Evaluator

        self.deltas.append(np.asarray(delta, dtype=float))
        self.evaluators.append(Evaluator(self.mech, (1,)))

    @property
    def depth(self) -> int:
        """One level."""
        return 1

    def values(self, x: np.ndarray) -> tuple[float, ...]:
        """The worst rho1 over the scenarios."""
        return (float(np.sqrt(max(float(self.merit_values(x, 0).min()), 0.0)
                              * self.evaluators[0].scale[1])),)

    def merit(self, x: np.ndarray, level: int) -> tuple[np.ndarray, np.ndarray]:
        """rho_S(q + dq)^2 / b^2 for every S and scenario, with the gradients."""
        evs = [ev(self.space.wrap(x + d)) for d, ev in zip(self.deltas, self.evaluators)]
        scale = self.evaluators[0].scale[1]
        return (np.concatenate([e.rho2[1] for e in evs]) / scale,
                np.vstack([e.grad[1] for e in evs]) / scale)

    def merit_floor(self, level: int, value: float) -> float:
        """Unused (one level)."""
        return value**2 / self.evaluators[0].scale[1]

    def lower(self, level: int, value: float) -> float:
        """Unused (one level)."""
        return value

    def bounds(self) -> list[tuple[float | None, float | None]]:
        """The joint limits."""
        return self.space.scipy_bounds()

    def inequality(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The dexterity floor at q."""
        return None if self.floor is None else self.floor.constraints(self.evaluators[0](x))

    def retract(self, x: np.ndarray) -> np.ndarray:
        """Periodic joints wrapped, limits clipped."""
        return self.space.wrap(x)

    def feasible(self, x: np.ndarray) -> bool:
        """Above the dexterity floor (to 1e-6 relative)."""
        if self.floor is None:
            return True
        e0 = self.evaluators[0](x)
        return bool(self.floor.satisfied(np.exp(e0.log_w), e0.sigma_min, slack=1e-6))


def refine_robust(
    mech: Mechanism,
    space: JointBox,
    q: np.ndarray,
    floor: Any = None,
    radius: float = DEFAULT_RADIUS,
    samples: int = 512,
    seed: int = 0,
    rounds: int = ROBUST_ROUNDS,
    scenarios: int = ROBUST_SCENARIOS,
) -> np.ndarray:
    """Raise the sampled worst-case rho1 over the perturbation box around q (scenarios).

    A sampled (scenario) method, not a bound: each round samples ``samples``
    perturbations dq at the current q with the batch kernel, adds the ``scenarios`` worst
    ones to the scenario set (dq = 0 is always in it), and solves

        maximize t  subject to  rho_S(q + dq)^2 / b^2 >= t  for every S and scenario dq,

    (plus the dexterity floor at q) with the one level solver
    (:func:`fault_tolerance.optimize.solve_level` on a :class:`ScenarioProblem`: SLSQP with
    the analytic gradients, never ending below its start on the scenario set). The result
    is kept only if its sampled worst case (fresh samples) is better than the start's.

    Args:
        mech: the mechanism.
        space: the search space.
        q: (n,) start (a local optimum of rho).
        floor: optional :class:`~fault_tolerance.configsearch.floor.DexterityFloor`.
        radius: half-width of the perturbation box.
        samples: perturbations sampled per round.
        seed: seed of the perturbations (stream ``"search.robust.refine"``: index 0 the
            check samples, r + 1 the samples of round r).
        rounds: scenario rounds.
        scenarios: worst perturbations added per round.

    Returns:
        (n,) the refined configuration.
    """
    q = space.wrap(np.asarray(q, dtype=float))
    problem = ScenarioProblem(mech, space, floor)

    def value(x: np.ndarray) -> float:
        return robust_worst(mech, space, x, 1, radius, samples, seed, check=True).worst[0]

    best_q, best_v = q, value(q)
    for r in range(int(rounds)):
        Q = perturbations(space, q, radius, samples, seed, r + 1, name="search.robust.refine")
        worst = np.nan_to_num(
            worst_case(mech, Q, max_failures=1, singular_values=False).worst[:, 0], nan=0.0)
        for i in np.argsort(worst)[: int(scenarios)]:
            problem.add(Q[i] - q)
        q = solve_level(problem, q, 0, {}).x
        v = value(q)
        if v > best_v:
            best_q, best_v = q, v
    return best_q
