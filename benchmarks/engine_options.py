"""What the engine's options cost, and what the moment arm changes.

1. Throughput (simulated s per wall s) of P = 200 muscle-driven sets of the salamander
   robot with its tail, 10 s at the default step, with today's water (drag and added
   mass) and with Lighthill's reactive tail-tip force on (``Water(reactive=1)``), with
   the thesis' moment arm r/2 against the consistent r/2 sec^2(theta/2), with series
   tendons (ratio 0.1 on every joint, `salamuscle.model.tendon`; issue 15 allows 2x) and with
   two fibre types (fast share 0.3, `salamuscle.model.fibres`). The runs alternate,
   ``--repeats`` times, and the fastest of each counts: this machine's speed varies
   within minutes, and alternating exposes all to the same phases.
2. The shipped fit swum for 10 s with each moment arm: the muscles' net and positive work,
   the joints' (tau theta'), the metabolic energy (Umberger 2010), speed and kinematic
   error over the last 5 s.

    python benchmarks/engine_options.py [--sets 200] [--repeats 3]

The last line is exactly: reactive_cost_ratio=X consistent_arm_cost_ratio=Y
tendon_cost_ratio=Z fibre_types_cost_ratio=W
"""

import argparse
import time
from dataclasses import replace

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


def _rate(robot, params, water: Water, moment_arm: str) -> float:
    start = time.perf_counter()
    simulate(
        robot,
        params,
        duration=DURATION,
        water=water,
        moment_arm=moment_arm,
        record_interval=0.05,
        record_muscles=False,
    )
    return params.n_sets * DURATION / (time.perf_counter() - start)


def throughput(n_sets: int, repeats: int) -> dict[str, float]:
    """Fastest rate (sim-s/s) of each configuration over ``repeats`` alternating runs."""
    robot = morphology.preset("salamander")
    params = MuscleParameters.uniform(robot.n_joints, n_sets=n_sets)
    configs = {
        "drag + added mass": (Water(), "thesis", params),
        "+ reactive tail force": (Water(reactive=1.0), "thesis", params),
        "+ consistent moment arm": (Water(), "consistent", params),
        "+ tendons (ratio 0.1)": (Water(), "thesis", replace(params, tendon_ratio=0.1)),
        "+ fibre types (fast 0.3)": (Water(), "thesis", replace(params, fast_fraction=0.3)),
    }
    for water, arm, sets in configs.values():  # compile outside the timing
        simulate(robot, sets.select(0), duration=0.1, water=water, moment_arm=arm)
    best = dict.fromkeys(configs, 0.0)
    for _ in range(repeats):
        for name, (water, arm, sets) in configs.items():
            best[name] = max(best[name], _rate(robot, sets, water, arm))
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
    args = parser.parse_args()
    rates = throughput(args.sets, args.repeats)
    base = rates["drag + added mass"]
    print(f"P = {args.sets}, {DURATION:g} s, fastest of {args.repeats} alternating runs")
    for name, rate in rates.items():
        print(f"  {name:26s} {rate:8.0f} sim-s/s   cost x{base / rate:.3f}")
    print()
    print(f"Shipped fit, {DURATION:g} s, over the last {DURATION - TRANSIENT:g} s (J):")
    header = ("arm", "muscle work", "muscle +work", "joint work", "metabolic", "BL/s", "error")
    print("  " + " | ".join(header))
    for row in moment_arm_energy():
        print("  " + " | ".join(row))
    ratios = {
        "reactive_cost_ratio": "+ reactive tail force",
        "consistent_arm_cost_ratio": "+ consistent moment arm",
        "tendon_cost_ratio": "+ tendons (ratio 0.1)",
        "fibre_types_cost_ratio": "+ fibre types (fast 0.3)",
    }
    print(" ".join(f"{key}={base / rates[name]:.3f}" for key, name in ratios.items()))


if __name__ == "__main__":
    main()
