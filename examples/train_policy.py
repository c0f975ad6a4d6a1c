"""Train a policy on the swimmer's Gymnasium vector env with an evolution strategy.

    python examples/train_policy.py OUT_DIR [--generations 60] [--population 16]
        [--steps 150]

The policy sets the CPG's drive and turning (`salamuscle/SwimCPG-v0`) from the observation,
a linear map squashed into the action box; CMA-ES (pycma) searches its weights, each
generation's candidates swimming side by side as the copies of one `SwimVectorEnv`, so a
generation is one batched engine call per env step. The return (speed minus the weighted
metabolic cost, docs/envs.md) rises from the first generation's, and the script prints,
for scale, that of the chain's own drive held (1 Hz, straight ahead); it writes
``returns.csv`` (generation, mean and best return) and ``returns.png``, and prints them.

An evolution strategy is the reinforcement-learning method that needs no gradient and no
deep-learning framework (Salimans et al. 2017); with Stable-Baselines3 installed,
``train_ppo.py`` trains the same env with its PPO.
"""

import argparse
import csv
from pathlib import Path

import cma
import numpy as np
from swim_returns import episode_returns, held_drive_label, held_drive_returns

from salamuscle.envs import SwimVectorEnv
from salamuscle.report.curves import save_figure, subplots

# Rough scales of the observation's parts, so that one weight scale suits them all:
# joint angles (rad), rates (rad/s), head velocities (BL/s), heading rate, cos and sin.
ANGLE, RATE, SPEED = 0.3, 3.0, 0.5


def _scales(env: SwimVectorEnv) -> np.ndarray:
    nj = env.batch.n_joints
    return np.concatenate([np.full(nj, ANGLE), np.full(nj, RATE), [SPEED, SPEED, 1, 1, 1]])


def returns_of(env: SwimVectorEnv, weights: np.ndarray, steps: int, seed: int) -> np.ndarray:
    """Each copy's return over ``steps`` steps under its policy ``weights`` (P, 2, D + 1)."""
    low, high = env.single_action_space.low, env.single_action_space.high
    scale = _scales(env)

    def act(obs: np.ndarray) -> np.ndarray:
        x = np.concatenate([obs / scale, np.ones((env.num_envs, 1))], axis=1)
        z = np.einsum("pad,pd->pa", weights, x)
        return (low + (high - low) / (1.0 + np.exp(-z))).astype(np.float32)

    return episode_returns(env, act, steps, seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument("--population", type=int, default=16)
    parser.add_argument("--steps", type=int, default=150)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    env = SwimVectorEnv(args.population, max_episode_steps=args.steps, control="cpg")
    size = 2 * (env.single_observation_space.shape[0] + 1)
    strategy = cma.CMAEvolutionStrategy(
        np.zeros(size), 0.5, {"popsize": args.population, "seed": 1, "verbose": -9}
    )
    rows = []
    for generation in range(args.generations):
        candidates = np.array(strategy.ask())
        weights = candidates.reshape(args.population, 2, -1)
        returns = returns_of(env, weights, args.steps, seed=generation)
        strategy.tell(list(candidates), list(-returns))  # CMA-ES minimises
        rows.append((generation, float(returns.mean()), float(returns.max())))
        print(f"generation {generation}: mean {returns.mean():.3f}, best {returns.max():.3f}")

    # The yardstick: the chain's own drive of 1 Hz, held, on the last generation's starts.
    baseline = held_drive_returns(env, args.steps, seed=args.generations - 1).mean()
    print(f"{held_drive_label(env)}: return {baseline:.3f}")

    with open(args.out / "returns.csv", "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["generation", "mean_return", "best_return"])
        writer.writerows(rows)
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    gens = [r[0] for r in rows]
    ax.plot(gens, [r[1] for r in rows], "o-", label="mean")
    ax.plot(gens, [r[2] for r in rows], "s--", label="best")
    ax.set_xlabel("generation")
    ax.set_ylabel(f"return over {args.steps} steps")
    ax.set_title("CMA-ES on salamuscle/SwimCPG-v0")
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, args.out / "returns.png")
    print(f"wrote {args.out / 'returns.csv'} and {args.out / 'returns.png'}")


if __name__ == "__main__":
    main()
