"""Elementary functions in plain arithmetic, so that loops over SIMD lanes vectorise (numba).

numba compiles `math.exp` and `math.sin` into calls to libm, and a loop with a call in it
stays scalar (the llvmlite wheels on PyPI carry no vector math library). The engine's hot
loops run over lanes of particles, so they use these instead: short polynomials that LLVM
turns into AVX instructions. Integer conversions use `math.trunc` (one instruction), not
`int()` (a call), and squares are products (numba compiles ``x ** 2`` into a loop). A
double's exponent is read and written through its bits (`_bits_of_float`,
`_float_from_bits`: LLVM bitcasts, which vectorise as they cost nothing), not by chains
of compares and scalings. The polynomials are evaluated by Estrin's scheme (pairs of
terms, then the powers y^2, y^4, y^8), not Horner's: a lane's chain of dependent
operations is a third as long, and the engine's loops wait on that chain's latency, not
on the multipliers (exp and sin/cos take 0.55-0.62 us per 256 lanes instead of 0.9-1.0
on one AVX2 core; `benchmarks/vecmath.py`). Each of exp's, sin/cos's and ln's steps
c0 + c1 y is one fused multiply-add (`fma`): half the operations and a shorter chain
(0.45-0.51 us per 256 lanes, about 20 % less). The sums round in another order than the
series written out, within the same bounds.
"""

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

# Of fast-math only what acts on the scalar code before it is vectorised: x / c becomes
# x * (1/c), and the sign of zero may be ignored. Not contraction into fused multiply-adds
# or reassociation: with those a loop's vector body and its scalar fallback (chosen at run
# time by an overlap check), or a freshly compiled and a cached copy, may round
# differently, and a particle's result would depend on the process that ran it (a Dask
# worker gave bits different from the local run). A fused multiply-add written out (`fma`)
# rounds alike everywhere. Without the reciprocals, the polynomials' divisions by
# constants would halve the engine's speed.
FASTMATH = {"arcp", "nsz"}
# Divisions without zero checks: a check's exception path keeps a loop scalar.
ERROR_MODEL = "numpy"

TWO_PI = 2.0 * math.pi
EXPONENT_BIAS = 1023
MANTISSA_BITS = 52
MANTISSA_MASK = (1 << MANTISSA_BITS) - 1
ONE_BITS = EXPONENT_BIAS << MANTISSA_BITS  # the bits of 1.0
LOG2_E = 1.0 / math.log(2.0)
LN_2 = math.log(2.0)
SQRT_2 = math.sqrt(2.0)
# x + SHIFTER, for whole x with |x| < 2^51, holds x in the low bits of its mantissa.
SHIFTER = 1.5 * 2.0**52
SHIFTER_BITS = int(np.float64(SHIFTER).view(np.int64))
# Taylor coefficients: 1/k! (exp), (-1)^k/(2k+1)! (sin x / x), (-1)^k/(2k)! (cos x), as
# tuples that numba folds into constants.
_E = tuple(1.0 / math.factorial(k) for k in range(14))
_S = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(11))
_C = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(12))


@intrinsic
def _float_from_bits(typingctx, bits):
    """The double whose IEEE 754 bits are the int64 ``bits``."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def _bits_of_float(typingctx, x):
    """The IEEE 754 bits of the double ``x``, as an int64."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def fma(typingctx, a, b, c):
    """a * b + c rounded once (IEEE 754 fusedMultiplyAdd, LLVM's ``llvm.fma``).

    Fused on purpose, not by contraction: the same bits in a loop's vector body and its
    scalar remainder, in every process and compile (one instruction on x86 since 2013; a
    libm call on CPUs without FMA, exact but slow)."""

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _series_z1_to_z10(k, z, z2, z4, z8):
    """k[1] + k[2] z + ... + k[10] z^9 by Estrin's scheme (z2, z4, z8: z's powers)."""
    return fma(
        fma(k[10], z, k[9]),
        z8,
        fma(
            fma(fma(k[8], z, k[7]), z2, fma(k[6], z, k[5])),
            z4,
            fma(fma(k[4], z, k[3]), z2, fma(k[2], z, k[1])),
        ),
    )


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def exp_nonpositive(x):
    """exp(x) for x <= 0, to (1 + |x|) 1e-16 relative; 0 below -64 (exp(x) < 2e-28 there).

    exp(x) = 2^t, t = x log2(e) = -m + f with m a whole number and f in [0, 1): 2^f is a
    Taylor series about f = 1/2 to the 13th power, 2^-m a double built from its exponent
    bits (normal for m <= 93, so sqrt(2) 2^-m is exact).
    """
    if not x > -64.0:  # also NaN, which stays NaN
        return 0.0 if x <= -64.0 else x
    t = x * LOG2_E
    whole = np.floor(t)
    y = (t - whole - 0.5) * LN_2  # |y| <= ln(2)/2: the remainder is below 5e-18
    y2 = y * y
    y4 = y2 * y2
    # The terms from y^2 on by Estrin's scheme; the last two steps as Horner's, whose
    # final sum rounds once (0.5 ulp, as the series written out).
    rest = fma(
        fma(fma(_E[13], y, _E[12]), y2, fma(_E[11], y, _E[10])),
        y4 * y4,
        fma(
            fma(fma(_E[9], y, _E[8]), y2, fma(_E[7], y, _E[6])),
            y4,
            fma(fma(_E[5], y, _E[4]), y2, fma(_E[3], y, _E[2])),
        ),
    )
    p = fma(y, fma(y, rest, 1.0), 1.0)
    # m = -whole, 0 .. 93, read from the low bits of SHIFTER - whole: AVX2 has no vector
    # conversion of doubles to int64, and math.trunc's would be done lane by lane.
    m = _bits_of_float(SHIFTER - whole) - SHIFTER_BITS
    value = SQRT_2 * _float_from_bits((EXPONENT_BIAS - m) << MANTISSA_BITS) * p
    return value if value < 1.0 else 1.0  # rounding must not lift exp(-0) above 1


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def sin_cos(x):
    """sin x and cos x to 2e-15 for |x| <= pi (1e-11 at 2 pi).

    Taylor series of the half angle (terms to y^21 and y^20, |y| <= pi/2) and the
    double-angle formulas.
    """
    y = 0.5 * x
    z = y * y
    z2 = z * z
    z4 = z2 * z2
    z8 = z4 * z4
    sin_half = y * fma(z, _series_z1_to_z10(_S, z, z2, z4, z8), 1.0)
    cos_half = fma(z, _series_z1_to_z10(_C, z, z2, z4, z8), 1.0)
    return 2.0 * sin_half * cos_half, fma(-2.0 * sin_half, sin_half, 1.0)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def sin_half_turn(x):
    """sin x for 0 <= x <= pi, to 5e-16 (the stimulation's half-sine bursts).

    cos(x - pi/2) by its Taylor series to u^22 (|u| <= pi/2: the remainder is below 2e-17):
    one series, where `sin_cos` needs two and the double-angle formulas. Not fused
    (`fma`): so fused, sin 0 came out as 1.1e-16 to 1.9e-16, where a burst starts from 0.
    """
    u = x - 0.5 * math.pi
    z = u * u
    z2 = z * z
    z4 = z2 * z2
    z8 = z4 * z4
    # Estrin's scheme from z^1 on; the last step as Horner's, whose sum rounds once.
    rest = (
        ((_C[1] + _C[2] * z) + (_C[3] + _C[4] * z) * z2)
        + ((_C[5] + _C[6] * z) + (_C[7] + _C[8] * z) * z2) * z4
        + ((_C[9] + _C[10] * z) + _C[11] * z2) * z8
    )
    return 1.0 + z * rest


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def sin_cos_any(x):
    """sin x and cos x for any x, reduced to [-pi, pi) first: absolute error below
    2e-15 + 4e-16 |x|."""
    return sin_cos(x - TWO_PI * np.floor(x / TWO_PI + 0.5))


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def log_positive(x):
    """ln x for normal 2.2e-308 <= x <= 1, to 5e-16 relative (9e-16 absolute above 1e-3);
    NaN stays NaN.

    x = 2^-m z with z in [1/sqrt(2), sqrt(2)), z's and m's bits read from x's mantissa and
    exponent; ln z = 2 atanh((z - 1)/(z + 1)), whose series in s = (z - 1)/(z + 1),
    |s| <= 0.172, is cut after s^19.
    """
    bits = _bits_of_float(x)
    exponent = (bits >> MANTISSA_BITS) - EXPONENT_BIAS
    z = _float_from_bits((bits & MANTISSA_MASK) | ONE_BITS)  # in [1, 2)
    high = z >= SQRT_2
    z = 0.5 * z if high else z
    m = -(np.float64(exponent) + (1.0 if high else 0.0))
    s = (z - 1.0) / (z + 1.0)
    s2 = s * s
    s4 = s2 * s2
    s8 = s4 * s4
    series = fma(
        s2,
        fma(
            s8 * s8,
            1.0 / 19.0,
            fma(
                fma(fma(s2, 1.0 / 17.0, 1.0 / 15.0), s4, fma(s2, 1.0 / 13.0, 1.0 / 11.0)),
                s8,
                fma(fma(s2, 1.0 / 9.0, 1.0 / 7.0), s4, fma(s2, 1.0 / 5.0, 1.0 / 3.0)),
            ),
        ),
        1.0,
    )
    value = fma(-m, LN_2, 2.0 * s * series)
    return value if x == x else x


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def power_unit(x, p):
    """x^p for 0 <= x <= 1 and p > 0, as exp(p ln x): relative error below
    (1 + p |ln x|) 4e-16; 0 where x^p < 2e-28 (`exp_nonpositive`) and at x = 0."""
    value = exp_nonpositive(p * log_positive(x if x > 0.0 else 1.0))
    return value if x > 0.0 else 0.0
