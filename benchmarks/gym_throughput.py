"""Environment steps per second: salamuscle's vector env against Gymnasium's SyncVectorEnv of
its single env and against MuJoCo's Swimmer-v5 vector env, in the same run.

salamuscle: `salamuscle.envs.SwimVectorEnv`, the salamander robot with its tail and the
fitted muscles, per-muscle stimulation actions (``--control muscles``) or the CPG's drive
and turning (``--control cpg``), 20 ms per env step (10 BDF2 steps of the env's 2 ms;
``--dt`` another); all copies in one engine call per step. SyncVectorEnv: the same copies
as `SwimEnv` objects stepped one after another (one engine call each). MuJoCo:
``gymnasium.make_vec("Swimmer-v5", num_envs, vectorization_mode="sync")``, 40 ms per env
step (4 steps of 10 ms), a 3-link swimmer.
Random actions from each env's action space, drawn before timing.

The last line is exactly:
env_steps_per_second=X sync_env_steps_per_second=Y mujoco_env_steps_per_second=Z \
ratio_vs_sync=X/Y ratio_vs_mujoco=X/Z

    python benchmarks/gym_throughput.py [--envs 256] [--steps 200] [--control muscles|cpg]
        [--sync-steps 10] [--repeats 3] [--energy-weight 0.01] [--dt S]

Each side is timed ``--repeats`` times and its fastest run counts (this machine's speed
varies within minutes); salamuscle's and MuJoCo's timings alternate. An env step of the
swimmer simulates half as long as one of MuJoCo's Swimmer: the simulated seconds per wall
second are printed beside.
"""

import argparse
import time

import gymnasium as gym
import numpy as np

from salamuscle.envs import SwimEnv, SwimVectorEnv


def _rate(env, actions, repeats: int) -> float:
    """Fastest env steps per second of ``env`` (a vector env) over ``actions``."""
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=0)
        start = time.perf_counter()
        for a in actions:
            env.step(a)
        elapsed = time.perf_counter() - start
        best = max(best, actions.shape[0] * env.num_envs / elapsed)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--sync-steps", type=int, default=10)
    parser.add_argument("--control", choices=("muscles", "cpg"), default="muscles")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--energy-weight",
        type=float,
        default=0.01,
        help="the reward's energy weight; 0 skips the metabolic model (docs/envs.md)",
    )
    parser.add_argument(
        "--dt", type=float, default=None, help="the engine's step (s); default the robot's"
    )
    args = parser.parse_args()
    options = {"control": args.control, "energy_weight": args.energy_weight, "dt": args.dt}

    ours = SwimVectorEnv(args.envs, **options)
    ours.action_space.seed(1)
    actions = np.stack([ours.action_space.sample() for _ in range(args.steps)])
    _rate(ours, actions[:2], 1)  # compile
    period = ours.batch.period

    sync = gym.vector.SyncVectorEnv([lambda: SwimEnv(**options) for _ in range(args.envs)])
    sync_rate = _rate(sync, actions[: args.sync_steps], args.repeats)

    mujoco = gym.make_vec("Swimmer-v5", num_envs=args.envs, vectorization_mode="sync")
    mujoco.action_space.seed(1)
    mj_actions = np.stack([mujoco.action_space.sample() for _ in range(args.steps)])
    # Ours and MuJoCo's alternate, one timing each per round, so that both see the same
    # phases of this machine, whose speed changes within minutes.
    rate, mj_rate = 0.0, 0.0
    for _ in range(args.repeats):
        rate = max(rate, _rate(ours, actions, 1))
        mj_rate = max(mj_rate, _rate(mujoco, mj_actions, 1))
    mj_period = mujoco.unwrapped.get_attr("dt")[0] if hasattr(mujoco, "get_attr") else 0.04

    print(f"{args.envs} copies, control {args.control}, energy weight {args.energy_weight:g}")
    print(
        f"salamuscle vector env: {rate:,.0f} env steps/s ({rate * period:,.0f} simulated s/s, "
        f"{period * 1e3:g} ms per step)"
    )
    print(f"SyncVectorEnv of SwimEnv: {sync_rate:,.0f} env steps/s")
    print(
        f"MuJoCo Swimmer-v5 sync vector env: {mj_rate:,.0f} env steps/s "
        f"({mj_rate * mj_period:,.0f} simulated s/s, {mj_period * 1e3:g} ms per step)"
    )
    print(
        f"env_steps_per_second={rate:.0f} sync_env_steps_per_second={sync_rate:.0f} "
        f"mujoco_env_steps_per_second={mj_rate:.0f} ratio_vs_sync={rate / sync_rate:.2f} "
        f"ratio_vs_mujoco={rate / mj_rate:.2f}"
    )


if __name__ == "__main__":
    main()
