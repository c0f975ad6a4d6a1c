"""Train a policy on the swimmer with Stable-Baselines3's PPO.

    python examples/train_ppo.py OUT_DIR [--timesteps 600000] [--envs 16] [--steps 150]
        [--seed 0] [--eval-episodes 16] [--dt S] [--threads 1]

PPO ("MlpPolicy": two layers of 64, tanh) sets the CPG's drive and turning
(`salamuscle/SwimCPG-v0`) from the observation. Its ``--envs`` swimmers are the copies of
one `SwimmerBatch`, one batched engine call per env step, behind SB3's `VecEnv` API
(`SwimmerVecEnv` below), the actions in [-1, 1] mapped onto the env's box. Episodes last
``--steps`` steps (150: 3 s from rest, as in ``train_policy.py``), and a rollout is one
episode of each copy.

The engine's step is the env's (a swim's 2 ms; ``--dt`` another). Before the engine's
force-velocity chord (docs/engine.md, "The force-velocity kink") a drive that changed from
step to step set off a sawtooth at 2 ms whose metabolic cost PPO learnt to avoid instead of
learning to swim (docs/envs.md, "The env's engine step").

The script evaluates the deterministic policy before training and after, on the same
``--eval-episodes`` starts (seeds 10000 + i), and prints for scale the return of the
chain's own drive held (1 Hz, straight ahead) on them; it logs the mean return of the
episodes each rollout finished (the exploring policy's), writes them to ``returns.csv`` and
``returns.png``, and saves the trained model to ``ppo_swim.zip``.

It needs Stable-Baselines3 and PyTorch: ``pip install torch==2.13.0 stable-baselines3``
(where a CPU wheel of torch is at hand), or ``pip install -e ".[rl]"`` once torch is
installed (the extra leaves torch out: a bare ``torch`` can pull the multi-GB CUDA build).
"""

import argparse
import csv
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numba
import numpy as np

try:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor
except ImportError as missing:
    sys.exit(
        f"train_ppo.py needs Stable-Baselines3 and PyTorch ({missing}): install them with "
        '`pip install torch==2.13.0 stable-baselines3`, or `pip install -e ".[rl]"` '
        "once torch is installed."
    )

from swim_returns import episode_returns, held_drive_label, held_drive_returns

from salamuscle.envs import SwimmerBatch, SwimVectorEnv
from salamuscle.report.curves import save_figure, subplots

EVAL_SEED = 10_000  # the evaluation's starts: seeds EVAL_SEED + i, none of training's


def to_box(actions: np.ndarray, box: gym.spaces.Box) -> np.ndarray:
    """Actions in [-1, 1] (SB3's advice: a symmetric, normalised box) mapped linearly onto
    the env's ``box``."""
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    low, high = box.low.astype(np.float64), box.high.astype(np.float64)
    return np.clip(low + 0.5 * (a + 1.0) * (high - low), low, high)


class SwimmerVecEnv(VecEnv):
    """``num_envs`` swimmers of one `SwimmerBatch` behind SB3's `VecEnv` API, their actions
    in [-1, 1] (`to_box`). Copy i gives the bits of SB3's `DummyVecEnv` over
    ``gym.make("salamuscle/Swim...", max_episode_steps=...)`` seeded alike (seed + i): a copy
    whose episode ends is reset in the same step from its own generator, its last
    observation in ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]`` true
    when the time limit and not a termination ended it."""

    render_mode = None

    def __init__(self, num_envs: int, max_episode_steps: int, **options) -> None:
        self.batch = SwimmerBatch(num_envs, **options)
        self.box = self.batch.action_space()
        actions = gym.spaces.Box(-1.0, 1.0, self.box.shape, np.float32)
        super().__init__(num_envs, self.batch.observation_space(), actions)
        self.max_episode_steps = int(max_episode_steps)
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._actions = np.zeros((num_envs, *self.box.shape))

    def reset(self) -> np.ndarray:
        for i, seed in enumerate(self._seeds):
            if seed is not None or self._rngs[i] is None:  # as gym.Env.reset(seed=) does
                self._rngs[i] = gym.utils.seeding.np_random(seed)[0]
        self.batch.reset(np.arange(self.num_envs), self._rngs)
        self._elapsed[:] = 0
        self._reset_seeds()
        self._reset_options()
        return self.batch.observations()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = to_box(actions, self.box)

    def step_wait(self):
        obs, rewards, terminated, measured = self.batch.step(self._actions)
        self._elapsed += 1
        truncated = self._elapsed >= self.max_episode_steps
        dones = terminated | truncated
        timed_out = truncated & ~terminated
        infos = [{k: v[i].item() for k, v in measured.items()} for i in range(self.num_envs)]
        for i, info in enumerate(infos):
            info["TimeLimit.truncated"] = bool(timed_out[i])
        ended = np.flatnonzero(dones)
        for i in ended:
            infos[i]["terminal_observation"] = obs[i]
        if ended.size:
            self.batch.reset(ended, [self._rngs[i] for i in ended])
            self._elapsed[ended] = 0
            obs = self.batch.observations()
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        raise AttributeError("the swimmers share one batch: they have no attributes apart")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        raise AttributeError("the swimmers share one batch: they have no methods apart")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class RolloutReturns(BaseCallback):
    """The mean return of the episodes that end in each rollout (VecMonitor's records)."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[int, int, int, float]] = []
        self._returns: list[float] = []

    def _on_step(self) -> bool:
        infos = self.locals["infos"]
        self._returns += [info["episode"]["r"] for info in infos if "episode" in info]
        return True

    def _on_rollout_end(self) -> None:
        if self._returns:
            row = (len(self.rows) + 1, self.num_timesteps, len(self._returns))
            self.rows.append((*row, float(np.mean(self._returns))))
            print(
                f"rollout {row[0]} ({row[1]} steps): mean return {self.rows[-1][3]:.3f} "
                f"over {row[2]} episodes",
                flush=True,
            )
        self._returns = []


def evaluate(model: PPO, env: SwimVectorEnv, steps: int) -> float:
    """The deterministic policy's mean return over the copies of ``env`` (seeds
    EVAL_SEED + i)."""

    def act(obs: np.ndarray) -> np.ndarray:
        return to_box(model.predict(obs, deterministic=True)[0], env.single_action_space)

    return float(episode_returns(env, act, steps, EVAL_SEED).mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--timesteps", type=int, default=600_000)
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=16)
    parser.add_argument(
        "--dt",
        type=float,
        default=None,
        help="the engine's step (s); default the robot's",
    )
    parser.add_argument("--threads", type=int, default=1, help="the engine's and torch's")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    # One thread each: the copies fill the engine's SIMD lanes and torch's MLP is small,
    # and an idle thread of numba's OpenMP pool spins against torch (8 to 16 times slower
    # here when another process holds a core).
    numba.set_num_threads(max(1, min(args.threads, numba.config.NUMBA_NUM_THREADS)))
    torch.set_num_threads(max(1, min(args.threads, os.cpu_count() or 1)))

    options = {"control": "cpg", "dt": args.dt}
    env = SwimmerVecEnv(args.envs, args.steps, **options)
    env.seed(args.seed)
    model = PPO(
        "MlpPolicy",
        VecMonitor(env),
        n_steps=args.steps,
        batch_size=max(1, args.envs * args.steps // 4),
        policy_kwargs={"log_std_init": -1.0},  # explore at 0.37 of the half box, not 1
        seed=args.seed,
        device="cpu",
    )
    evaluation = SwimVectorEnv(args.eval_episodes, args.steps, **options)
    held = float(held_drive_returns(evaluation, args.steps, EVAL_SEED).mean())
    before = evaluate(model, evaluation, args.steps)
    print(f"before training: deterministic return {before:.3f}", flush=True)

    log = RolloutReturns()
    start = time.perf_counter()
    model.learn(args.timesteps, callback=log)
    wall = time.perf_counter() - start
    after = evaluate(model, evaluation, args.steps)
    model.save(args.out / "ppo_swim.zip")

    rows = log.rows
    with open(args.out / "returns.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["rollout", "timesteps", "episodes", "mean_return"])
        writer.writerows(rows)
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    ax.plot([r[1] for r in rows], [r[3] for r in rows], "o-", ms=3, label="each rollout's")
    ax.axhline(before, color="C1", ls=":", label="deterministic, before")
    ax.axhline(after, color="C2", ls="--", label="deterministic, after")
    ax.axhline(held, color="0.4", ls="-.", label="the chain's drive, held")
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"return over {args.steps} steps")
    ax.set_title("PPO (Stable-Baselines3) on salamuscle/SwimCPG-v0")
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, args.out / "returns.png")

    print(f"trained {model.num_timesteps} steps in {wall:.1f} s")
    if rows:
        print(f"mean return per rollout: first {rows[0][3]:.3f}, last {rows[-1][3]:.3f}")
    print(f"after training: deterministic return {after:.3f}")
    print(f"{held_drive_label(evaluation)}: return {held:.3f}")
    print(f"wrote {args.out / 'returns.csv'}, {args.out / 'returns.png'} and ppo_swim.zip")


if __name__ == "__main__":
    main()
