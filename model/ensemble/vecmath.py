"""Vectorisable elementary functions for the ensemble's lanes (libm calls stop LLVM's loop vectoriser).

Each function is made of arithmetic, selects and bit casts only, so a loop over lanes that
calls it still vectorises (8 doubles per AVX-512 instruction). Those of the fast lane variant
(`exp_neg_poly`, the sin/cos) are `inline` helpers; those only the general variant needs
(`exp_poly`, `expm1_poly`, `log_poly`, `pow_poly`, `tanh_poly`) are `leaf` helpers, compiled
once and inlined by LLVM: IR-inlined, they made the general step compile for ~100 s. Ranges and accuracy
(tests/test_vecmath.py checks each against numpy):

* `exp_poly` (|x| <= 708, ~1 ulp; 0 below -708), `exp_neg_poly` (x <= 0, floored at e**-40),
  `expm1_poly` (x <= 0), `log_poly` (normal x > 0), `pow_poly` (r >= 0, expo > 0);
* `sincos_poly` (any angle the Cody-Waite reduction holds exactly, |a| < 2**20 pi/2),
  `sincos_tilt` (|a| < 0.1, the pads' tilt), `tanh_poly` (any z);
* Eq. (6)'s Stribeck law on them: `stribeck_mu_poly` (any exponent), `stribeck_mu_tustin`
  (delta = 1), and `no_tanh` (the fast variant's, whose lanes never use the tanh law).

Three intrinsics reach below numba's Python: `as_float` / `as_int` reinterpret the bits of an
int64 / float64, and `wide_vectors` marks the calling kernel "prefer-vector-width"="512".
Under ``NUMBA_DISABLE_JIT=1`` they are plain Python (numpy view casts; the marker does nothing),
and so is `gather`, numba's `to_fixed_tuple`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import config

from stickslip.model.jit import inline, leaf

if config.DISABLE_JIT:

    def as_float(bits: Any) -> float:
        """Reinterpret an int64 as the float64 with the same bits."""
        return float(np.array(bits, dtype=np.int64).view(np.float64))

    def as_int(x: Any) -> np.int64:
        """Reinterpret a float64 as the int64 with the same bits."""
        return np.int64(np.array(x, dtype=np.float64).view(np.int64)[()])

    def wide_vectors() -> None:
        """No compiler to instruct."""

    def gather(a: np.ndarray, n: int) -> tuple[Any, ...]:
        """The first n entries of the 1-D array ``a`` as a tuple."""
        return tuple(a[:n])

else:
    from llvmlite import ir as llvm_ir
    from numba.core import types
    from numba.extending import intrinsic
    from numba.np.unsafe.ndarray import to_fixed_tuple as gather  # type: ignore[no-redef]

    @intrinsic
    def as_float(typingctx, bits):  # type: ignore[no-untyped-def]
        """Reinterpret an int64 as the float64 with the same bits."""

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            return builder.bitcast(args[0], llvm_ir.DoubleType())

        return types.float64(types.int64), codegen

    @intrinsic
    def as_int(typingctx, x):  # type: ignore[no-untyped-def]
        """Reinterpret a float64 as the int64 with the same bits."""

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            return builder.bitcast(args[0], llvm_ir.IntType(64))

        return types.int64(types.float64), codegen

    @intrinsic
    def wide_vectors(typingctx):  # type: ignore[no-untyped-def]
        """Mark the calling kernel "prefer-vector-width"="512": LLVM's default for AVX-512 CPUs is 256."""

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            set.add(builder.function.attributes, '"prefer-vector-width"="512"')  # llvmlite knows no such name
            return context.get_dummy_value()

        return types.none(), codegen


LN2_HI, LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # fdlibm's split of ln 2
INV_LN2 = 1.0 / math.log(2.0)
SHIFTER = 1.5 * 2.0**52  # x + SHIFTER - SHIFTER rounds x to an integer (|x| < 2**51)
# pi/2 in three 33-bit parts (fdlibm): k * part is exact for |k| < 2**20
PIO2_1, PIO2_2, PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
TWO_OVER_PI = 2.0 / math.pi
# fdlibm's kernel polynomials for sin and cos on [-pi/4, pi/4] (error < 2**-58)
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
E = tuple(1.0 / math.factorial(n) for n in range(18))  # Taylor coefficients of exp
L = tuple(1.0 / (2 * n + 1) for n in range(12))  # of atanh(f) / f in f**2
TS = tuple((-1.0) ** n / math.factorial(2 * n + 1) for n in range(1, 5))  # sin's Taylor coefficients
TC = tuple((-1.0) ** n / math.factorial(2 * n) for n in range(1, 6))  # cos's
EXP_MIN = -708.0  # exp_poly is 0 below it (2**-1021 ~ e**-707.7: the smallest normal power of 2 used)
EXP_NEG_FLOOR = -40.0  # exp_neg_poly(x) = e**-40 (4e-18) below it
TANH_ONE = 20.0  # tanh_poly is +-1 beyond it (1 - tanh 20 ~ 8e-18)
LN2 = 0.6931471805599453


@leaf
def exp_poly(x: float) -> float:
    """e**x: 2**k e**r with |r| <= ln2/2, Taylor to r**13 by Estrin's scheme (~1 ulp); 0 below -708."""
    xc = min(max(x, EXP_MIN), -EXP_MIN)
    k = np.floor(xc * INV_LN2 + 0.5)
    r = (xc - k * LN2_HI) - k * LN2_LO
    r2 = r * r
    r4 = r2 * r2
    a0, a1, a2, a3 = 1.0 + r, E[2] + E[3] * r, E[4] + E[5] * r, E[6] + E[7] * r
    a4, a5, a6 = E[8] + E[9] * r, E[10] + E[11] * r, E[12] + E[13] * r
    p = ((a0 + a1 * r2) + (a2 + a3 * r2) * r4) + ((a4 + a5 * r2) + a6 * r4) * (r4 * r4)  # Estrin
    e = p * as_float((np.int64(k) + 1023) << 52)
    return e if x >= EXP_MIN else 0.0


@inline
def exp_neg_poly(x: float) -> float:
    """e**x for x <= 0 (Eq. 6's Stribeck factor): 2**k e**r with k rounded by the 1.5 * 2**52
    shifter (no floor, no float-to-int conversion), Taylor to r**12; e**-40 (4e-18) below -40."""
    xc = max(x, EXP_NEG_FLOOR)
    t = xc * INV_LN2 + SHIFTER  # the nearest integer k to xc / ln 2 sits in t's low mantissa bits
    k = t - SHIFTER
    r = (xc - k * LN2_HI) - k * LN2_LO
    r2 = r * r
    r4 = r2 * r2
    a0, a1, a2, a3 = 1.0 + r, E[2] + E[3] * r, E[4] + E[5] * r, E[6] + E[7] * r
    a4, a5, a6 = E[8] + E[9] * r, E[10] + E[11] * r, E[12]
    p = ((a0 + a1 * r2) + (a2 + a3 * r2) * r4) + ((a4 + a5 * r2) + a6 * r4) * (r4 * r4)  # Estrin
    return p * as_float((as_int(t) + 1023) << 52)  # k + 1023 in [965, 1023]: the exponent of 2**k


@leaf
def expm1_poly(x: float) -> float:
    """e**x - 1 for x <= 0: Taylor to x**17 by Horner on (-ln 2, 0], exp_poly(x) - 1 beyond."""
    p = E[17]
    p = p * x + E[16]
    p = p * x + E[15]
    p = p * x + E[14]
    p = p * x + E[13]
    p = p * x + E[12]
    p = p * x + E[11]
    p = p * x + E[10]
    p = p * x + E[9]
    p = p * x + E[8]
    p = p * x + E[7]
    p = p * x + E[6]
    p = p * x + E[5]
    p = p * x + E[4]
    p = p * x + E[3]
    p = p * x + E[2]
    p = p * x + E[1]
    small = p * x
    return small if x > -LN2 else exp_poly(x) - 1.0


@leaf
def log_poly(x: float) -> float:
    """ln x for normal x > 0: x = 2**e m, m in [sqrt(1/2), sqrt(2)), 2 atanh((m-1)/(m+1)) series."""
    bits = as_int(x)
    e = (bits >> 52) - 1023
    m = as_float((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    ef = float(e + 1) if big else float(e)
    f = (m - 1.0) / (m + 1.0)
    s = f * f
    p = L[11]
    p = p * s + L[10]
    p = p * s + L[9]
    p = p * s + L[8]
    p = p * s + L[7]
    p = p * s + L[6]
    p = p * s + L[5]
    p = p * s + L[4]
    p = p * s + L[3]
    p = p * s + L[2]
    p = p * s + L[1]
    p = p * s + L[0]
    return ef * LN2_HI + (ef * LN2_LO + 2.0 * f * p)


@leaf
def pow_poly(r: float, expo: float) -> float:
    """r**expo for r >= 0, expo > 0."""
    return exp_poly(expo * log_poly(r)) if r > 0.0 else 0.0


@inline
def sincos_poly(a: float) -> tuple[float, float]:
    """(sin a, cos a): a = k pi/2 + r (Cody-Waite, k rounded by the shifter), fdlibm's kernels on r,
    quadrant by select."""
    t = a * TWO_OVER_PI + SHIFTER
    k = t - SHIFTER
    r = ((a - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    z2 = z * z
    z4 = z2 * z2
    sn = r + r * z * ((S1 + S2 * z) + (S3 + S4 * z) * z2 + (S5 + S6 * z) * z4)  # Estrin
    hz = 0.5 * z
    w = 1.0 - hz
    cs = w + (((1.0 - w) - hz) + z2 * ((C1 + C2 * z) + (C3 + C4 * z) * z2 + (C5 + C6 * z) * z4))
    q = as_int(t) & 3  # k mod 4 (two's complement in the low bits)
    s_sel = cs if (q & 1) == 1 else sn
    c_sel = sn if (q & 1) == 1 else cs
    return (-s_sel if (q & 2) == 2 else s_sel), (-c_sel if ((q + 1) & 2) == 2 else c_sel)


@inline
def sin_poly(a: float) -> float:
    return sincos_poly(a)[0]


@inline
def cos_poly(a: float) -> float:
    return sincos_poly(a)[1]


@inline
def sincos_tilt(a: float) -> tuple[float, float]:
    """`systems.reduced.sincos_small`'s Taylor series (error < 1e-16 for |a| < 0.1), branch-free and
    by Horner with stored coefficients: the pads' tilt is ~1e-4, far below 0.1."""
    z = a * a
    sn = a + (a * z) * (TS[0] + z * (TS[1] + z * (TS[2] + z * TS[3])))
    cs = 1.0 + z * (TC[0] + z * (TC[1] + z * (TC[2] + z * (TC[3] + z * TC[4]))))
    return sn, cs


@leaf
def tanh_poly(z: float) -> float:
    """tanh z = -expm1(-2|z|) / (2 + expm1(-2|z|)), signed; 1 beyond |z| = 20."""
    em = expm1_poly(-2.0 * min(abs(z), TANH_ONE))
    t = -em / (2.0 + em)
    return t if z >= 0.0 else -t


@inline
def no_tanh(z: float) -> float:
    """The fast variant's tanh: its lanes never use the tanh law (NaN if one did)."""
    return math.nan


@inline
def stribeck_mu_poly(v_r: float, f_s: float, f_c: float, inv_v_s: float, expo: float) -> float:
    """Eq. (6) as `description.friction.stribeck_mu`, with the polynomial exp and pow."""
    r = abs(v_r) * inv_v_s
    y = r if expo == 1.0 else pow_poly(r, expo)
    return f_c + (f_s - f_c) * exp_neg_poly(-y)


@inline
def stribeck_mu_tustin(v_r: float, f_s: float, f_c: float, inv_v_s: float, expo: float) -> float:
    """Eq. (6) with delta = 1 (Tustin), the fast variant's: no pow to compute and throw away."""
    return f_c + (f_s - f_c) * exp_neg_poly(-(abs(v_r) * inv_v_s))


__all__ = [
    "as_float",
    "as_int",
    "cos_poly",
    "exp_neg_poly",
    "exp_poly",
    "expm1_poly",
    "gather",
    "log_poly",
    "no_tanh",
    "pow_poly",
    "sin_poly",
    "sincos_poly",
    "sincos_tilt",
    "stribeck_mu_poly",
    "stribeck_mu_tustin",
    "tanh_poly",
    "wide_vectors",
]
