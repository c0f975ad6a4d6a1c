"""What single precision would pay in the articulated-body solve: the default engine's solve
(`salamuscle.engine.dynamics.accelerations`, float64) against the same solve with every
operation in float32, on one block of 16 lanes in the state of a 3 s swim (the tailed
salamander, robot-test muscles, as `engine_parts.py` sets it up).

Three figures, microseconds per block solve (fastest of ``--repeats`` runs of ``--loops``
solves, one thread for the least noise):
- ``f64``: the engine's solve;
- ``f32``: the float32 solve on a float32 copy of the arena, as an engine whose whole arena
  were float32 would run it (twice the lanes per AVX2 instruction);
- ``f32_on_f64``: the float32 solve on the float64 arena, converting every load and store,
  as a float64 engine with a single-precision solve only would run it.
and the float32 solve's error against the float64 one: the largest joint acceleration's and
the head's (omega', v_x', v_y') relative to the largest of each.

`accelerations32` below is that solve transliterated for free joints: numba types a Python
float as float64 and a mixed expression is computed in double, so every constant is a
float32 and every load is converted (`F`). It is the measuring copy for the decision on a
float32 engine (docs/engine.md, "Single precision, measured"): when the engine goes float32
its own solve replaces it. The last line is exactly:
f64_us=A f32_us=B f32_on_f64_us=C speedup=A/B joint_error=D head_error=E

    python benchmarks/single_precision.py [--loops 20000] [--repeats 7]
"""

import argparse
import math
import time

import engine_parts
import numpy as np
from numba import njit

from salamuscle.base.vecmath import ERROR_MODEL, FASTMATH
from salamuscle.engine import dynamics
from salamuscle.engine.dynamics import (
    LINK_COM,
    LINK_DRAG_N,
    LINK_DRAG_T,
    LINK_INERTIA,
    LINK_LENGTH,
    LINK_MASS_X,
    LINK_MASS_Y,
    LINK_REACTIVE,
)
from salamuscle.engine.lanes import (
    ARMATURE,
    BASE_ACC,
    BLOCK,
    LANES,
    ROWS,
    TAU,
    THD_EVAL,
    THETADD,
    VB_EVAL,
    W_A,
    W_C,
    W_COS,
    W_D,
    W_IA,
    W_PA,
    W_SIN,
    W_SMALL_U,
    W_U,
    W_V,
    at,
)
from salamuscle.model import morphology

F = np.float32
Z = F(0.0)
ONE = F(1.0)
HALF = F(0.5)
GS0, GS1, GS2 = F(dynamics.GAUSS_S0), F(dynamics.GAUSS_S1), F(dynamics.GAUSS_S2)
GW0, GW1, GW2 = F(dynamics.GAUSS_W0), F(dynamics.GAUSS_W1), F(dynamics.GAUSS_W2)


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL, inline="always")
def _normal_drag_point32(vy, w, length, lam_n, s_frac, weight):
    s = s_frac * length
    vn = vy - w * s
    force = -lam_n * weight * vn * abs(vn)
    return force, -s * force


@njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def accelerations32(links, arena):
    """`dynamics.accelerations` for free joints, every operation in float32 (see the module
    docstring); the arena may be float32 or float64."""
    n = links.shape[0]
    for r_ in range(3):
        for b in range(LANES):
            arena[at(0, W_V + r_) + b] = arena[at(0, VB_EVAL + r_) + b]
    for i in range(1, n):
        length = F(links[i - 1, LINK_LENGTH])
        for b in range(LANES):
            ca = F(arena[at(i, W_COS) + b])
            sa = F(arena[at(i, W_SIN) + b])
            w = F(arena[at(i - 1, W_V) + b])
            tx = F(arena[at(i - 1, W_V + 1) + b])
            ty = F(arena[at(i - 1, W_V + 2) + b]) - w * length
            qd = F(arena[at(i, THD_EVAL) + b])
            vx = ca * tx + sa * ty
            vy = -sa * tx + ca * ty
            arena[at(i, W_V) + b] = w - qd
            arena[at(i, W_V + 1) + b] = vx
            arena[at(i, W_V + 2) + b] = vy
            arena[at(i, W_C) + b] = Z
            arena[at(i, W_C + 1) + b] = -qd * vy
            arena[at(i, W_C + 2) + b] = qd * vx
    for i in range(n):
        c = F(links[i, LINK_COM])
        mx = F(links[i, LINK_MASS_X])
        my = F(links[i, LINK_MASS_Y])
        i00 = F(links[i, LINK_INERTIA]) + my * c * c
        i02 = -my * c
        length = F(links[i, LINK_LENGTH])
        lam_n = F(links[i, LINK_DRAG_N])
        lam_t = F(links[i, LINK_DRAG_T])
        for b in range(LANES):
            arena[at(i, W_IA) + b] = i00
            arena[at(i, W_IA + 1) + b] = Z
            arena[at(i, W_IA + 2) + b] = i02
            arena[at(i, W_IA + 3) + b] = mx
            arena[at(i, W_IA + 4) + b] = Z
            arena[at(i, W_IA + 5) + b] = my
            w = F(arena[at(i, W_V) + b])
            vx = F(arena[at(i, W_V + 1) + b])
            vy = F(arena[at(i, W_V + 2) + b])
            h1 = mx * vx
            h2 = i02 * w + my * vy
            f0, m0 = _normal_drag_point32(vy, w, length, lam_n, GS0, GW0)
            f1, m1 = _normal_drag_point32(vy, w, length, lam_n, GS1, GW1)
            f2, m2 = _normal_drag_point32(vy, w, length, lam_n, GS2, GW2)
            normal = f0 + f1 + f2
            torque = m0 + m1 + m2
            arena[at(i, W_PA) + b] = -vy * h1 + vx * h2 - torque
            arena[at(i, W_PA + 1) + b] = -w * h2 + lam_t * vx * abs(vx)
            arena[at(i, W_PA + 2) + b] = w * h1 - normal
    tip = n - 1
    m_tip = F(links[tip, LINK_REACTIVE])
    if m_tip != Z:
        length = F(links[tip, LINK_LENGTH])
        for b in range(LANES):
            u = F(arena[at(tip, W_V + 1) + b])
            wn = F(arena[at(tip, W_V + 2) + b]) - F(arena[at(tip, W_V) + b]) * length
            f_t = HALF * m_tip * wn * wn
            f_n = -m_tip * u * wn
            arena[at(tip, W_PA) + b] = F(arena[at(tip, W_PA) + b]) + length * f_n
            arena[at(tip, W_PA + 1) + b] = F(arena[at(tip, W_PA + 1) + b]) - f_t
            arena[at(tip, W_PA + 2) + b] = F(arena[at(tip, W_PA + 2) + b]) - f_n
    for i in range(n - 1, 0, -1):
        j = i - 1
        length = F(links[i - 1, LINK_LENGTH])
        for b in range(LANES):
            a00 = F(arena[at(i, W_IA) + b])
            a01 = F(arena[at(i, W_IA + 1) + b])
            a02 = F(arena[at(i, W_IA + 2) + b])
            a11 = F(arena[at(i, W_IA + 3) + b])
            a12 = F(arena[at(i, W_IA + 4) + b])
            a22 = F(arena[at(i, W_IA + 5) + b])
            c1 = F(arena[at(i, W_C + 1) + b])
            c2 = F(arena[at(i, W_C + 2) + b])
            pa0 = F(arena[at(i, W_PA) + b])
            d = a00 + F(arena[at(i, ARMATURE) + b])
            inv_d = ONE / d
            u = F(arena[at(i, TAU) + b]) + pa0
            arena[at(i, W_D) + b] = d
            arena[at(i, W_SMALL_U) + b] = u
            u0, u1, u2 = -a00, -a01, -a02
            arena[at(i, W_U) + b] = u0
            arena[at(i, W_U + 1) + b] = u1
            arena[at(i, W_U + 2) + b] = u2
            r00 = a00 - u0 * u0 * inv_d
            r01 = a01 - u0 * u1 * inv_d
            r02 = a02 - u0 * u2 * inv_d
            r11 = a11 - u1 * u1 * inv_d
            r12 = a12 - u1 * u2 * inv_d
            r22 = a22 - u2 * u2 * inv_d
            p0 = pa0 + u0 * u * inv_d + r01 * c1 + r02 * c2
            p1 = F(arena[at(i, W_PA + 1) + b]) + u1 * u * inv_d + r11 * c1 + r12 * c2
            p2 = F(arena[at(i, W_PA + 2) + b]) + u2 * u * inv_d + r12 * c1 + r22 * c2
            ca = F(arena[at(i, W_COS) + b])
            sa = F(arena[at(i, W_SIN) + b])
            b1 = -length * sa
            b2 = -length * ca
            q00 = r00 + r01 * b1 + r02 * b2
            q10 = r01 + r11 * b1 + r12 * b2
            q20 = r02 + r12 * b1 + r22 * b2
            q01 = r01 * ca - r02 * sa
            q11 = r11 * ca - r12 * sa
            q21 = r12 * ca - r22 * sa
            q02 = r01 * sa + r02 * ca
            q12 = r11 * sa + r12 * ca
            q22 = r12 * sa + r22 * ca
            arena[at(j, W_IA) + b] = F(arena[at(j, W_IA) + b]) + (q00 + b1 * q10 + b2 * q20)
            arena[at(j, W_IA + 1) + b] = F(arena[at(j, W_IA + 1) + b]) + (q01 + b1 * q11 + b2 * q21)
            arena[at(j, W_IA + 2) + b] = F(arena[at(j, W_IA + 2) + b]) + (q02 + b1 * q12 + b2 * q22)
            arena[at(j, W_IA + 3) + b] = F(arena[at(j, W_IA + 3) + b]) + (ca * q11 - sa * q21)
            arena[at(j, W_IA + 4) + b] = F(arena[at(j, W_IA + 4) + b]) + (ca * q12 - sa * q22)
            arena[at(j, W_IA + 5) + b] = F(arena[at(j, W_IA + 5) + b]) + (sa * q12 + ca * q22)
            fx = ca * p1 - sa * p2
            fy = sa * p1 + ca * p2
            arena[at(j, W_PA) + b] = F(arena[at(j, W_PA) + b]) + (p0 - length * fy)
            arena[at(j, W_PA + 1) + b] = F(arena[at(j, W_PA + 1) + b]) + fx
            arena[at(j, W_PA + 2) + b] = F(arena[at(j, W_PA + 2) + b]) + fy
    for b in range(LANES):
        l00 = np.sqrt(F(arena[at(0, W_IA) + b]))
        l10 = F(arena[at(0, W_IA + 1) + b]) / l00
        l20 = F(arena[at(0, W_IA + 2) + b]) / l00
        l11 = np.sqrt(F(arena[at(0, W_IA + 3) + b]) - l10 * l10)
        l21 = (F(arena[at(0, W_IA + 4) + b]) - l20 * l10) / l11
        l22 = np.sqrt(F(arena[at(0, W_IA + 5) + b]) - l20 * l20 - l21 * l21)
        y0 = -F(arena[at(0, W_PA) + b]) / l00
        y1 = (-F(arena[at(0, W_PA + 1) + b]) - l10 * y0) / l11
        y2 = (-F(arena[at(0, W_PA + 2) + b]) - l20 * y0 - l21 * y1) / l22
        x2 = y2 / l22
        x1 = (y1 - l21 * x2) / l11
        x0 = (y0 - l10 * x1 - l20 * x2) / l00
        arena[at(0, BASE_ACC) + b] = x0
        arena[at(0, BASE_ACC + 1) + b] = x1
        arena[at(0, BASE_ACC + 2) + b] = x2
        arena[at(0, W_A) + b] = x0
        arena[at(0, W_A + 1) + b] = x1
        arena[at(0, W_A + 2) + b] = x2
    for i in range(1, n):
        j = i - 1
        length = F(links[i - 1, LINK_LENGTH])
        for b in range(LANES):
            ca = F(arena[at(i, W_COS) + b])
            sa = F(arena[at(i, W_SIN) + b])
            a0 = F(arena[at(j, W_A) + b])
            tx = F(arena[at(j, W_A + 1) + b])
            ty = F(arena[at(j, W_A + 2) + b]) - a0 * length
            a_x = ca * tx + sa * ty + F(arena[at(i, W_C + 1) + b])
            a_y = -sa * tx + ca * ty + F(arena[at(i, W_C + 2) + b])
            ua = (
                F(arena[at(i, W_U) + b]) * a0
                + F(arena[at(i, W_U + 1) + b]) * a_x
                + F(arena[at(i, W_U + 2) + b]) * a_y
            )
            qdd = (F(arena[at(i, W_SMALL_U) + b]) - ua) / F(arena[at(i, W_D) + b])
            a_w = a0 - qdd
            arena[at(i, THETADD) + b] = qdd
            arena[at(i, W_A) + b] = a_w
            arena[at(i, W_A + 1) + b] = a_x
            arena[at(i, W_A + 2) + b] = a_y


@njit(cache=True)
def _solves64(links, prescribed, arena, n):
    for _ in range(n):
        dynamics.accelerations(links, prescribed, arena)


@njit(cache=True)
def _solves32(links, arena, n):
    for _ in range(n):
        accelerations32(links, arena)


def _swum_block():
    """(links, arena) of one block after 3 s of the default swim, its forces evaluated and
    linearised for the next step: the solve's inputs."""
    arena, lane, fixed, k = engine_parts.swum_block(morphology.preset("salamander"), n_rec=2)
    for part in range(7):  # the next step's parts before the solve
        engine_parts._run(arena, lane, *fixed, k, part, 1)
    return fixed[0], arena


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loops", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    links, arena = _swum_block()
    links32 = links.astype(np.float32)
    prescribed = np.zeros(links.shape[0] - 1, dtype=np.bool_)
    exact, single = arena.copy(), arena.astype(np.float32)
    _solves64(links, prescribed, exact, 1)
    _solves32(links32, single, 1)
    exact = exact.reshape(-1, ROWS, BLOCK)
    single = single.reshape(-1, ROWS, BLOCK).astype(np.float64)
    joints = slice(1, links.shape[0])
    joint_error = (
        np.abs(single[joints, THETADD] - exact[joints, THETADD]).max()
        / np.abs(exact[joints, THETADD]).max()
    )
    head = slice(BASE_ACC, BASE_ACC + 3)
    head_error = np.abs(single[0, head] - exact[0, head]).max() / np.abs(exact[0, head]).max()
    runs = {
        "f64": lambda work: _solves64(links, prescribed, work, args.loops),
        "f32": lambda work: _solves32(links32, work, args.loops),
        "f32_on_f64": lambda work: _solves32(links32, work, args.loops),
    }
    start_arena = {"f64": arena, "f32": arena.astype(np.float32), "f32_on_f64": arena}
    best = dict.fromkeys(runs, math.inf)
    for _ in range(args.repeats):
        for name, run in runs.items():  # alternately, so that a slow phase hits all three
            work = start_arena[name].copy()
            start = time.perf_counter()
            run(work)
            best[name] = min(best[name], (time.perf_counter() - start) / args.loops * 1e6)
    for name, cost in best.items():
        print(f"{name:11s} {cost:6.3f} us per block solve")
    print(
        f"float32 solve against float64: joint accelerations {joint_error:.1e}, "
        f"head {head_error:.1e}"
    )
    print(
        f"f64_us={best['f64']:.3f} f32_us={best['f32']:.3f} "
        f"f32_on_f64_us={best['f32_on_f64']:.3f} speedup={best['f64'] / best['f32']:.2f} "
        f"joint_error={joint_error:.2e} head_error={head_error:.2e}"
    )


if __name__ == "__main__":
    main()
