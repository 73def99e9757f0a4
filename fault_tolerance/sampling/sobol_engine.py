"""Scrambled Sobol points in numpy: scipy's sequence (its qmc ``Sobol``), bit for bit.

``scipy.stats`` costs 1.3-1.8 s to import (its distributions), and every map, rank and
search process and every Dask worker paid it for one Sobol call. This is the same
sequence in numpy, without that import: scipy's construction (scipy/stats/_qmc.py and
_sobol.pyx, 1.15-1.17), step by step:

- direction numbers: Joe and Kuo's new-joe-kuo-6.21201 (criterion D(6); S. Joe and
  F. Y. Kuo, ACM TOMS 29(1), 2003), the first :data:`SHIPPED_DIMENSIONS` dimensions of
  scipy's table in ``data/sobol_directions.npz``, expanded to 30 bits by the recurrence
  of Bratley and Fox (ACM TOMS 14(1), 1988, p. 90);
- scrambling: a generator spawned from the given one (scipy's ``_rng_spawn``) draws the
  digital shift (d x 30 bits) and then the lower-triangular matrices of the linear matrix
  scramble (d x 30 x 30 bits, unit diagonal), applied to the direction numbers;
- point k is the shift XOR the direction numbers of the set bits of the Gray code
  g(k) = k ^ (k >> 1) (the recursion scipy runs point by point, in closed form, so a
  fast-forward is free), times 2^-30. With k = h 2^10 + l, g(k) = g(h 2^10) ^ g(l): a table
  of the 1,024 low parts (built by doubling, the reflection g(2^c + j) = 2^c ^ g(2^c - 1 - j))
  and one XOR per point.

tests/sampling/test_sampling.py checks it against scipy for several dimensions, seeds, starts and
counts. Dimensions above :data:`SHIPPED_DIMENSIONS` use scipy itself.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

#: Bits of every point (scipy's default): 2^30 points per sequence.
BITS = 30
#: Dimensions whose direction numbers ship with the package (scipy has 21,201).
SHIPPED_DIMENSIONS = 1111
_DATA = Path(__file__).with_name("data") / "sobol_directions.npz"
#: Low bits of the point index served by the table of :meth:`ScrambledSobol.points`.
_LOW = 10


@lru_cache(maxsize=1)
def _table() -> tuple[np.ndarray, np.ndarray]:
    """(poly (D,), vinit (D, 18)) of the shipped dimensions (read only)."""
    with np.load(_DATA) as data:
        poly, vinit = data["poly"].astype(np.uint64), data["vinit"].astype(np.uint64)
    poly.flags.writeable = vinit.flags.writeable = False
    return poly, vinit


@lru_cache(maxsize=64)
def directions(dim: int) -> np.ndarray:
    """The (dim, BITS) unscrambled direction numbers v_dj (uint64; read only)."""
    poly, vinit = _table()
    v = np.zeros((dim, BITS), dtype=np.uint64)
    v[0] = 1
    for d in range(1, dim):
        p = int(poly[d])
        m = p.bit_length() - 1
        v[d, :m] = vinit[d, :m]
        for j in range(m, BITS):
            new = int(v[d, j - m])
            for k in range(m):
                if (p >> (m - 1 - k)) & 1:
                    new ^= int(v[d, j - k - 1]) << (k + 1)
            v[d, j] = new
    v <<= np.arange(BITS - 1, -1, -1, dtype=np.uint64)  # column j times 2^(BITS - 1 - j)
    v.flags.writeable = False
    return v


def _parity(x: np.ndarray) -> np.ndarray:
    """Parity (0 or 1) of the bits of each uint64 of ``x``."""
    x = x.copy()
    for shift in (32, 16, 8, 4, 2, 1):
        x ^= x >> np.uint64(shift)
    return x & np.uint64(1)


def _scramble(v: np.ndarray, ltm: np.ndarray) -> np.ndarray:
    """The linear matrix scramble of direction numbers v (d, BITS) by ltm (d, BITS, BITS).

    Bit BITS - 1 - p of the new v_dj is the parity of row p of ltm_d (its entry i the bit
    BITS - 1 - i) AND v_dj: scipy's ``_cscramble``.
    """
    weights = np.uint64(1) << np.arange(BITS - 1, -1, -1, dtype=np.uint64)
    rows = (ltm.astype(np.uint64) * weights).sum(axis=2, dtype=np.uint64)  # (d, p)
    bits = _parity(rows[:, :, None] & v[:, None, :])  # (d, p, j)
    return (bits << np.arange(BITS - 1, -1, -1, dtype=np.uint64)[None, :, None]).sum(
        axis=1, dtype=np.uint64)


class ScrambledSobol:
    """The points of scipy's ``Sobol(dim, scramble=True, rng=rng)``, in numpy.

    Args:
        dim: dimension, 1..SHIPPED_DIMENSIONS.
        rng: the numpy Generator scipy would be given (it is not advanced: a child is
            spawned from its SeedSequence, as scipy does).
    """

    def __init__(self, dim: int, rng: np.random.Generator):
        bit_gen = rng.bit_generator
        seq = bit_gen.seed_seq
        if not isinstance(seq, np.random.SeedSequence):
            raise TypeError("the generator's seed sequence cannot spawn (not a SeedSequence)")
        child = np.random.Generator(type(bit_gen)(seq.spawn(1)[0]))
        shift_bits = child.integers(2, size=(dim, BITS), dtype=np.uint32)
        self.shift = (shift_bits.astype(np.uint64) << np.arange(BITS, dtype=np.uint64)).sum(
            axis=1, dtype=np.uint64)
        ltm = np.tril(child.integers(2, size=(dim, BITS, BITS), dtype=np.uint32))
        ltm[:, np.arange(BITS), np.arange(BITS)] = 1
        self.v = _scramble(directions(dim), ltm)  # (dim, BITS)
        self.dim = int(dim)
        self.num_generated = 0
        self._table = self._low_table()

    def _xor(self, gray: np.ndarray) -> np.ndarray:
        """XOR of the direction numbers of the set bits of each Gray code (B,) -> (B, dim)."""
        out = np.zeros((gray.size, self.dim), dtype=np.uint64)
        for c in range(BITS):
            on = ((gray >> np.uint64(c)) & np.uint64(1)).astype(bool)
            if on.any():
                out[on] ^= self.v[:, c]
        return out

    def _low_table(self) -> np.ndarray:
        """(2^_LOW, dim) the XOR of the Gray code of every low part l < 2^_LOW."""
        T = np.zeros((1 << _LOW, self.dim), dtype=np.uint64)
        for c in range(_LOW):
            half = 1 << c
            T[half : 2 * half] = T[half - 1 :: -1][:half] ^ self.v[:, c]
        return T

    def points(self, start: int, count: int) -> np.ndarray:
        """Points start .. start + count - 1 of the sequence, (count, dim) in [0, 1)."""
        k = np.arange(start, start + count, dtype=np.uint64)
        high = k >> np.uint64(_LOW)
        first = int(high[0]) if count else 0
        heads = np.arange(first, int(high[-1]) + 1 if count else first, dtype=np.uint64)
        heads <<= np.uint64(_LOW)
        out = self._xor(heads ^ (heads >> np.uint64(1)))[(high - np.uint64(first)).astype(
            np.intp)]
        out ^= self._table[(k & np.uint64((1 << _LOW) - 1)).astype(np.intp)]
        out ^= self.shift
        return out.astype(np.float64) * (1.0 / 2**BITS)

    def fast_forward(self, count: int) -> ScrambledSobol:
        """Skip ``count`` points (as scipy's ``fast_forward``)."""
        self.num_generated += int(count)
        return self

    def random(self, count: int) -> np.ndarray:
        """The next ``count`` points (as scipy's ``random``)."""
        out = self.points(self.num_generated, int(count))
        self.num_generated += int(count)
        return out


__all__ = ["BITS", "SHIPPED_DIMENSIONS", "ScrambledSobol", "directions"]
