"""Metabolic energy models: analytic isometric rates, the clamp, finiteness over the box."""

import numpy as np
import pytest
from conftest import ANGLE, ANGULAR_VELOCITY, F_MAX, L_OPT, MOMENT_ARM, UNIT, W
from hypothesis import given, settings

from salamuscle import InputError
from salamuscle.model import energy, joint, muscle


def _rate(model, u, a, l, v, f_max=30.0, l_opt=0.095, w=0.56, clamp=True):
    f_ce = muscle.contractile_force(a, l, v, f_max, l_opt, w)
    f_total = muscle.muscle_force(a, l, v, f_max, l_opt, w)
    return energy.metabolic_rate(model, u, a, l, v, f_ce, f_total, f_max, l_opt, w, clamp=clamp)


def test_muscle_mass():
    # 30 N over 0.25 MPa is 1.2 cm^2 of cross-section; times 9.5 cm at 1059.7 kg/m^3.
    assert energy.muscle_mass(30.0, 0.095) == pytest.approx(1.2e-4 * 0.095 * 1059.7)


def test_isometric_umberger_is_activation_maintenance_only():
    m = energy.muscle_mass(30.0, 0.095)
    r = _rate("umberger2003", 1.0, 1.0, 0.095, 0.0)
    # S (128 f_FT + 25) with S = 1.5 and half fast fibres, A = 1.
    assert r["activation_maintenance"] == pytest.approx(1.5 * (64 + 25) * m)
    assert r["shortening_lengthening"] == pytest.approx(0.0)
    assert r["work"] == 0.0
    assert r["total"] == pytest.approx(133.5 * m)


def test_isometric_bhargava():
    m = energy.muscle_mass(30.0, 0.095)
    r = _rate("bhargava2004", 1.0, 1.0, 0.095, 0.0)
    # Half slow, half fast, fully recruited: (40 + 133)/2 + (74 + 111)/2 W/kg at l_opt.
    assert r["total"] == pytest.approx((86.5 + 92.5) * m)


def test_work_rate_is_force_times_shortening_velocity():
    r = _rate("umberger2003", 1.0, 1.0, 0.095, 0.05)
    f_ce = muscle.contractile_force(1.0, 0.095, 0.05, 30.0, 0.095)
    assert r["work"] == pytest.approx(f_ce * 0.05)


def test_stretch_makes_the_unclamped_rate_negative_and_the_clamp_zeroes_it():
    # An active muscle stretched fast: Bhargava's negative work outweighs its heat, which has
    # no lengthening term: the negative total the thesis met (section 4.3).
    free = _rate("bhargava2004", 0.8, 0.8, 0.10, -0.15, clamp=False)
    clamped = _rate("bhargava2004", 0.8, 0.8, 0.10, -0.15, clamp=True)
    assert free["total"] < 0
    assert clamped["total"] == pytest.approx(0.0, abs=1e-12)
    assert clamped["work"] == free["work"]


def test_umberger_2003_lengthening_heat_outweighs_negative_work():
    # Its lengthening heat 4 alpha_ST = 500 W/kg per l_opt/s beats the at most
    # 1.5 sigma/rho = 354 W/kg of negative work per l_opt/s.
    r = _rate("umberger2003", 0.8, 0.8, 0.10, -0.15, clamp=False)
    assert r["work"] < 0
    assert r["total"] > 0


def test_umberger_2010_counts_no_negative_work():
    r = _rate("umberger2010", 0.8, 0.8, 0.10, -0.15, clamp=False)
    assert r["work"] == 0.0
    assert r["total"] > 0


def test_unknown_model_is_refused():
    with pytest.raises(InputError, match="energy model"):
        _rate("margaria", 1.0, 1.0, 0.095, 0.0)


# The first example compiles numba kernels: no per-example deadline.
@settings(deadline=None, max_examples=200)
@given(
    f_max=F_MAX, l_opt=L_OPT, r=MOMENT_ARM, theta=ANGLE, omega=ANGULAR_VELOCITY, u=UNIT, a=UNIT, w=W
)
def test_rates_finite_and_clamped_nonnegative_over_the_box(f_max, l_opt, r, theta, omega, u, a, w):
    l_left, _ = joint.muscle_lengths(theta, 0.095, r)
    v_left, _ = joint.muscle_velocities(theta, omega, r)
    for model in energy.MODELS:
        free = _rate(model, u, a, l_left, v_left, f_max, l_opt, w, clamp=False)
        clamped = _rate(model, u, a, l_left, v_left, f_max, l_opt, w, clamp=True)
        assert all(np.isfinite(x) for x in free.values())
        assert clamped["total"] >= -1e-12
        assert clamped["total"] >= free["total"] - 1e-12
