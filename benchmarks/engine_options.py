"""What the engine's options cost, and what the moment arm changes.

1. Throughput (simulated s per wall s) of P = 200 muscle-driven sets of the salamander
   robot with its tail, 10 s at the default step, recorded as
   `benchmarks/engine_throughput.py` records them (every 10 ms, no muscle records): the
   default engine (drag and added mass, no energy model), then one option at a time: the
   energy model (Umberger 2010), Lighthill's reactive tail-tip force
   (``Water(reactive=1)``), the consistent moment arm r/2 sec^2(theta/2), the joints'
   tissue spring and damper, series tendons (ratio 0.1 on every joint,
   `salamuscle.model.tendon`; issue 15 allows 2x) and two fibre types (fast share 0.3,
   `salamuscle.model.fibres`). The runs alternate, ``--repeats`` times, and the fastest of
   each counts: this machine's speed varies within minutes, and alternating exposes all to
   the same phases; each round starts one configuration further along. With ``--base
   COMMIT`` (e.g. 6e57d83, the engine before the one-truth issue), that commit's
   `benchmarks/engine_throughput.py` runs in a worktree among them, and every row is also
   given as a ratio to its default engine.
2. The shipped fit swum for 10 s with each moment arm: the muscles' net and positive work,
   the joints' (tau theta'), the metabolic energy (Umberger 2010), speed and kinematic
   error over the last 5 s.

    python benchmarks/engine_options.py [--sets 200] [--repeats 3] [--base COMMIT]

The last line is exactly: energy_cost_ratio=E reactive_cost_ratio=X
consistent_arm_cost_ratio=Y tissue_cost_ratio=S tendon_cost_ratio=Z fibre_types_cost_ratio=W
(each the default engine's rate over the option's, in this build) and, with ``--base``,
default_vs_base=R (this build's default rate over the base's).
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from salamuscle.analysis import analyse
from salamuscle.io.parameter_file import default_set
from salamuscle.model import morphology
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import thesis_target
from salamuscle.model.water import Water
from salamuscle.simulate import simulate

DURATION = 10.0
TRANSIENT = 5.0


DEFAULT = "default (drag + added mass)"
# Each option's row: (keyword arguments of `simulate` beside the default's, parameters).
OPTIONS = {
    "+ energy (Umberger 2010)": ("energy", {"energy_model": "umberger2010"}, {}),
    "+ reactive tail force": ("reactive", {"water": Water(reactive=1.0)}, {}),
    "+ consistent moment arm": ("consistent_arm", {"moment_arm": "consistent"}, {}),
    "+ tissue (0.05 N*m/rad)": (
        "tissue",
        {},
        {"tissue_stiffness": 0.05, "tissue_damping": 0.005},
    ),
    "+ tendons (ratio 0.1)": ("tendon", {}, {"tendon_ratio": 0.1}),
    "+ fibre types (fast 0.3)": ("fibre_types", {}, {"fast_fraction": 0.3}),
}


def _rate(robot, params, options: dict) -> float:
    start = time.perf_counter()
    simulate(
        robot,
        params,
        duration=DURATION,
        record_muscles=False,
        **({"energy_model": None} | options),
    )
    return params.n_sets * DURATION / (time.perf_counter() - start)


def _base_rate(tree: Path, n_sets: int) -> float:
    """One timed run of the base tree's own default-engine benchmark (sim-s/s)."""
    done = subprocess.run(
        [
            sys.executable,
            "benchmarks/engine_throughput.py",
            f"--sets={n_sets}",
            f"--duration={DURATION}",
            "--repeats=1",
            "--mujoco-sets=1",
            "--mujoco-duration=0.02",
        ],
        cwd=tree,
        env=os.environ | {"PYTHONPATH": str(tree / "src")},
        capture_output=True,
        text=True,
        check=True,
    )
    found = re.findall(r"^sim_seconds_per_wall_second=([0-9.]+)", done.stdout, re.M)
    if not found:
        raise SystemExit(f"the base's benchmark printed no figure:\n{done.stdout}{done.stderr}")
    return float(found[-1])


def throughput(n_sets: int, repeats: int, base_tree: Path | None) -> dict[str, float]:
    """Fastest rate (sim-s/s) of each configuration (and of the base's default engine, as
    "base") over ``repeats`` alternating runs."""
    robot = morphology.preset("salamander")
    params = MuscleParameters.uniform(robot.n_joints, n_sets=n_sets)
    configs = {DEFAULT: ({}, params)} | {
        name: (options, replace(params, **changed) if changed else params)
        for name, (_, options, changed) in OPTIONS.items()
    }
    for options, sets in configs.values():  # compile outside the timing
        _rate(robot, sets.select(0), options)
    best = dict.fromkeys(configs, 0.0)
    if base_tree is not None:
        _base_rate(base_tree, 2)  # the base compiles outside the timing
        best["base"] = 0.0
    names = [*configs, *(["base"] if base_tree is not None else [])]
    for round_ in range(repeats):
        # Each round starts one further along the list: no configuration always runs
        # first, or always just after the base's process.
        shift = round_ % len(names)
        for name in names[shift:] + names[:shift]:
            if name == "base":
                rate = _base_rate(base_tree, n_sets)
            else:
                rate = _rate(robot, configs[name][1], configs[name][0])
            best[name] = max(best[name], rate)
    return best


def moment_arm_energy() -> list[tuple[str, ...]]:
    """One row per moment arm: the shipped fit's work, energy, speed and error."""
    robot = morphology.preset("salamander")
    params = default_set(robot, 1.0).parameters(robot)
    rows = []
    for arm in ("thesis", "consistent"):
        traj = simulate(robot, params, duration=DURATION, moment_arm=arm, record_interval=0.002)
        late = traj.time >= TRANSIENT
        step = traj.time[1] - traj.time[0]
        na = robot.n_joints
        per_muscle = traj.muscle_force[0] * traj.muscle_velocity[0]
        muscle_power = per_muscle.sum(axis=(1, 2))
        positive_power = np.clip(per_muscle, 0, None).sum(axis=(1, 2))
        joint_power = (traj.joint_torque[0, :, :na] * traj.joint_velocities[0, :, :na]).sum(axis=1)
        metabolic = traj.energy_rate[0].sum(axis=(1, 2))
        result = analyse(traj, target=thesis_target(), transient=TRANSIENT)[0]
        rows.append(
            (
                arm,
                f"{muscle_power[late].sum() * step:.3f}",
                f"{positive_power[late].sum() * step:.3f}",
                f"{joint_power[late].sum() * step:.3f}",
                f"{metabolic[late].sum() * step:.2f}",
                f"{result.speed_bl_per_s:.4f}",
                f"{result.error:.4f}",
            )
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--base", help="a commit whose default engine every row is compared to")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        tree = None
        if args.base:
            tree = Path(scratch) / "base"
            subprocess.run(
                ["git", "worktree", "add", "--detach", str(tree), args.base],
                check=True,
                capture_output=True,
            )
        try:
            rates = throughput(args.sets, args.repeats, tree)
        finally:
            if tree is not None:
                subprocess.run(["git", "worktree", "remove", "--force", str(tree)], check=False)
    default = rates[DEFAULT]
    base = rates.pop("base", None)
    print(f"P = {args.sets}, {DURATION:g} s, fastest of {args.repeats} alternating runs")
    against = f", against {args.base}'s default ({base:.0f} sim-s/s)" if base else ""
    print(f"  cost: this build's default rate over the row's{against}")
    for name, rate in rates.items():
        line = f"  {name:28s} {rate:8.0f} sim-s/s   cost x{default / rate:.3f}"
        print(line + (f"   x{rate / base:.3f} of {args.base}'s default" if base else ""))
    print()
    print(f"Shipped fit, {DURATION:g} s, over the last {DURATION - TRANSIENT:g} s (J):")
    header = ("arm", "muscle work", "muscle +work", "joint work", "metabolic", "BL/s", "error")
    print("  " + " | ".join(header))
    for row in moment_arm_energy():
        print("  " + " | ".join(row))
    line = " ".join(
        f"{key}_cost_ratio={default / rates[name]:.3f}" for name, (key, _, _) in OPTIONS.items()
    )
    print(line + (f" default_vs_base={default / base:.3f}" if base else ""))


if __name__ == "__main__":
    main()
