"""Metabolic energy rate of a Hill muscle: Umberger 2003, Umberger 2010 and Bhargava 2004.

Every rate is in W for one muscle. The contraction velocity ``v`` is in m/s, positive
when shortening, as in `salamuscle.model.muscle` (the published models use the opposite sign;
the conversion is done here once). The equations follow the published models as
OpenSim implements them (Umberger2010MuscleMetabolicsProbe, Bhargava2004MuscleMetabolicsProbe):

- Umberger et al. 2003: activation-maintenance heat S A^0.6 (128 f_FT + 25) W/kg,
  shortening heat S A^2 (alpha_ST v_ST + alpha_FT v f_FT), lengthening heat S A 4 alpha_ST v,
  both scaled by f_l above l_opt, and the mechanical work rate F_ce v, negative in stretch.
- Umberger 2010: lengthening heat coefficient 0.3 alpha_ST, no negative work.
- Bhargava et al. 2004: activation heat 40/133 W/kg and maintenance heat 74/111 W/kg for
  slow/fast fibres recruited by the stimulation, shortening heat 0.25 F v, work F_ce v.

``clamp=True`` applies the rule that forbids a negative total rate (the shortening heat
absorbs the deficit); ``clamp=False`` leaves the total as the model gives it, which can be
negative when an active muscle is stretched: the problem the thesis met (section 4.3).
Both keep the published 1 W/kg floor on the heat rate. Muscle mass is
m = F_max/sigma * rho * l_opt.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, power_unit, sin_cos
from salamuscle.model.muscle import V_MAX_PER_L_OPT, W_ANIMAL, force_length_kernel

SPECIFIC_TENSION = 0.25e6  # N/m^2
MUSCLE_DENSITY = 1059.7  # kg/m^3
SLOW_FIBRE_FRACTION = 0.5  # OpenSim's default ratio of slow-twitch fibres
AEROBIC_FACTOR = 1.5  # Umberger's S for aerobic work
HEAT_FLOOR = 1.0  # W/kg, minimum heat rate (Umberger 2003, p. 104)

UMBERGER_2003 = 0
UMBERGER_2010 = 1
BHARGAVA_2004 = 2
MODELS = {
    "umberger2003": UMBERGER_2003,
    "umberger2010": UMBERGER_2010,
    "bhargava2004": BHARGAVA_2004,
}


# The kernels are inlined into the engine's loops over SIMD lanes: no libm calls (`pow`,
# `sin`, `min`), so that those loops vectorise (`salamuscle.base.vecmath`).
_KERNEL = {"cache": True, "fastmath": FASTMATH, "error_model": ERROR_MODEL, "inline": "always"}


@njit(**_KERNEL)
def muscle_mass_kernel(f_max, l_opt):
    """Muscle mass (kg) from its maximal force (N) and optimal length (m)."""
    return f_max / SPECIFIC_TENSION * MUSCLE_DENSITY * l_opt


@njit(**_KERNEL)
def _bhargava_length_factor(l_norm):
    # Piecewise-linear maintenance-heat dependence on l/l_opt (Bhargava 2004, fig. 2).
    rising = 0.5 + (l_norm - 0.5)
    falling = 1.0 - 2.0 * (l_norm - 1.0)
    above = falling if l_norm <= 1.5 else 0.0
    return 0.5 if l_norm <= 0.5 else (rising if l_norm <= 1.0 else above)


@njit(**_KERNEL)
def metabolic_rate_kernel(
    model, u, a, l, v, f_ce, f_total, f_max, l_opt, w, v_max_per_l_opt, slow_fraction, clamp
):
    """(activation-maintenance heat, shortening-lengthening heat, work, total) rates in W."""
    return metabolic_rate_given_fl_kernel(
        model,
        u,
        a,
        l,
        v,
        f_ce,
        f_total,
        f_max,
        l_opt,
        force_length_kernel(l, l_opt, w),
        v_max_per_l_opt,
        slow_fraction,
        clamp,
    )


@njit(**_KERNEL)
def metabolic_rate_given_fl_kernel(
    model, u, a, l, v, f_ce, f_total, f_max, l_opt, f_l, v_max_per_l_opt, slow_fraction, clamp
):
    """`metabolic_rate_kernel` with the force-length factor f_l(l) given (the engine's
    force evaluation has it: one exponential per muscle less)."""
    mass = muscle_mass_kernel(f_max, l_opt)
    work = f_ce * v
    if model == UMBERGER_2010 and v < 0.0:
        work = 0.0
    if model == BHARGAVA_2004:
        sin_u, cos_u = sin_cos(0.5 * math.pi * u)
        u_slow = slow_fraction * sin_u
        u_fast = (1.0 - slow_fraction) * (1.0 - cos_u)
        activation_heat = mass * (40.0 * u_slow + 133.0 * u_fast)
        maintenance = mass * _bhargava_length_factor(l / l_opt) * (74.0 * u_slow + 111.0 * u_fast)
        heat_am = activation_heat + maintenance
        heat_sl = 0.25 * f_total * v if v > 0.0 else 0.0
    else:
        excitation = u if u > a else 0.5 * (u + a)
        fast = 1.0 - slow_fraction
        h_am = 128.0 * fast + 25.0
        stretched = l > l_opt
        if stretched:
            h_am = 0.4 * h_am + 0.6 * h_am * f_l
        heat_am = mass * AEROBIC_FACTOR * power_unit(excitation, 0.6) * h_am
        v_norm = v / l_opt  # l_opt/s, shortening positive
        v_max_fast = v_max_per_l_opt
        alpha_slow = 100.0 / (v_max_fast / 2.5)
        alpha_fast = 153.0 / v_max_fast
        if v_norm >= 0.0:
            slow_heat = alpha_slow * v_norm
            slow_heat = slow_heat if slow_heat < 100.0 else 100.0
            heat_rate = slow_heat * slow_fraction + alpha_fast * v_norm * fast
            rate = excitation * excitation * heat_rate
        else:
            alpha_lengthening = (4.0 if model == UMBERGER_2003 else 0.3) * alpha_slow
            rate = excitation * alpha_lengthening * -v_norm
        if stretched:
            rate *= f_l
        heat_sl = mass * AEROBIC_FACTOR * rate
    total = heat_am + heat_sl + work
    if clamp and total < 0.0:
        heat_sl -= total
    heat = heat_am + heat_sl
    heat = heat if heat > HEAT_FLOOR * mass else HEAT_FLOOR * mass
    heat_sl = heat - heat_am
    return heat_am, heat_sl, work, heat + work


@njit(cache=True)
def _rates(model, u, a, l, v, f_ce, f_total, f_max, l_opt, w, vmax, slow, clamp):
    out = np.empty((4, u.size))
    for i in range(u.size):
        r = metabolic_rate_kernel(
            model,
            u[i],
            a[i],
            l[i],
            v[i],
            f_ce[i],
            f_total[i],
            f_max[i],
            l_opt[i],
            w[i],
            vmax[i],
            slow[i],
            clamp,
        )
        for k in range(4):
            out[k, i] = r[k]
    return out


def muscle_mass(f_max: ArrayLike, l_opt: ArrayLike) -> np.ndarray:
    """Muscle mass m = F_max/sigma rho l_opt (kg), sigma = 0.25 MPa, rho = 1059.7 kg/m^3."""
    f_max = validation.at_least("f_max", f_max, 0.0, " N")
    l_opt = validation.positive("l_opt", l_opt, " m")
    return f_max / SPECIFIC_TENSION * MUSCLE_DENSITY * l_opt


def metabolic_rate(
    model: str,
    stimulation: ArrayLike,
    activation: ArrayLike,
    l: ArrayLike,
    v: ArrayLike,
    f_ce: ArrayLike,
    f_total: ArrayLike,
    f_max: ArrayLike,
    l_opt: ArrayLike,
    w: ArrayLike = W_ANIMAL,
    v_max_per_l_opt: ArrayLike = V_MAX_PER_L_OPT,
    slow_fraction: ArrayLike = SLOW_FIBRE_FRACTION,
    clamp: bool = True,
) -> dict[str, np.ndarray]:
    """Metabolic rate of muscles (W), broadcast over the inputs.

    ``model`` is ``"umberger2003"``, ``"umberger2010"`` or ``"bhargava2004"``. ``f_ce`` is the
    contractile (active) force and ``f_total`` the total muscle force, both in N. Returns
    ``activation_maintenance``, ``shortening_lengthening``, ``work`` and ``total`` in W.
    """
    if model not in MODELS:
        raise InputError(f"energy model must be one of {', '.join(MODELS)}, got {model!r}.")
    args = np.broadcast_arrays(
        validation.in_closed("stimulation", stimulation, 0.0, 1.0),
        validation.in_closed("activation", activation, 0.0, 1.0),
        validation.finite("l", l, " m"),
        validation.finite("v", v, " m/s"),
        validation.at_least("f_ce", f_ce, 0.0, " N"),
        validation.at_least("f_total", f_total, 0.0, " N"),
        validation.at_least("f_max", f_max, 0.0, " N"),
        validation.positive("l_opt", l_opt, " m"),
        validation.positive("w", w),
        validation.positive("v_max_per_l_opt", v_max_per_l_opt, " 1/s"),
        validation.in_closed("slow_fraction", slow_fraction, 0.0, 1.0),
    )
    shape = args[0].shape
    flat = [np.ascontiguousarray(x, dtype=float).ravel() for x in args]
    out = _rates(MODELS[model], *flat, bool(clamp))
    names = ("activation_maintenance", "shortening_lengthening", "work", "total")
    return {name: out[k].reshape(shape) for k, name in enumerate(names)}
