"""The env's compiled bookkeeping of a control period, on states whose answers are known by
hand: the head's frame, the stop's clock, a copy that blew up, the actions' check."""

import math

import numpy as np
import pytest

from salamuscle.base.errors import InputError
from salamuscle.envs import SwimEnv
from salamuscle.envs.outcome import first_outside, observe, period_outcome, take_state


def test_the_observation_turns_the_heads_velocity_into_its_own_frame():
    # heading +90 degrees, moving along +y at 0.3 m/s and along +x at 0.1 m/s: forward 0.3,
    # lateral -0.1 (the head's left is -x), in body lengths per second
    q = np.array([[0.0, 0.0, math.pi / 2, 0.1, -0.2]])
    v = np.array([[0.1, 0.3, 0.7, 1.5, np.nan]])
    obs = np.empty((1, 2 * 2 + 5 + 1), np.float32)
    observe(q, v, 2, 0.5, np.array([[1.25]]), obs)
    expected = [0.1, -0.2, 1.5, 0.0, 0.6, -0.2, 0.7, 0.0, 1.0, 1.25]
    assert obs[0] == pytest.approx(np.array(expected, np.float32), abs=1e-7)


def test_a_stop_held_for_the_hold_time_ends_the_episode_and_a_blown_up_copy_earns_nothing():
    period, dt, hold = 0.02, 0.002, 0.05
    q = np.array([[0.01, 0.0, 0.0, 0.1], [np.nan, 0.0, 0.0, 0.1]])
    x_before = np.array([0.0, 0.0])
    energy = np.full((2, 1, 2), 0.001)  # J over the period: 0.1 W
    ok = np.array([True, True])
    stop_run = np.zeros((2, 1))
    out = [np.empty(2), np.empty(2, bool), np.empty(2), np.empty(2), np.empty(2, bool)]
    rewards, terminated, speed, power, held = out
    beyond = np.array([[period], [0.0]])  # the first copy's joint beyond its stop all along
    for k in range(3):
        period_outcome(q, x_before, energy, ok, beyond, stop_run, period, dt, hold, 0.2, 0.5,
                       0.01, rewards, terminated, speed, power, held)  # fmt: skip
        # 0.02, 0.04, 0.06 s beyond the stop: held from the third period on
        assert stop_run[0, 0] == pytest.approx(period * (k + 1))
        assert held[0] == (k == 2) and terminated[0] == (k == 2)
    assert speed[0] == pytest.approx(0.01 / period / 0.2)  # 2.5 BL/s
    assert power[0] == pytest.approx(0.1)
    assert rewards[0] == pytest.approx(2.5 - 0.01 * 0.1 / 0.5)
    # not finite: terminated, and nothing it measured is returned as fresh
    assert terminated[1] and not held[1]
    assert rewards[1] == 0.0 and speed[1] == 0.0 and power[1] == 0.0
    # a period not wholly beyond the stop restarts its clock
    period_outcome(q, x_before, energy, ok, np.array([[0.5 * period], [0.0]]), stop_run, period,
                   dt, hold, 0.2, 0.5, 0.01, rewards, terminated, speed, power, held)  # fmt: skip
    assert stop_run[0, 0] == 0.0 and not terminated[0]
    # an engine run that failed terminates its copy even with a finite state
    period_outcome(q, x_before, energy, np.array([False, True]), beyond, stop_run, period, dt,
                   hold, 0.2, 0.5, 0.01, rewards, terminated, speed, power, held)  # fmt: skip
    assert terminated[0] and rewards[0] == 0.0


def test_the_state_is_the_last_record():
    base = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3)
    theta = -np.arange(2 * 3 * 2, dtype=float).reshape(2, 3, 2)
    q, v = np.zeros((2, 5)), np.zeros((2, 5))
    take_state(base, 10 * base, theta, 10 * theta, q, v)
    assert np.array_equal(q, np.concatenate([base[:, -1], theta[:, -1]], axis=1))
    assert np.array_equal(v, 10 * q)


def test_the_first_action_outside_its_box_is_found_nan_included():
    low, high = np.zeros(3, np.float32), np.ones(3, np.float32)
    actions = np.full((2, 3), 0.5)
    assert first_outside(actions, low, high) == (-1, -1)
    actions[1, 2], actions[1, 0] = -0.1, np.nan
    assert first_outside(actions, low, high) == (1, 0)
    env = SwimEnv()
    env.reset(seed=0)
    bad = np.full(16, 0.5)
    bad[5] = np.nan
    with pytest.raises(InputError, match=r"action 5 of copy 0 is nan, outside its box \[0, 1\]"):
        env.step(bad)


@pytest.mark.parametrize("control", ["muscles", "cpg"])
def test_records_written_over_are_every_element_a_fresh_call_writes(control):
    # the env's engine call writes over its last records: filled with a sentinel first,
    # they must come back equal to freshly allocated ones, muscle and torque records too
    from salamuscle.envs.swimmer import SwimmerBatch

    batch = SwimmerBatch(20, control=control)
    held = np.random.default_rng(0).uniform(0, 1, batch._held.shape)

    def call(out):
        return batch.call.run(
            batch.q.copy(), batch.v.copy(), batch.a.copy(), batch._torque_in.copy(), 10, 5,
            True, True, cpg_state=batch.osc.copy() if control == "cpg" else None,
            held_stimulation=held if control == "muscles" else None, out=out,
        )  # fmt: skip

    fresh = call(None)
    stale = {k: np.full_like(v, 7.0) for k, v in fresh.items() if k not in ("held", "cpg_state")}
    stale["ok"][:] = False
    again = call(stale)
    assert again is stale
    for name, value in fresh.items():
        np.testing.assert_array_equal(again[name], value, err_msg=name)
    wrong = dict(stale, theta=np.zeros((20, 2, 3)))
    with pytest.raises(InputError, match="'theta' is \\(20, 2, 3\\), the call needs"):
        call(wrong)
    del wrong["theta"]
    with pytest.raises(InputError, match="'theta' is None, the call needs"):
        call(wrong)
