"""Elementary functions in plain arithmetic, so that loops over SIMD lanes vectorise (numba).

numba compiles `math.exp` and `math.sin` into calls to libm, and a loop with a call in it
stays scalar (the llvmlite wheels on PyPI carry no vector math library). The engine's hot
loops run over lanes of particles, so they use these instead: short polynomials that LLVM
turns into AVX instructions. Integer conversions use `math.trunc` (one instruction), not
`int()` (a call), and squares are products (numba compiles ``x ** 2`` into a loop). A
double's exponent is read and written through its bits (`_bits_of_float`,
`_float_from_bits`: LLVM bitcasts, which vectorise as they cost nothing), not by chains
of compares and scalings.
"""

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

# Of fast-math only what acts on the scalar code before it is vectorised: x / c becomes
# x * (1/c), and the sign of zero may be ignored. Not fused multiply-adds or reassociation:
# with those a loop's vector body and its scalar fallback (chosen at run time by an
# overlap check), or a freshly compiled and a cached copy, may round differently, and a
# particle's result would depend on the process that ran it (a Dask worker gave bits
# different from the local run). Without the reciprocals, the polynomials' divisions by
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


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def exp_nonpositive(x):
    """exp(x) for x <= 0, to (1 + |x|) 1e-16 relative; 0 below -64 (exp(x) < 2e-28 there).

    exp(x) = 2^t, t = x log2(e) = -m + f with m a whole number and f in [0, 1): 2^f is a
    Taylor series about f = 1/2, 2^-m a double built from its exponent bits (normal for
    m <= 93, so sqrt(2) 2^-m is exact).
    """
    if not x > -64.0:  # also NaN, which stays NaN
        return 0.0 if x <= -64.0 else x
    t = x * LOG2_E
    whole = np.floor(t)
    y = (t - whole - 0.5) * LN_2  # |y| <= ln(2)/2: the remainder is below 5e-18
    p = 1.0 + y * (
        1.0
        + y
        / 2.0
        * (
            1.0
            + y
            / 3.0
            * (
                1.0
                + y
                / 4.0
                * (
                    1.0
                    + y
                    / 5.0
                    * (
                        1.0
                        + y
                        / 6.0
                        * (
                            1.0
                            + y
                            / 7.0
                            * (
                                1.0
                                + y
                                / 8.0
                                * (
                                    1.0
                                    + y
                                    / 9.0
                                    * (
                                        1.0
                                        + y
                                        / 10.0
                                        * (1.0 + y / 11.0 * (1.0 + y / 12.0 * (1.0 + y / 13.0)))
                                    )
                                )
                            )
                        )
                    )
                )
            )
        )
    )
    m = np.int64(math.trunc(-whole))  # 0 .. 93
    value = SQRT_2 * _float_from_bits((EXPONENT_BIAS - m) << MANTISSA_BITS) * p
    return value if value < 1.0 else 1.0  # rounding must not lift exp(-0) above 1


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def sin_cos(x):
    """sin x and cos x to 2e-15 for |x| <= pi (1e-11 at 2 pi).

    Taylor series of the half angle (terms to y^21 and y^20, |y| <= pi/2) and the
    double-angle formulas.
    """
    y = 0.5 * x
    y2 = y * y
    sin_half = y * (
        1.0
        - y2
        / 6.0
        * (
            1.0
            - y2
            / 20.0
            * (
                1.0
                - y2
                / 42.0
                * (
                    1.0
                    - y2
                    / 72.0
                    * (
                        1.0
                        - y2
                        / 110.0
                        * (
                            1.0
                            - y2
                            / 156.0
                            * (
                                1.0
                                - y2
                                / 210.0
                                * (1.0 - y2 / 272.0 * (1.0 - y2 / 342.0 * (1.0 - y2 / 420.0)))
                            )
                        )
                    )
                )
            )
        )
    )
    cos_half = 1.0 - y2 / 2.0 * (
        1.0
        - y2
        / 12.0
        * (
            1.0
            - y2
            / 30.0
            * (
                1.0
                - y2
                / 56.0
                * (
                    1.0
                    - y2
                    / 90.0
                    * (
                        1.0
                        - y2
                        / 132.0
                        * (
                            1.0
                            - y2
                            / 182.0
                            * (1.0 - y2 / 240.0 * (1.0 - y2 / 306.0 * (1.0 - y2 / 380.0)))
                        )
                    )
                )
            )
        )
    )
    return 2.0 * sin_half * cos_half, 1.0 - 2.0 * sin_half * sin_half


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
    series = 1.0 + s2 * (
        1.0 / 3.0
        + s2
        * (
            1.0 / 5.0
            + s2
            * (
                1.0 / 7.0
                + s2
                * (
                    1.0 / 9.0
                    + s2
                    * (
                        1.0 / 11.0
                        + s2 * (1.0 / 13.0 + s2 * (1.0 / 15.0 + s2 * (1.0 / 17.0 + s2 / 19.0)))
                    )
                )
            )
        )
    )
    value = 2.0 * s * series - m * LN_2
    return value if x == x else x


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def power_unit(x, p):
    """x^p for 0 <= x <= 1 and p > 0, as exp(p ln x): relative error below
    (1 + p |ln x|) 4e-16; 0 where x^p < 2e-28 (`exp_nonpositive`) and at x = 0."""
    value = exp_nonpositive(p * log_positive(x if x > 0.0 else 1.0))
    return value if x > 0.0 else 0.0
