"""Slow and fast fibres in one muscle (thesis 6.3.1): two contractile populations in
parallel on the muscle's one length and velocity, recruited slow first.

A muscle with a share phi (``fast_fraction``, in [0, 1]) of its F_max in fast fibres pulls

    F = F_max f_l(l) [(1 - phi) a_s f_v(v; v_max,s) + phi a_f f_v(v; v_max,f)] + F_pe(l),

Geyer's curves (`salamuscle.model.muscle`) with one passive element. Each population has its
own Zajac activation, a_s with T_act,s and a_f with T_act,f (the same B), driven by its own
excitation. **Recruitment** follows the size principle (Henneman 1957: small, slow motor
units first) in the form of Bhargava et al. (2004), which the energy model uses too:

    u_s = sin(pi u / 2),   u_f = 1 - cos(pi u / 2),

so a weak stimulation recruits mostly slow fibres and a full one both.

**Constants** (choices, docs/model.md): the slow fibres are the thesis' muscle (v_max =
2 l_opt/s, T_act = 10 ms); the fast fibres shorten `FAST_SPEED_RATIO` = 2.5 times faster,
the ratio Umberger et al. (2003) assume in the energy model (Rome et al. 1988 measured
about 2.5-3 between carp's white and red fibres), and activate and relax twice as fast
(`FAST_TIME_RATIO`). A muscle without a ``fast_fraction`` keeps the thesis' one population.
"""

from __future__ import annotations

import math

from numba import njit

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH, sin_cos
from salamuscle.model.muscle import T_ACTIVATION, muscle_state_steeper_kernel

FAST_SPEED_RATIO = 2.5  # v_max of the fast fibres per the slow ones'
FAST_TIME_RATIO = 0.5  # T_act of the fast fibres per the slow ones'
T_ACTIVATION_FAST = FAST_TIME_RATIO * T_ACTIVATION  # s

_KERNEL = {"cache": True, "fastmath": FASTMATH, "error_model": ERROR_MODEL, "inline": "always"}


def _recruitment(u):
    # The slow and the fast fibres' excitations at stimulation u in [0, 1]; vecmath's
    # polynomials, not libm's calls, so that the engine's lane loops stay vectorised.
    s, c = sin_cos(0.5 * math.pi * u)
    return s, 1.0 - c


def _fibre_state_steeper(types, a_slow, a_fast, fast, l, v, v_other, f_max, l_opt, w, v_rel):
    # (F_ce, F_pe in N, dF/dl in N/m, dF/dv in N*s/m) of one muscle: the thesis' one
    # population at activation a_slow (``types`` False), or the two, the slow ones at the
    # muscle's v_max (v_rel l_opt) and activation a_slow, the fast ones at
    # FAST_SPEED_RATIO v_max and a_fast, sharing F_max as 1 - fast : fast. The passive
    # element scales with F_max, so the two parts' add up to the muscle's one. dF/dv is
    # each population's steeper slope at v and v_other (`muscle_state_steeper_kernel`).
    if not types:
        return muscle_state_steeper_kernel(a_slow, l, v, v_other, f_max, l_opt, w, v_rel)
    s_ce, s_pe, s_dl, s_dv = muscle_state_steeper_kernel(
        a_slow, l, v, v_other, (1.0 - fast) * f_max, l_opt, w, v_rel
    )
    f_ce, f_pe, f_dl, f_dv = muscle_state_steeper_kernel(
        a_fast, l, v, v_other, fast * f_max, l_opt, w, FAST_SPEED_RATIO * v_rel
    )
    return s_ce + f_ce, s_pe + f_pe, s_dl + f_dl, s_dv + f_dv


def _fibre_state(types, a_slow, a_fast, fast, l, v, f_max, l_opt, w, v_rel):
    # As _fibre_state_steeper, with the slopes at v alone.
    return fibre_state_steeper_kernel(types, a_slow, a_fast, fast, l, v, v, f_max, l_opt, w, v_rel)


recruitment_kernel = njit(**_KERNEL)(_recruitment)
fibre_state_steeper_kernel = njit(**_KERNEL)(_fibre_state_steeper)
fibre_state_kernel = njit(**_KERNEL)(_fibre_state)


def recruitment(u: float) -> tuple[float, float]:
    """The slow and fast fibres' excitations (each in [0, 1]) at stimulation ``u``."""
    return _recruitment(float(u))
