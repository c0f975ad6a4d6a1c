"""The return of a policy on the copies of a `SwimVectorEnv`, and the yardstick the
training examples print: the CPG's own drive held (``train_policy.py``, ``train_ppo.py``)."""

from collections.abc import Callable

import numpy as np

from salamuscle.envs import SwimVectorEnv


def episode_returns(
    env: SwimVectorEnv, act: Callable[[np.ndarray], np.ndarray], steps: int, seed: int
) -> np.ndarray:
    """Each copy's return over ``steps`` steps from ``env.reset(seed=seed)`` (copy i's seed
    ``seed + i``), the actions ``act(observations)``; what follows a copy's end is not
    counted."""
    obs, _ = env.reset(seed=seed)
    total = np.zeros(env.num_envs)
    alive = np.ones(env.num_envs, dtype=bool)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        total += np.where(alive, reward, 0.0)
        alive &= ~(terminated | truncated)
    return total


def held_drive_returns(env: SwimVectorEnv, steps: int, seed: int) -> np.ndarray:
    """Each copy's return under its CPG's own drive and turning, held (the chain's: 1 Hz,
    straight ahead); ``env`` is a ``control="cpg"`` one."""
    cpg = env.batch.cpg
    action = np.tile(np.float32([cpg.drive, cpg.turning]), (env.num_envs, 1))
    return episode_returns(env, lambda obs: action, steps, seed)


def held_drive_label(env: SwimVectorEnv) -> str:
    """How the scripts name that yardstick: ``constant drive 3.5 (1 Hz), no turning``."""
    cpg = env.batch.cpg
    return f"constant drive {cpg.drive:g} ({cpg.frequency:g} Hz), no turning"
