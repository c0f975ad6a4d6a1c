"""The step's linearisation of the joint torques (`batch._linearise`) against the formula
written out here in numpy (docs/engine.md, "Why the step is linearly implicit"): the
torque at the new state theta_new = theta_hat + beta thetad_new, linearised about the
evaluated one, with the thetad_new terms moved into the armature."""

import numpy as np
import pytest

from salamuscle.engine import batch
from salamuscle.engine.forces import JOINT_ARMATURE, JOINT_COLUMNS
from salamuscle.engine.lanes import (
    BLOCK,
    DAMP,
    END,
    L_BETA,
    LANE_ROWS,
    ROWS,
    START,
    STIFF,
    TAU_PHYS,
    TAU_SHIFT,
    TH_EVAL,
    THD_EVAL,
    THETA,
    THETAD,
    W_ARMATURE,
    W_TAU,
    WORK_ROWS,
    new_arena,
    new_work,
)


@pytest.mark.parametrize("hat", [END, START])
def test_the_linearised_torque_and_armature_follow_the_step_s_formula(hat):
    nj = 18
    rng = np.random.default_rng(hat)
    arena = new_arena(nj + 1).reshape(nj + 2, ROWS, BLOCK)
    joints = arena[1 : nj + 1]
    for row, scale in ((TH_EVAL, 0.4), (THD_EVAL, 2.0), (TAU_PHYS, 0.3), (TAU_SHIFT, 0.05)):
        joints[:, row] = rng.normal(0.0, scale, (nj, BLOCK))
    joints[:, STIFF] = rng.uniform(0.0, 5.0, (nj, BLOCK))
    joints[:, DAMP] = rng.uniform(0.0, 0.2, (nj, BLOCK))
    joints[:, THETA + hat] = joints[:, TH_EVAL] + rng.normal(0.0, 0.01, (nj, BLOCK))
    joints[:, THETAD + hat] = joints[:, THD_EVAL] + rng.normal(0.0, 0.1, (nj, BLOCK))
    lane = np.zeros(LANE_ROWS * BLOCK)
    beta = rng.uniform(1e-3, 3e-3, BLOCK)
    lane[L_BETA * BLOCK : (L_BETA + 1) * BLOCK] = beta
    table = np.zeros((nj, JOINT_COLUMNS))
    table[:, JOINT_ARMATURE] = rng.uniform(0.0, 5e-3, nj)
    work = new_work(nj + 1)
    batch._linearise(arena.reshape(-1), work, lane, table, nj, hat)
    solved = work.reshape(nj + 1, WORK_ROWS, BLOCK)[1:]

    k, d = joints[:, STIFF], joints[:, DAMP]
    th_hat, thd_hat = joints[:, THETA + hat], joints[:, THETAD + hat]
    # tau(y_new) = tau(y_eval) - k (theta_new - theta_eval) - d (thetad_new - thetad_eval)
    # with theta_new - theta_eval = (theta_hat + beta thetad_hat - theta_eval)
    #                               + beta (thetad_new - thetad_hat):
    # the known part is the torque, the thetad_new part (beta d + beta^2 k) joins the inertia.
    torque = (
        joints[:, TAU_PHYS]
        + joints[:, TAU_SHIFT]
        - k * (th_hat + beta * thd_hat - joints[:, TH_EVAL])
        - d * (thd_hat - joints[:, THD_EVAL])
    )
    armature = table[:, JOINT_ARMATURE, None] + beta * d + beta**2 * k
    # Both go to the solve in its precision: float32 keeps 24 bits, a relative 6e-8.
    assert np.allclose(solved[:, W_TAU], torque, rtol=1.2e-7, atol=1e-15)
    assert np.allclose(solved[:, W_ARMATURE], armature, rtol=1.2e-7, atol=1e-18)
