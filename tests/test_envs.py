"""The Gymnasium environments: the API checker, reproducible resets, the vector env's bits
against single envs, the reward's parts against the engine's own swim, and bad actions."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import salamuscle.envs  # noqa: F401  (registers the ids)
from salamuscle.base.errors import InputError
from salamuscle.envs import SwimEnv, SwimVectorEnv
from salamuscle.io.parameter_file import default_set
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG
from salamuscle.simulate import DEFAULT_DT, simulate


@pytest.mark.parametrize("env_id", ["salamuscle/Swim-v0", "salamuscle/SwimCPG-v0"])
def test_the_environments_pass_gymnasiums_checker(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == 500


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    seen = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        seen.append(obs)
        seen.append(np.array([reward, terminated, truncated], dtype=np.float64))
    return seen


def test_a_reset_with_a_seed_is_reproducible():
    rng = np.random.default_rng(0)
    actions = rng.uniform(0, 1, (20, 16)).astype(np.float32)
    first = _rollout(SwimEnv(), 11, actions)
    second = _rollout(SwimEnv(), 11, actions)
    other = _rollout(SwimEnv(), 12, actions)
    assert all(np.array_equal(a, b) for a, b in zip(first, second, strict=True))
    assert not np.array_equal(first[0], other[0])


@pytest.mark.parametrize("control", ["muscles", "cpg"])
def test_the_vector_env_gives_the_bits_of_each_env_stepped_alone(control):
    n, steps = 5, 30
    vec = SwimVectorEnv(n, max_episode_steps=12, control=control)
    vec.action_space.seed(3)
    actions = np.stack([vec.action_space.sample() for _ in range(steps)])
    obs, _ = vec.reset(seed=100)
    vec_obs, vec_rewards, vec_done = [obs], [], []
    for a in actions:
        obs, reward, terminated, truncated, _ = vec.step(a)
        vec_obs.append(obs)
        vec_rewards.append(reward)
        vec_done.append(terminated | truncated)
    for i in range(n):
        env = gym.wrappers.TimeLimit(SwimEnv(control=control), max_episode_steps=12)
        obs, _ = env.reset(seed=100 + i)
        assert np.array_equal(obs, vec_obs[0][i])
        done = False
        for k, a in enumerate(actions):
            if done:  # the vector env resets this copy on this step, its action unused
                obs, _ = env.reset()
                reward = 0.0
                done = False
            else:
                obs, reward, terminated, truncated, _ = env.step(a[i])
                done = terminated or truncated
            assert np.array_equal(obs, vec_obs[k + 1][i]), (i, k)
            assert reward == vec_rewards[k][i]
            assert done == vec_done[k][i]
    # the episodes were truncated and restarted at least once
    assert np.stack(vec_done).any()


def test_the_reward_is_the_engines_speed_and_energy():
    # the CPG env at its chain's drive swims what `simulate` swims with that CPG
    env = SwimEnv(control="cpg")
    env.reset(seed=0)
    batch = env.batch
    start = batch.q[0, 3 : 3 + batch.n_joints].copy()
    distance, energy = 0.0, 0.0
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([3.5, 0.0], dtype=np.float32))
        distance += info["speed_bl_per_s"] * batch.period
        energy += info["metabolic_power_w"] * batch.period
    robot = morphology.salamander()
    params = default_set(robot, 1.0).parameters(robot)  # its lag a phase of the bursts
    traj = simulate(
        robot,
        params,
        CPG.for_robot(robot, 1.0),
        1.0,
        initial_angles=start,
        record_interval=batch.period,
    )
    swum = (traj.head_pose[0, -1, 0] - traj.head_pose[0, 0, 0]) / robot.reference_length
    # the env restarts its integrator every 20 ms (an Euler step): 0.4 % apart in distance
    assert distance == pytest.approx(swum, rel=0.01)
    assert energy == pytest.approx(traj.energy[0].sum(), rel=1e-3)


def test_an_action_outside_its_box_is_refused_in_one_sentence():
    env = SwimEnv()
    env.reset(seed=0)
    bad = np.full(16, 0.5, dtype=np.float32)
    bad[3] = 1.5
    with pytest.raises(InputError, match=r"action 3 of copy 0 is 1\.5, outside its box"):
        env.step(bad)
    with pytest.raises(InputError, match=r"actions must be \(1, 16\)"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(InputError, match="control must be one of"):
        SwimEnv(control="torque")


def test_without_an_energy_term_the_reward_is_the_speed():
    env = SwimEnv(control="cpg", energy_weight=0.0)
    env.reset(seed=0)
    for _ in range(5):
        _, reward, _, _, info = env.step(np.array([3.5, 0.0], dtype=np.float32))
    assert info["metabolic_power_w"] == 0.0  # the engine computed no metabolic rates
    assert reward == info["speed_bl_per_s"]


def test_the_envs_step_is_a_swims_and_gives_the_rewards_of_half_of_it():
    # A start (seed 4, a held drive of 4) and an exploring drive that, before the engine's
    # force-velocity chord, set off a sawtooth at the step rate at 2 ms: 3-4 times the
    # metabolic power of 1 ms, a return of -6.5 against 24.7 (docs/envs.md).
    assert SwimEnv().batch.dt == DEFAULT_DT

    def power(dt: float) -> float:
        env = SwimEnv(control="cpg", dt=dt)
        env.reset(seed=4)
        held = np.array([4.0, 0.0], np.float32)
        return np.mean([env.step(held)[4]["metabolic_power_w"] for _ in range(50)])

    assert power(DEFAULT_DT) == pytest.approx(power(0.5 * DEFAULT_DT), rel=0.01)

    def exploring(dt: float) -> tuple[float, float]:
        env = SwimVectorEnv(8, control="cpg", dt=dt)
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        low, high = env.single_action_space.low[0], env.single_action_space.high[0]
        total, watts = 0.0, 0.0
        for _ in range(75):
            drive = np.clip(rng.normal(3.5, 0.5, 8), low, high)
            _, rewards, _, _, info = env.step(np.stack([drive, np.zeros(8)], axis=1))
            total += rewards.mean()
            watts += info["metabolic_power_w"].mean() / 75
        return total, watts

    (coarse, coarse_w), (fine, fine_w) = exploring(DEFAULT_DT), exploring(0.5 * DEFAULT_DT)
    assert coarse == pytest.approx(fine, rel=0.03)
    assert coarse_w == pytest.approx(fine_w, rel=0.01)
