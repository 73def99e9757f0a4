"""cos q and sin q of the vectorized chain: one reduction and two polynomials, numpy and compiled.

The numpy chain (:mod:`fault_tolerance.robot.chain`) and the fused compiled kernel
(:mod:`fault_tolerance.batch.numba_trig`) evaluate the same operations in the same order
(numba does not contract or reorder floating-point arithmetic), so both kernels see the same
Jacobians bit for bit and agree on rho to rounding (tests/batch/test_compiled.py). numpy's
own float64 ``sin``, ``cos`` and ``tan`` are libm calls one element at a time on CPUs without
AVX-512 (11, 12 and 18 ns per value on the two-core development machine), which a compiled
loop cannot reproduce bit for bit; this one vectorizes in both.

- Reduction: k = the integer nearest to q 2 / pi (adding and subtracting 1.5 * 2^52), and
  z = ((q - k D1) - k D2) - k D3, where pi / 2 = D1 + D2 + D3 to 1.5e-33 and D1, D2 have 25
  significant bits, so k D1 and k D2 are exact for |k| < 2^28: |z| <= pi / 4 (+ a few ulp).
- Cephes' minimax polynomials (``sin.c``, S. L. Moshier) of sin z and cos z on
  [-pi / 4, pi / 4]; the quadrant k mod 4 swaps them and sets their signs (exact).
- Beyond :data:`REDUCED` (about 6.7e7 rad) libm's ``cos`` and ``sin``.

Accuracy (against an 80-bit reference, 2e6 values in [-6.7e7, 6.7e7]): at most 1.6 ulp of the
value and 0.8 eps absolute (libm: 0.5 ulp; the tan(q / 2) formula this replaced: 1.2 eps
absolute).
"""

from __future__ import annotations

import numpy as np

#: pi / 2 = D1 + D2 + D3 (to 1.5e-33): D1 and D2 are pi / 2 and its remainder truncated to
#: 25 significant bits, D3 the next remainder rounded (tests/batch/test_kernel.py checks it).
D1 = float.fromhex("0x1.921fb50000000p+0")
D2 = float.fromhex("0x1.110b460000000p-26")
D3 = float.fromhex("0x1.1a62633145c07p-54")
#: 2 / pi rounded to double.
TWO_OVER_PI = float.fromhex("0x1.45f306dc9c883p-1")
#: Adding and subtracting 1.5 * 2^52 rounds a double of magnitude below 2^51 to an integer.
ROUND = 6755399441055744.0
#: |q| from which libm's cos and sin are used (k D1 and k D2 stay exact to |k| < 2^28).
REDUCED = 2.0**26
#: Cephes sin.c: sin z = z + z^3 S(z^2), highest degree first.
SIN = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
       -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
#: Cephes sin.c: cos z = (1 - z^2 / 2) + z^4 C(z^2), highest degree first.
COS = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
       2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)

_SIN_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
_COS_SIGN = np.array([1.0, -1.0, -1.0, 1.0])


def cos_sin(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos q, sin q) of an array of angles (radians), elementwise; any shape, finite values.

    The arithmetic of :func:`fault_tolerance.batch.numba_trig.cos_sin_lanes`, bit for bit.
    """
    q = np.asarray(q, dtype=float)
    far = np.abs(q) >= REDUCED
    wide = bool(far.any())
    if wide:  # rare: reduced by libm below (here 0, so that nothing overflows)
        q, huge = np.where(far, 0.0, q), q
    k = q * TWO_OVER_PI
    k += ROUND
    quadrant = k.view(np.int64) & 3  # the low bits of 1.5 * 2^52 + k are k mod 4
    k -= ROUND
    z = q - k * D1
    z -= k * D2
    z -= k * D3
    zz = z * z
    s = _horner(zz, SIN)
    s *= z * zz
    s += z
    c = _horner(zz, COS)
    c *= zz * zz
    c += 1.0 - 0.5 * zz
    swap = (quadrant & 1).astype(bool)
    cos = np.where(swap, s, c)
    sin = np.where(swap, c, s)
    cos *= _COS_SIGN[quadrant]
    sin *= _SIN_SIGN[quadrant]
    if wide:
        cos[far], sin[far] = np.cos(huge[far]), np.sin(huge[far])
    return cos, sin


def _horner(x: np.ndarray, coefficients: tuple[float, ...]) -> np.ndarray:
    """((c0 x + c1) x + ...) x + c_last, each step rounded as the compiled loop rounds it."""
    out = x * coefficients[0]
    for c in coefficients[1:-1]:
        out += c
        out *= x
    out += coefficients[-1]
    return out


__all__ = ["COS", "D1", "D2", "D3", "REDUCED", "ROUND", "SIN", "TWO_OVER_PI", "cos_sin"]
