"""cos q and sin q on the fused kernel's lanes: :mod:`fault_tolerance.core.trig`, compiled.

The numpy chain's reduction and polynomials (:func:`fault_tolerance.core.trig.cos_sin`),
the same operations in the same order, so the compiled chain's Jacobians are the numpy
chain's bit for bit; a loop over the lanes that LLVM turns into SIMD instructions (about 4 ns
per value, inside the kernel's threads, where numpy's tan(q / 2) had cost 140 ns of a Panda
configuration's 420, serial, before the threads started).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

from numba import njit

from fault_tolerance.batch.numba_sigma import _JIT
from fault_tolerance.core.trig import COS, D1, D2, D3, REDUCED, ROUND, SIN, TWO_OVER_PI

S0, S1, S2, S3, S4, S5 = SIN
C0, C1, C2, C3, C4, C5 = COS


@njit(**_JIT)
def cos_sin_lanes(q, nb, sign, cs):
    """cs[0, b] = cos q[b], cs[1, b] = sign * sin q[b] for the first ``nb`` lanes.

    Args:
        q: (L,) joint values (radians), finite.
        nb: lanes in use.
        sign: +1 or -1 (an exact factor: the joint axis' direction).
        cs: (2, L) output.
    """
    for b in range(nb):
        x = q[b]
        k = (x * TWO_OVER_PI + ROUND) - ROUND
        z = ((x - k * D1) - k * D2) - k * D3
        zz = z * z
        s = ((((S0 * zz + S1) * zz + S2) * zz + S3) * zz + S4) * zz + S5
        s = z + (z * zz) * s
        c = ((((C0 * zz + C1) * zz + C2) * zz + C3) * zz + C4) * zz + C5
        c = (1.0 - 0.5 * zz) + (zz * zz) * c
        quadrant = int(k)
        swap = (quadrant & 1) != 0
        sn = c if swap else s
        cn = s if swap else c
        cs[0, b] = -cn if ((quadrant + 1) & 2) != 0 else cn
        cs[1, b] = (-sn if (quadrant & 2) != 0 else sn) * sign
    for b in range(nb):
        if abs(q[b]) >= REDUCED:  # rare: not reduced exactly by the two-part pi / 2
            cs[0, b] = math.cos(q[b])
            cs[1, b] = math.sin(q[b]) * sign
