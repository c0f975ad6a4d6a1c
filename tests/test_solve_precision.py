"""The engine's articulated-body solve works in float32 (`lanes.SOLVE_REAL`): its
accelerations and prescribed torques against the same algorithm in float64
(`dynamics.accelerations_double`, which the MuJoCo and water-oracle tests check), at random
swimming states of every lane of a block, in water, with the step's armature."""

import numpy as np
import pytest

from salamuscle.engine import dynamics
from salamuscle.engine.lanes import (
    BASE_ACC,
    BLOCK,
    QDD_PRESCRIBED,
    ROWS,
    SOLVE_REAL,
    TAU_OUT,
    TH_EVAL,
    THD_EVAL,
    THETADD,
    VB_EVAL,
    W_ARMATURE,
    W_TAU,
    WORK_ROWS,
    new_arena,
    new_work,
)
from salamuscle.model import morphology
from salamuscle.model.water import Water
from salamuscle.simulate import pack_links

# What float32 keeps of the largest joint acceleration and torque (measured: 4e-7 to 1.4e-6
# here, up to 1.1e-5 in a swum state, docs/engine.md "The solve in single precision");
# float64 keeps 1e-13.
TOLERANCE = 3e-5


def _solved(solve, links, arena, work, prescribed):
    arena, work = arena.copy(), work.copy()
    nj = links.shape[0] - 1
    dynamics.joint_rotations(arena.reshape(-1), nj)
    solve(links, prescribed, arena.reshape(-1), work.reshape(-1))
    return arena


@pytest.mark.parametrize("preset", ["salamander", "realistic-30"])
@pytest.mark.parametrize("with_prescribed", [False, True])
def test_the_single_precision_solve_agrees_with_the_double_one(preset, with_prescribed):
    links = pack_links(morphology.preset(preset), Water())
    n = links.shape[0]
    nj = n - 1
    rng = np.random.default_rng(11)
    arena = new_arena(n).reshape(n + 1, ROWS, BLOCK)
    arena[1:n, TH_EVAL] = rng.uniform(-0.8, 0.8, (nj, BLOCK))
    arena[1:n, THD_EVAL] = rng.normal(0.0, 4.0, (nj, BLOCK))
    arena[0, VB_EVAL] = rng.normal(0.0, 2.0, BLOCK)
    arena[0, VB_EVAL + 1] = rng.uniform(0.0, 0.3, BLOCK)
    arena[0, VB_EVAL + 2] = rng.normal(0.0, 0.1, BLOCK)
    prescribed = np.zeros(nj, dtype=np.bool_)
    if with_prescribed:  # the prescribed mode: the actuated joints follow their wave
        prescribed[: nj // 2] = True
        arena[1:n, QDD_PRESCRIBED] = rng.normal(0.0, 40.0, (nj, BLOCK)) * prescribed[:, None]
    single = new_work(n).reshape(n, WORK_ROWS, BLOCK)
    single[1:n, W_TAU] = rng.normal(0.0, 0.05, (nj, BLOCK))
    # The step's armature beta d + beta^2 k: up to a stiff stop's at 2 ms.
    single[1:n, W_ARMATURE] = rng.uniform(0.0, 2e-5, (nj, BLOCK))
    assert single.dtype == SOLVE_REAL == np.float32
    double = single.astype(np.float64)

    ours = _solved(dynamics.accelerations, links, arena, single, prescribed)
    exact = _solved(dynamics.accelerations_double, links, arena, double, prescribed)

    qdd, qdd_exact = ours[1:n, THETADD], exact[1:n, THETADD]
    joint_error = np.abs(qdd - qdd_exact).max() / np.abs(qdd_exact).max()
    head, head_exact = ours[0, BASE_ACC : BASE_ACC + 3], exact[0, BASE_ACC : BASE_ACC + 3]
    head_error = np.abs(head - head_exact).max() / np.abs(head_exact).max()
    # Within float32's reach, and not float64's: the engine's solve is the single one.
    assert 1e-9 < joint_error < TOLERANCE
    assert head_error < TOLERANCE
    if with_prescribed:
        tau, tau_exact = ours[1:n, TAU_OUT][prescribed], exact[1:n, TAU_OUT][prescribed]
        assert np.abs(tau - tau_exact).max() < TOLERANCE * np.abs(tau_exact).max()
        assert np.array_equal(qdd[prescribed], arena[1:n, QDD_PRESCRIBED][prescribed])
