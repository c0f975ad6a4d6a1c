"""The series-elastic tendon of a muscle-tendon unit (Geyer, Seyfarth and Blickhan 2003) and
its linearly implicit step.

A muscle-tendon unit (MTU) of length l_mtu (m; the joint geometry's muscle length) is a
contractile fibre of length l_ce in series with a tendon of length l_se = l_mtu - l_ce.
The tendon pulls only when stretched beyond its slack length l_s:

    F_se = F_max (eps / EPS_REF)^2,  eps = (l_se - l_s) / l_s > 0,  EPS_REF = 0.04,

Geyer's strain at F_max. The fibre is massless, so its force (active, passive, and a
small damping) equals the tendon's at every instant, and its length is a state of its own.

**Sizing.** A unit keeps the muscle's optimum length l_opt as a whole: with the tendon
ratio rho = l_s / l_opt_ce, the fibre's optimum is l_opt / (1 + rho) and the tendon's
slack length rho l_opt / (1 + rho). rho = 0 is the rigid tendon of the thesis' muscle.

**The step.** Over a step of the engine's linearly implicit scheme, l_ce,new =
l_ce_hat - beta v_new (v > 0 shortening), as the joints' q_new = q_hat + beta v_new. The
balance F_se(l_mtu - l_ce) = F_fibre(a, l_ce, v), linearised about the evaluation state
(l_mtu,ev, l_ce,ev, v_ev), is one linear equation in the fibre's change delta =
l_ce,new - l_ce,ev and the unit's change Delta = l_mtu,new - l_mtu,ev:

    S0 + k_s (Delta - delta) = M0 + k_m delta + c_m (v_new - v_ev),

with k_s = dF_se/dl_se, k_m = dF_fibre/dl, c_m = dF_fibre/dv (< 0). Solved for delta,

    delta = (r0 + k_s Delta) / D,   D = k_s + k_m - c_m / beta,
    r0 = S0 - M0 - (c_m / beta)(l_ce_hat - l_ce,ev - beta v_ev),

and the unit pulls on the joint with F = F_pred + k_eff Delta, F_pred = S0 - k_s r0 / D,
k_eff = k_s (D - k_s) / D: the joint sees the tendon and the fibre's damping in series,
inside its own implicit step, and the fibre follows once the joint's new angle is known.
A negative k_m (the force-length curve's descending limb) is left out of D, which stays
positive: the step then treats that slope explicitly. Once the joint's new angle is known,
Newton's method, bracketed, balances the fibre at the unit's new length (the quadratic
tendon is far from linear where it was slack at the evaluation).

**A tendon does not buckle.** At its slack length it pushes the fibre along with the unit,
as the rigid muscle's fibre is: l_ce <= l_mtu - l_s. Without this bound an idle fibre
would stay where it was while a tendon of any length, however short, went slack by the
unit's whole stroke, and short tendons would not tend to the rigid muscle.

**The fibre's damping** (Millard et al. 2013's damped-equilibrium idea): a parallel damper
of FIBRE_DAMPING F_max / v_max (N s/m) keeps the balance defined where nothing else holds
the fibre (a slack tendon and an idle fibre below its optimum). It is kept small: at
0.01 F_max / v_max it alone took 3 % of the shipped fit's amplitude (v reaches 0.4 v_max).
"""

from __future__ import annotations

import numpy as np
from numba import njit, vectorize
from numpy.typing import ArrayLike

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH
from salamuscle.model.fibres import fibre_state_kernel, fibre_state_steeper_kernel

EPS_REF = 0.04  # tendon strain at F_max (Geyer et al. 2003)
FIBRE_DAMPING = 1e-4  # x F_max / v_max: the fibre's parallel damping
MIN_F_MAX = 1.0  # N: the damping's floor, so a unit of F_max = 0 has a defined fibre
TENDON_RATIO_MAX = 10.0  # tendon slack length per fibre optimum: beyond any muscle's
# Below this a tendon is stiffer than the engine's step resolves (at 1e-4 the shipped fit
# blows up at 2 ms), and already at it within 0.0013 rad of the rigid muscle: ratios in
# (0, TENDON_RATIO_MIN) are refused, 0 is the rigid muscle itself.
TENDON_RATIO_MIN = 1e-3

_KERNEL = {"cache": True, "fastmath": FASTMATH, "error_model": ERROR_MODEL, "inline": "always"}


def _unit_lengths(l_opt, ratio):
    # The fibre's optimum and the tendon's slack length (m) of a unit of optimum l_opt.
    fibre = l_opt / (1.0 + ratio)
    return fibre, l_opt - fibre


def _tendon_force(l_se, f_max, l_slack):
    # F_se (N) and dF_se/dl_se (N/m); zero when slack.
    strain = (l_se - l_slack) / l_slack
    stretched = strain > 0.0
    force = f_max * strain * strain / (EPS_REF * EPS_REF)
    slope = 2.0 * f_max * strain / (EPS_REF * EPS_REF * l_slack)
    return (force if stretched else 0.0), (slope if stretched else 0.0)


def _fibre_damping(f_max, l_fibre_opt, v_max_per_l_opt):
    # N s/m.
    f = f_max if f_max > MIN_F_MAX else MIN_F_MAX
    return FIBRE_DAMPING * f / (v_max_per_l_opt * l_fibre_opt)


unit_lengths_kernel = njit(**_KERNEL)(_unit_lengths)
tendon_force_kernel = njit(**_KERNEL)(_tendon_force)
fibre_damping_kernel = njit(**_KERNEL)(_fibre_damping)


def _mtu_step(
    types,
    a,
    a_fast,
    fast,
    l_mtu,
    l_ce,
    v_ce,
    v_ce_start,
    l_ce_hat,
    beta,
    f_max,
    l_fibre_opt,
    l_slack,
    w,
    v_rel,
):
    # One unit's linearised step (module docstring): returns the tendon's force at the
    # evaluation state S0 (N), the fibre's active force there (N), F_pred (N), k_eff (N/m),
    # and delta's coefficients A = r0 / D (m) and B = k_s / D (1). The fibre's damping is
    # its steeper force-velocity slope at v_ce and at the step's start v_ce_start, as the
    # rigid muscle's (docs/engine.md, "The force-velocity kink").
    s0, k_s = tendon_force_kernel(l_mtu - l_ce, f_max, l_slack)
    f_ce, f_pe, k_m, dfdv = fibre_state_steeper_kernel(
        types, a, a_fast, fast, l_ce, v_ce, v_ce_start, f_max, l_fibre_opt, w, v_rel
    )
    damping = fibre_damping_kernel(f_max, l_fibre_opt, v_rel)
    m0 = f_ce + f_pe - damping * v_ce
    c_m = dfdv - damping
    k_m_implicit = k_m if k_m > 0.0 else 0.0
    # D - k_s written on its own: with a stiff tendon, k_s (1 - k_s/D) would cancel.
    fibre_part = k_m_implicit - c_m / beta
    d = k_s + fibre_part
    r0 = s0 - m0 - (c_m / beta) * (l_ce_hat - l_ce - beta * v_ce)
    a_coef = r0 / d
    b_coef = k_s / d
    f_pred = (s0 * fibre_part + k_s * (s0 - r0)) / d
    return s0, f_ce, f_pred, k_s * fibre_part / d, a_coef, b_coef


mtu_step_kernel = njit(**_KERNEL)(_mtu_step)


def _unit_side(
    types,
    a,
    a_fast,
    fast,
    l_mtu,
    v_mtu,
    v_mtu_start,
    l_ce,
    v_ce,
    v_ce_start,
    l_ce_hat,
    beta,
    f_max,
    l_fibre_opt,
    l_slack,
    w,
    v_rel,
):
    # One side's muscle, with a tendon (l_slack > 0) or rigid (l_slack = 0, the thesis'
    # muscle at the unit's length and velocity): the force at the evaluation state and the
    # fibre's active force (N), the force to expect over the step (N), its slopes in the
    # unit's length (N/m) and shortening velocity (N s/m, > 0 resisting), and the fibre
    # update's A (m) and B (1); ``types``, ``a_fast`` and ``fast`` are the fibre
    # populations (`salamuscle.model.fibres`, ``a`` the slow ones' activation). A branch, not a
    # select: the unit's step costs the rigid muscle's twice over, and lanes of one batch
    # rarely mix the two. The velocities at the step's start (``v_mtu_start``,
    # ``v_ce_start``) pick the steeper force-velocity slope (`_mtu_step`).
    if l_slack <= 0.0:
        f_ce, f_pe, dfdl, dfdv = fibre_state_steeper_kernel(
            types, a, a_fast, fast, l_mtu, v_mtu, v_mtu_start, f_max, l_fibre_opt, w, v_rel
        )
        force = f_ce + f_pe
        return force, f_ce, force, dfdl, -dfdv, 0.0, 0.0
    s0, t_ce, f_pred, k_eff, a_coef, b_coef = mtu_step_kernel(
        types,
        a,
        a_fast,
        fast,
        l_mtu,
        l_ce,
        v_ce,
        v_ce_start,
        l_ce_hat,
        beta,
        f_max,
        l_fibre_opt,
        l_slack,
        w,
        v_rel,
    )
    return s0, t_ce, f_pred, k_eff, 0.0, a_coef, b_coef


unit_side_kernel = njit(**_KERNEL)(_unit_side)


FIBRE_NEWTON_STEPS = 12
FIBRE_TOLERANCE = 1e-4  # x F_max: a residual this small, once corrected, ends Newton


def _balanced_fibre(
    types, a, a_fast, fast, l_mtu, l_ce, l_ce_hat, beta, f_max, l_fibre_opt, l_slack, w, v_rel
):
    # The fibre length (m) that balances tendon and fibre at the unit's new length l_mtu,
    # by Newton's method from the linear step's l_ce: the tendon's quadratic law is far
    # from linear where it was slack at the evaluation, and a step linearised there would
    # leave the tendon overstretched. The residual, tendon minus fibre force, falls as the
    # fibre lengthens, so each step narrows a bracket, and a step that would leave it
    # bisects instead (the tendon's slope vanishes at its slack length).
    # No fibre pulls with more than 4 F_max (1.5 F_max eccentric, the passive element far
    # stretched): the tendon's strain stays below 2 EPS_REF.
    lo = l_mtu - l_slack * (1.0 + 2.0 * EPS_REF)
    # A tendon does not buckle: at its slack length it pushes the fibre along with the
    # unit, as the rigid muscle's fibre is (else an idle fibre would stay where it was
    # while a tendon of any length, however short, went slack by the unit's whole stroke).
    hi = l_mtu - l_slack
    x = l_ce if l_ce > lo else lo
    x = x if x < hi else hi
    damping = fibre_damping_kernel(f_max, l_fibre_opt, v_rel)
    for _ in range(FIBRE_NEWTON_STEPS):
        v = (l_ce_hat - x) / beta
        s, k_s = tendon_force_kernel(l_mtu - x, f_max, l_slack)
        f_ce, f_pe, k_m, dfdv = fibre_state_kernel(
            types, a, a_fast, fast, x, v, f_max, l_fibre_opt, w, v_rel
        )
        residual = s - (f_ce + f_pe - damping * v)
        lo = x if residual > 0.0 else lo
        hi = x if residual <= 0.0 else hi
        k_m_implicit = k_m if k_m > 0.0 else 0.0
        newton = x + residual / (k_s + k_m_implicit - (dfdv - damping) / beta)
        x = newton if (newton >= lo and newton <= hi) else 0.5 * (lo + hi)
        if abs(residual) <= FIBRE_TOLERANCE * f_max:
            break
    return x


balanced_fibre_kernel = njit(**_KERNEL)(_balanced_fibre)


def _passive_fibre_length(l_mtu, l_fibre_opt, l_slack, w):
    # The fibre length (m) at rest with no activation: the tendon's and the parallel
    # element's quadratic laws balance, (l_se - l_s)/(l_s EPS_REF) = (l_ce - l_o)/(l_o w),
    # or both are slack and the tendon sits at its slack length.
    if l_mtu <= l_fibre_opt + l_slack:
        return l_mtu - l_slack
    lw = l_fibre_opt * w
    se = l_slack * EPS_REF
    return (lw * (l_mtu - l_slack) + se * l_fibre_opt) / (lw + se)


passive_fibre_length_kernel = njit(**_KERNEL)(_passive_fibre_length)
_passive_fibre_length_ufunc = vectorize(cache=True)(_passive_fibre_length)


def tendon_force(l_se: float, f_max: float, l_slack: float) -> float:
    """Tendon force F_se (N) at length ``l_se`` (m) for slack length ``l_slack`` (m)."""
    return _tendon_force(float(l_se), float(f_max), float(l_slack))[0]


def passive_fibre_length(l_mtu: ArrayLike, l_opt: ArrayLike, ratio: ArrayLike, w: float):
    """The fibre's length (m) in a passive unit held at ``l_mtu`` (m): the closed form of
    tendon against parallel element, for a unit of optimum ``l_opt`` (m), tendon ratio
    ``ratio`` and force-length width ``w``. Arrays broadcast."""
    fibre, slack = _unit_lengths(np.asarray(l_opt, dtype=float), np.asarray(ratio, dtype=float))
    return _passive_fibre_length_ufunc(np.asarray(l_mtu, dtype=float), fibre, slack, float(w))


def tendon_length(force: ArrayLike, f_max: ArrayLike, l_slack: ArrayLike) -> np.ndarray:
    """The length (m) at which a tendon of slack length ``l_slack`` (m) pulls ``force``
    (N, >= 0): the inverse of F_se = F_max (eps / EPS_REF)^2, its slack length at zero.
    Arrays broadcast."""
    force = np.maximum(np.asarray(force, dtype=float), 0.0)
    return np.asarray(l_slack) * (1.0 + EPS_REF * np.sqrt(force / np.asarray(f_max, dtype=float)))


def tendon_energy(l_se: ArrayLike, f_max: ArrayLike, l_slack: ArrayLike) -> np.ndarray:
    """Elastic energy (J) a tendon of slack length ``l_slack`` (m; 0: rigid, no energy)
    stores at length ``l_se`` (m): the integral of F_se, F_max l_s eps^3 / (3 EPS_REF^2).
    Arrays broadcast."""
    l_se, f_max, l_slack = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (l_se, f_max, l_slack))
    )
    energy = np.zeros(l_se.shape)
    taut = (l_slack > 0) & (l_se > l_slack)
    strain = (l_se[taut] - l_slack[taut]) / l_slack[taut]
    energy[taut] = f_max[taut] * l_slack[taut] * strain**3 / (3.0 * EPS_REF**2)
    return energy
