"""The libm-free elementary functions against numpy's (libm's) values, and the fused
multiply-add against exact rational arithmetic."""

from fractions import Fraction

import numpy as np
import pytest
from numba import njit

from salamuscle.base.vecmath import (
    exp_nonpositive,
    fma,
    log_positive,
    power_unit,
    sin_cos,
    sin_cos_any,
    sin_half_turn,
)


@njit(cache=True)
def _apply(x):
    out = np.empty((3, x.size))
    for i in range(x.size):
        out[0, i] = exp_nonpositive(-abs(x[i]))
        out[1, i], out[2, i] = sin_cos_any(x[i])
    return out


@njit(cache=True)
def _sin_cos(x):
    out = np.empty((2, x.size))
    for i in range(x.size):
        out[0, i], out[1, i] = sin_cos(x[i])
    return out


def test_exp_matches_libm_to_a_few_ulp_and_vanishes_beyond_its_range():
    x = np.concatenate([np.linspace(0.0, 63.999, 200_001), [1e-300, 1e-17, 63.999999]])
    got = _apply(x)[0]
    expected = np.exp(-x)
    assert np.max(np.abs(got - expected) / expected) < 1e-16 * (1 + 64)
    assert got[0] == 1.0 and np.all(got <= 1.0)
    far = _apply(np.array([64.0, 100.0, np.inf]))[0]
    assert np.all(far == 0.0)
    assert np.isnan(_apply(np.array([np.nan]))[0, 0])


def test_sin_and_cos_match_libm():
    inside = np.linspace(-np.pi, np.pi, 100_001)
    s, c = _sin_cos(inside)
    assert np.max(np.abs(s - np.sin(inside))) < 2e-15
    assert np.max(np.abs(c - np.cos(inside))) < 2e-15
    anywhere = np.linspace(-1e4, 1e4, 100_001)
    _, s, c = _apply(anywhere)
    # Reduced to [-pi, pi) first: the absolute error grows with |x| as the reduction's.
    assert np.max(np.abs(s - np.sin(anywhere))) < 2e-15 + 4e-16 * 1e4
    assert np.max(np.abs(c - np.cos(anywhere))) < 2e-15 + 4e-16 * 1e4


@njit(cache=True)
def _sin_half_turn(x):
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = sin_half_turn(x[i])
    return out


def test_the_bursts_sine_matches_libm_on_its_half_turn():
    x = np.linspace(0.0, np.pi, 400_001)
    assert np.max(np.abs(_sin_half_turn(x) - np.sin(x))) < 5e-16
    assert _sin_half_turn(np.array([0.0]))[0] == pytest.approx(0.0, abs=1e-16)


@njit(cache=True)
def _log_power(x, p):
    out = np.empty((2, x.size))
    for i in range(x.size):
        out[0, i] = log_positive(x[i])
        out[1, i] = power_unit(x[i], p)
    return out


def test_log_and_power_match_libm_over_the_unit_interval():
    x = np.concatenate([np.geomspace(2.3e-308, 1.0, 200_001), np.linspace(0.0, 1.0, 100_001)[1:]])
    got = _log_power(x, 0.6)[0]
    assert np.max(np.abs(got - np.log(x)) / np.maximum(np.abs(np.log(x)), 1e-300)) < 5e-16
    assert np.max(np.abs(got - np.log(x))[x > 1e-3]) < 9e-16
    for p in (0.6, 1.5, 2.0):
        got = _log_power(x, p)[1]
        expected = x**p
        kept = expected > 2e-28
        bound = 4e-16 * (1.0 + p * np.abs(np.log(x[kept])))
        assert np.all(np.abs(got[kept] - expected[kept]) / expected[kept] < bound)
        assert np.all(got[~kept] < 2e-28)
    edge = _log_power(np.array([0.0, 1.0]), 0.6)[1]
    assert edge[0] == 0.0 and edge[1] == 1.0
    # Read from the bits: the ends of the mantissa's range, the sqrt(2) split, NaN.
    split = np.sqrt(0.5)
    ends = np.array([1.0, 0.5, np.nextafter(1.0, 0.0), split, np.nextafter(split, 0.0),
                     np.nextafter(split, 1.0), 2.2250738585072014e-308])  # fmt: skip
    assert np.allclose(_log_power(ends, 0.6)[0], np.log(ends), rtol=5e-16, atol=0.0)
    assert np.isnan(_log_power(np.array([np.nan]), 0.6)[0, 0])


@njit(cache=True)
def _fma(a, b, c):
    out = np.empty(a.size)
    for i in range(a.size):
        out[i] = fma(a[i], b[i], c[i])
    return out


def test_fma_rounds_the_exact_product_and_sum_once():
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=2000), rng.normal(size=2000)
    # c near -a b: where an unfused product's rounding error would dominate the sum.
    c = -(a * b) * (1.0 + rng.normal(scale=1e-12, size=2000))
    got = _fma(a, b, c)
    exact = [
        float(Fraction(x) * Fraction(y) + Fraction(z)) for x, y, z in zip(a, b, c, strict=True)
    ]
    assert np.array_equal(got, np.array(exact))
    # 1 + 2^-30 times 1 - 2^-30 is 1 - 2^-60, which a double rounds to 1: only a fused
    # operation keeps the -2^-60.
    one_up, one_down = 1.0 + 2.0**-30, 1.0 - 2.0**-30
    assert one_up * one_down - 1.0 == 0.0
    fused = _fma(np.array([one_up]), np.array([one_down]), np.array([-1.0]))[0]
    assert fused == -(2.0**-60)
