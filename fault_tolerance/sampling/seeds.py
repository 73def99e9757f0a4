"""Named random streams: every seeded draw of the package comes from one table.

A stream is ``numpy.random.SeedSequence(seed, spawn_key=(STREAMS[name], *index))``: the
user's seed is the entropy, and the stream's number in :data:`STREAMS` (then an optional
index, such as a map chunk or a search stage) is the spawn key. So
``stream(s, name, *index)`` is exactly the child ``SeedSequence(s).spawn(...)`` would give
at that position: streams of different names or indices are statistically independent for
any seed (SeedSequence hashes the whole key); no constant is added to a seed, so one seed's
stream is never another seed's; and a stream depends on (seed, name, index) alone, so any
worker in any order draws the same bits.

The numbers are part of the output contract: changing one changes every seeded result
drawn from that stream. Add new names at the end with new numbers.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.errors import InputError

#: Stream name -> spawn-key number (never reuse or renumber one).
STREAMS: dict[str, int] = {
    "map": 1,  # joint-space samples of map and rank, index (chunk,)
    "search.starts": 2,  # unscreened starts (screen=0 or a pose), index (Sobol block,)
    "search.screen": 3,  # the screening sample (both stages: one Sobol sequence)
    "search.climb": 4,  # the hill-climb steps, index (stage,)
    "search.explore": 5,  # differential evolution, index (run,)
    "search.floor": 6,  # median-w(J) sample of the default floor when nothing is screened
    "search.robust": 7,  # perturbations of the reported (sampled) robust worst case
    "search.robust.refine": 8,  # refine_robust: index (0,) the check, (r + 1,) round r
    "pilot": 9,  # the pilot sample of the structural free-swinging check
    "rank.orders": 10,  # rank's random column orders
    "analyze.nearby": 11,  # analyze's nearby regular configuration (seed 0)
    "manifolds.seeds": 12,  # inverse-kinematics seeds of the self-motion manifolds
    "manifolds.walk": 13,  # random walks on sampled manifolds (r >= 2), index (target,)
    "robot.nominal": 14,  # the rays and scale sample of the nominal rule (seed 0)
    "ftw.prefilter": 15,  # configurations inside the artificial limits (candidate cells)
    "ftw.starts": 16,  # multi-start of the artificial-limit and design optimizations
    "ftw.locks": 17,  # lock values of two locked joints, index (pair,)
    "ftw.reach": 18,  # starts of the bounded and locked inverse kinematics
}


def stream(seed: int, name: str, *index: int) -> np.random.SeedSequence:
    """The ``SeedSequence`` of stream ``name`` (see :data:`STREAMS`) for ``seed``.

    Args:
        seed: the user's seed, a whole number >= 0 (any size).
        name: a key of :data:`STREAMS`.
        *index: whole numbers >= 0 that split the stream (chunk, stage, run, block).

    Raises:
        InputError: an unknown stream name.
    """
    try:
        number = STREAMS[name]
    except KeyError:
        raise InputError(f"unknown random stream {name!r}; streams: {', '.join(STREAMS)}") \
            from None
    return np.random.SeedSequence(int(seed), spawn_key=(number, *(int(i) for i in index)))


def generator(seed: int, name: str, *index: int) -> np.random.Generator:
    """A ``numpy.random.Generator`` on :func:`stream` ``(seed, name, *index)``."""
    return np.random.default_rng(stream(seed, name, *index))


__all__ = ["STREAMS", "generator", "stream"]
