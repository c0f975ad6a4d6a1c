"""examples/train_ppo.py: Stable-Baselines3's PPO on `salamuscle/SwimCPG-v0` learns, and
what it prints is what it wrote and what its saved policy swims in the plain Gymnasium env.
Skipped without stable_baselines3 (the `rl` extra, and torch)."""

import csv
import importlib
import re
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from test_examples import EXAMPLES, run_with

import salamuscle.envs  # noqa: F401  (registers the ids)

STEPS = 150
EVAL_SEED = 10_000


def figure(text: str, label: str) -> float:
    match = re.search(re.escape(label) + r" (-?\d+\.\d+)", text)
    assert match, f"{label!r} not in:\n{text}"
    return float(match.group(1))


def unit_to_box(action: np.ndarray, box: gym.spaces.Box) -> np.ndarray:
    a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    return box.low + (a + 1.0) / 2.0 * (box.high - box.low)


def plain_returns(policy) -> np.ndarray:
    """Each evaluation start's return in `gym.make`'s env, one episode at a time."""
    returns = []
    for i in range(16):
        env = gym.make("salamuscle/SwimCPG-v0", max_episode_steps=STEPS)
        obs, _ = env.reset(seed=EVAL_SEED + i)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs, env.action_space))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return np.array(returns)


def test_without_stable_baselines3_one_sentence():
    blocked = (
        "import runpy, sys; sys.modules['stable_baselines3'] = None; "
        f"sys.argv = ['train_ppo.py', 'out']; sys.path.insert(0, {str(EXAMPLES)!r}); "
        f"runpy.run_path({str(EXAMPLES / 'train_ppo.py')!r}, run_name='__main__')"
    )
    done = subprocess.run([sys.executable, "-c", blocked], capture_output=True, text=True)
    assert done.returncode != 0
    message = done.stderr.strip()
    assert "Traceback" not in message and len(message.splitlines()) == 1, message
    assert "pip install torch==2.13.0 stable-baselines3" in message
    assert '".[rl]"' in message


def test_adapter_is_sb3s_dummy_vec_env(monkeypatch):
    """The example's VecEnv over one batch gives what SB3's own DummyVecEnv over
    `gym.make` envs gives, through two same-step auto-resets."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    monkeypatch.syspath_prepend(str(EXAMPLES))
    train_ppo = importlib.import_module("train_ppo")
    n, steps = 3, 6
    ours = train_ppo.SwimmerVecEnv(n, steps, control="cpg")
    theirs = DummyVecEnv([lambda: gym.make("salamuscle/SwimCPG-v0", max_episode_steps=steps)] * n)
    box = theirs.action_space
    ours.seed(7)
    theirs.seed(7)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(3)
    ends = 0
    for _ in range(2 * steps + 2):
        action = rng.uniform(-1.2, 1.2, (n, 2)).astype(np.float32)
        obs, rewards, dones, infos = ours.step(action)
        obs2, rewards2, dones2, infos2 = theirs.step(unit_to_box(action, box))
        np.testing.assert_allclose(obs, obs2, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(rewards, rewards2, rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(dones, dones2)
        for info, info2 in zip(infos, infos2, strict=True):
            assert info.get("TimeLimit.truncated") == info2.get("TimeLimit.truncated")
            if "terminal_observation" in info2:
                ends += 1
                last, last2 = info["terminal_observation"], info2["terminal_observation"]
                np.testing.assert_allclose(last, last2, rtol=1e-6, atol=1e-6)
    assert ends == 2 * n


@pytest.mark.slow  # about a minute: PPO for 200,000 env steps on 2 cores
def test_train_ppo_return_rises(tmp_path):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    done = run_with("train_ppo.py", tmp_path, "--timesteps", "200000")
    out = done.stdout
    before = figure(out, "before training: deterministic return")
    after = figure(out, "after training: deterministic return")
    held = figure(out, "constant drive 3.5 (1 Hz), no turning: return")
    first, last = figure(out, "mean return per rollout: first"), figure(out, ", last")

    # returns.csv is what was printed: a rollout is one 150-step episode of each of 16 copies
    with open(tmp_path / "returns.csv", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 84  # 84 x 2400 >= 200,000
    assert [int(r["timesteps"]) for r in rows] == [2400 * (k + 1) for k in range(84)]
    assert float(rows[0]["mean_return"]) == pytest.approx(first, abs=6e-4)
    assert float(rows[-1]["mean_return"]) == pytest.approx(last, abs=6e-4)
    assert (tmp_path / "returns.png").stat().st_size > 10_000

    # independently: the saved policy and the held drive, one plain env at a time
    model = PPO.load(tmp_path / "ppo_swim.zip", device="cpu")
    trained = plain_returns(
        lambda obs, box: unit_to_box(model.predict(obs, deterministic=True)[0], box)
    )
    gait = plain_returns(lambda obs, box: np.float32([3.5, 0.0]))
    assert trained.mean() == pytest.approx(after, rel=0.01)
    assert gait.mean() == pytest.approx(held, abs=6e-4)

    # the return rose: the deterministic policy's, and the exploring one's over training
    assert after > before + 3.0
    assert trained.mean() > gait.mean() + 2.0  # PPO swims better than the chain's own gait
    assert last > first + 15.0
