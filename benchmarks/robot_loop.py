"""The robot head's loop on this machine: the compute of one cycle for 8 joints (muscle
mode: stimulation, activation, muscle forces, torques, energy rates; the implicit law, the
explicit one, two fibre types, and muscle-tendon units) against the same
computation through the public numpy functions (the reference, same run), one module's
loop in the modules architecture, the shipped fitted set's simulated error against its
emulated error with the muscles in the head and in the modules, and the jitter
of the real-time loop against the robot emulated in a thread.

    python benchmarks/robot_loop.py [--cycles 20000] [--seconds 5] [--period 0.01]

Prints the figures; docs/robot.md quotes them.
"""

import argparse
import dataclasses
import math
import time

import numpy as np

from salamuscle.model import joint, morphology, muscle
from salamuscle.model.parameters import MuscleParameters
from salamuscle.robot import defaults
from salamuscle.robot.controller import LoopSettings
from salamuscle.robot.cyclelog import timing
from salamuscle.robot.drive import Drive
from salamuscle.robot.firmware import ModuleFirmware
from salamuscle.robot.session import emulate, robot_test_stimulation
from salamuscle.studies.robot import Plan, architecture_study


def drive_cycle_us(
    cycles: int,
    fast_fraction: float | None = None,
    law: str = "implicit",
    tendon_ratio: float | None = None,
) -> float:
    robot = morphology.preset("salamander")
    params = MuscleParameters.uniform(8)
    if fast_fraction is not None:
        params = dataclasses.replace(params, fast_fraction=np.full((1, 8), fast_fraction))
    if tendon_ratio is not None:
        params = dataclasses.replace(params, tendon_ratio=np.full((1, 8), tendon_ratio))
    drive = Drive(robot, "muscle", params, robot_test_stimulation(robot), law=law)
    rng = np.random.default_rng(0)
    theta, theta_dot = rng.uniform(-0.5, 0.5, 8), rng.uniform(-3.0, 3.0, 8)
    drive.warm_up()
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        for k in range(cycles):
            drive.step(k * 0.002, 0.002, theta, theta_dot)
        best = min(best, (time.perf_counter() - start) / cycles)
    return best * 1e6


def module_tick_us(cycles: int) -> float:
    """One loop of one module's firmware (the modules architecture, `salamuscle.robot.firmware`):
    its stimulation from the broadcast phase, its two muscles and the implicit law, in this
    Python reference; a module at 1 kHz has 1000 us."""
    robot = morphology.preset("salamander")
    drive = Drive(robot, "muscle", MuscleParameters.uniform(8), robot_test_stimulation(robot))
    module = ModuleFirmware(drive, 3)
    module.on_broadcast(0.0, 0.0)
    module.tick(0.0, 0.0)
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        for k in range(cycles):
            module.tick(k * 1e-3, 0.1 * math.sin(k * 6.283e-3))
            if k % 8 == 0:
                module.on_broadcast(k * 1e-3, k * 1e-3 * 0.5)
        best = min(best, (time.perf_counter() - start) / cycles)
    return best * 1e6


def numpy_cycle_us(cycles: int) -> float:
    """The same cycle through the public, checked numpy functions of `salamuscle.model.muscle`
    and `salamuscle.model.joint`: what the compiled loop replaces."""
    robot = morphology.preset("salamander")
    stimulation = robot_test_stimulation(robot)
    p = MuscleParameters.uniform(8)
    rng = np.random.default_rng(0)
    theta, theta_dot = rng.uniform(-0.5, 0.5, 8), rng.uniform(-3.0, 3.0, 8)
    a = np.zeros((8, 2))
    d, r, w = robot.segment_lengths, p.r[0], joint.rescaled_w()
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        for k in range(cycles):
            u = stimulation.at(np.array([k * 0.002]))[0]
            a = muscle.activation_step(a, u, 0.002)
            lengths = np.stack(joint.muscle_lengths(theta, d, r), axis=1)
            v = np.stack(joint.muscle_velocities(theta, theta_dot, r), axis=1)
            force = muscle.muscle_force(a, lengths, v, p.f_max[0][:, None], p.l_opt[0][:, None], w)
            joint.joint_torque(force[:, 0], force[:, 1], r)
        best = min(best, (time.perf_counter() - start) / cycles)
    return best * 1e6


def realtime_jitter(seconds: float, period: float):
    robot = morphology.preset("salamander")
    drive = Drive(robot, "muscle", MuscleParameters.uniform(8), robot_test_stimulation(robot))
    run = emulate(robot, drive, LoopSettings(period_s=period, duration_s=seconds), clock="real")
    starts = run.log["t_start_s"].to_numpy()
    late = np.diff(starts) - period
    return timing(run.log), float(np.percentile(np.abs(late), 99))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=20000)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--period", type=float, default=0.01)
    args = parser.parse_args()
    ours = drive_cycle_us(args.cycles)
    explicit = drive_cycle_us(args.cycles, law="explicit")
    typed = drive_cycle_us(args.cycles, fast_fraction=0.3)
    units = drive_cycle_us(args.cycles, tendon_ratio=0.3)
    reference = numpy_cycle_us(max(1, args.cycles // 10))
    tick = module_tick_us(args.cycles)
    print(
        f"compute per cycle, 8 joints: {ours:.1f} us (numpy reference {reference:.1f} us, "
        f"ratio {reference / ours:.1f}); the explicit law {explicit:.1f} us; two fibre types "
        f"(fast share 0.3) {typed:.1f} us; tendons (ratio 0.3) {units:.1f} us"
    )
    print(f"one module's loop (the modules architecture, Python reference): {tick:.1f} us")
    study = architecture_study(
        Plan(broadcast_periods=(defaults.PERIOD_S,)), with_faults=False, with_sets=False
    )
    errors = {r["architecture"]: r for r in study["runs"]}
    print(
        f"the shipped fitted set, 10 s at {defaults.PERIOD_S * 1e3:g} ms, default latencies: "
        f"simulated error {study['engine']['error']:.3f} (the modules' armature); emulated, "
        f"muscles in the head {errors['head']['error']:.3f} "
        f"({errors['head']['error_ratio']:.2f}x), in the modules "
        f"{errors['modules']['error']:.3f} ({errors['modules']['error_ratio']:.2f}x)"
    )
    t, p99 = realtime_jitter(args.seconds, args.period)
    print(
        f"real-time loop, {args.period * 1e3:g} ms period, {t.cycles} cycles against the "
        f"emulated robot in a thread: mean cycle {t.mean_s['cycle_s'] * 1e3:.3f} ms (read "
        f"{t.mean_s['read_s'] * 1e3:.3f}, compute {t.mean_s['compute_s'] * 1e3:.3f}, write "
        f"{t.mean_s['write_s'] * 1e3:.3f}), mean period {t.mean_period_s * 1e3:.3f} ms, jitter "
        f"(sd of the period) {t.jitter_s * 1e3:.3f} ms, 99th percentile of the lateness "
        f"{p99 * 1e3:.3f} ms, overruns {t.overruns}"
    )
    print(
        f"jitter_ms={t.jitter_s * 1e3:.4f} compute_us={ours:.2f} "
        f"numpy_ratio={reference / ours:.2f} module_tick_us={tick:.2f} "
        f"head_error_ratio={errors['head']['error_ratio']:.3f} "
        f"modules_error_ratio={errors['modules']['error_ratio']:.3f}"
    )


if __name__ == "__main__":
    main()
