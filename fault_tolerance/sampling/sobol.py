"""The one scrambled Sobol wrapper: points in [0, 1)^d from a named random stream.

Every quasi-random sample of the package (map and rank chunks, search screening and
starts, pilots) is a prefix or a slice of a scrambled Sobol sequence (LMS scrambling and a
digital shift, the sequence of ``scipy.stats.qmc.Sobol``) whose scrambling is drawn from a
:func:`~fault_tolerance.sampling.seeds.stream`. The points come from
:class:`~fault_tolerance.sampling.sobol_engine.ScrambledSobol`, scipy's sequence bit for
bit without importing ``scipy.stats`` (1.3-1.8 s); only :func:`_sampler` chooses, and only
above :data:`~fault_tolerance.sampling.sobol_engine.SHIPPED_DIMENSIONS` dimensions does it
use scipy itself.

The first 2^k points of a scrambled Sobol sequence, and every aligned block of 2^k points
after them, are balanced (a (t, k, d)-net); other counts are still low-discrepancy, only
not perfectly stratified (scipy's warning about it is silenced).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from fault_tolerance.sampling.seeds import stream
from fault_tolerance.sampling.sobol_engine import SHIPPED_DIMENSIONS, ScrambledSobol

#: Points of one scrambled sequence (scipy's limit is 2**30); a longer stream continues
#: with a new scrambling, drawn from the stream's next block index.
SOBOL_BLOCK = 2**30
#: Points drawn at a time by :func:`iter_sobol` (bounded memory for any count).
DRAW = 1024


def _sampler(dim: int, seeds: np.random.SeedSequence) -> Any:
    """A scrambled Sobol engine of dimension ``dim`` (``random(n)``, ``fast_forward(n)``).

    The engine spawns a child of the generator's ``SeedSequence`` (which counts its
    children), so it gets a fresh copy: the same ``seeds`` always give the same points.
    """
    fresh = np.random.SeedSequence(seeds.entropy, spawn_key=seeds.spawn_key,
                                   pool_size=seeds.pool_size)
    if int(dim) <= SHIPPED_DIMENSIONS:
        return ScrambledSobol(int(dim), np.random.default_rng(fresh))
    from scipy.stats import qmc

    return qmc.Sobol(int(dim), scramble=True, rng=np.random.default_rng(fresh))


def _draw(sampler: Any, count: int) -> np.ndarray:
    with warnings.catch_warnings():  # counts need not be powers of 2
        warnings.simplefilter("ignore", UserWarning)
        return sampler.random(int(count))


def sobol(dim: int, count: int, seeds: np.random.SeedSequence, start: int = 0) -> np.ndarray:
    """Points ``start .. start + count - 1`` of the scrambled Sobol sequence of ``seeds``.

    Args:
        dim: dimension d >= 1.
        count: number of points >= 0 (``start + count <= SOBOL_BLOCK``).
        seeds: the stream the scrambling is drawn from.
        start: index of the first point (a later slice of the same sequence).

    Returns:
        (count, dim) points in [0, 1).
    """
    if int(start) + int(count) > SOBOL_BLOCK:
        raise ValueError(f"a Sobol sequence has {SOBOL_BLOCK} points; use iter_sobol")
    sampler = _sampler(dim, seeds)
    if start:
        sampler.fast_forward(int(start))
    return _draw(sampler, count)


def iter_sobol(dim: int, seed: int, name: str, *index: int) -> Iterator[np.ndarray]:
    """Blocks of at most :data:`DRAW` points of stream ``(seed, name, *index)``, without end.

    The first :data:`SOBOL_BLOCK` points are ``sobol(dim, ., stream(seed, name, *index, 0))``;
    the next ones continue with the scrambling of block index 1, and so on, so the memory
    does not grow with the number of points drawn.
    """
    block = 0
    while True:
        sampler = _sampler(dim, stream(seed, name, *index, block))
        for _ in range(SOBOL_BLOCK // DRAW):
            yield _draw(sampler, DRAW)
        block += 1


def unit_chunk(dim: int, seed: int, chunk: int, size: int) -> np.ndarray:
    """The (size, dim) points in [0, 1) of map chunk ``chunk``: from (seed, chunk) alone.

    Chunk ``c`` is the first ``size`` points of the sequence of ``stream(seed, "map", c)``:
    a full randomized QMC set of its own (balanced when ``size`` is a power of two), so the
    union over chunks is an unbiased estimate of any joint-space average, and any worker,
    in any order, on any backend, draws the same bits.
    """
    return sobol(dim, size, stream(seed, "map", chunk))


__all__ = ["DRAW", "SOBOL_BLOCK", "iter_sobol", "sobol", "unit_chunk"]
