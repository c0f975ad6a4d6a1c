"""Convergence of the engine's step: errors against a 0.1 ms reference, the thesis' step.

For random muscle parameter sets from the thesis' Full box (salamander with tail,
reconstructed EMG at 1 Hz, 10 s), each step size is compared with the 0.1 ms run on:
forward speed and joint amplitudes ((max-min)/2) over 5-10 s (median over sets of the
relative error; for amplitudes the worst joint), the Spearman rank correlation of the
thesis' fitness 1/error over the sets, and the wall time per set and simulated second.
The reference is the second-order (extrapolated) integrator at 0.1 ms. Prints a markdown
table (docs/engine.md holds one).

    python benchmarks/convergence.py [--sets 40] [--seed 0] [--integrator bdf2|extrapolated|euler]

With ``--presets``, every robot preset (with its tail where it has one, and without) swims
instead, with the muscles `salamuscle swim` gives it by default, at the steps of
`PRESET_STEPS_MS` and at the 0.1 ms reference: per preset, the relative error of the
forward speed and of the largest joint amplitude over 5-10 s against the step, and the
order measured between successive steps, log2(error(h) / error(h/2)).
"""

import argparse
import time

import numpy as np
from scipy.stats import spearmanr

from salamuscle import analysis
from salamuscle.analysis import kinematic_error
from salamuscle.model import morphology
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import thesis_target
from salamuscle.simulate import DEFAULT_INTEGRATOR, INTEGRATORS, simulate
from salamuscle.swim import prepare_swim

STEPS_MS = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 7.5, 10.0)
PRESET_STEPS_MS = (4.0, 2.0, 1.0, 0.5, 0.25)
REFERENCE_MS = 0.1


def full_box(n_sets: int, n_joints: int, rng: np.random.Generator) -> MuscleParameters:
    shape = (n_sets, n_joints)
    return MuscleParameters(
        f_max=rng.uniform(0.0, 200.0, shape),
        l_opt=rng.uniform(0.095 * 0.724, 0.095 * 1.615, shape),
        r=rng.uniform(0.001, 0.0633 * 1.105 * 2, shape),
        time_lag=rng.uniform(0.0, 1.0, n_sets),
    )


def metrics(traj, robot):
    keep = traj.time >= 5.0
    head = traj.head_pose[:, keep, :2]
    speed = np.linalg.norm(head[:, -1] - head[:, 0], axis=1) / (traj.time[keep][-1] - 5.0)
    angles = traj.actuated_angles[:, keep]
    amplitude = (angles.max(axis=1) - angles.min(axis=1)) / 2
    error = kinematic_error(angles, traj.time[keep], thesis_target())
    return speed / robot.reference_length, amplitude, 1.0 / error


def preset_swim(robot, dt: float, integrator: str):
    """(speed in BL/s, largest joint amplitude in rad) of ``robot`` swimming 10 s on its
    default muscles and EMG at ``dt``; NaN where the swim did not stay finite."""
    setup = prepare_swim(robot, animation=False, step_check=False)
    traj = simulate(
        robot,
        setup.params,
        setup.stimulation,
        setup.duration,
        dt,
        water=setup.water,
        w=setup.w,
        record_muscles=False,
        energy_model=None,
        integrator=integrator,
    )
    if not traj.ok[0] or traj.rang[0]:
        return np.nan, np.nan
    result = analysis.analyse(traj, transient=setup.transient, frequency=setup.frequency)[0]
    return result.speed_bl_per_s, float(np.max(result.amplitude_rad))


def preset_table(integrator: str) -> None:
    """Print the per-preset convergence table (``--presets``)."""
    header = " | ".join(f"{h:g} ms" for h in PRESET_STEPS_MS)
    print(f"| robot | quantity | {header} |")
    print("|---|---|" + "---|" * len(PRESET_STEPS_MS))
    for name in morphology.PRESETS:
        tails = (True, False) if name in morphology.TAILED_PRESETS else (True,)
        for tail in tails:
            robot = morphology.preset(name, tail)
            label = name if tail or name not in morphology.TAILED_PRESETS else f"{name}, no tail"
            ref = preset_swim(robot, REFERENCE_MS * 1e-3, "extrapolated")
            runs = [preset_swim(robot, h * 1e-3, integrator) for h in PRESET_STEPS_MS]
            for q, quantity in enumerate(("speed", "amplitude")):
                errors = [abs(run[q] - ref[q]) / abs(ref[q]) for run in runs]
                cells = []
                for k, error in enumerate(errors):
                    order = ""
                    if k + 1 < len(errors) and errors[k + 1] > 0 and np.isfinite(error):
                        order = f" (order {np.log2(error / errors[k + 1]):.1f})"
                    cells.append("not finite" if np.isnan(error) else f"{error:.2%}{order}")
                print(f"| {label} | {quantity} | " + " | ".join(cells) + " |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sets", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--integrator", default=DEFAULT_INTEGRATOR, choices=tuple(INTEGRATORS))
    parser.add_argument("--presets", action="store_true", help="every preset, its default muscles")
    args = parser.parse_args()
    if args.presets:
        preset_table(args.integrator)
        return
    robot = morphology.preset("salamander")
    params = full_box(args.sets, robot.n_joints, np.random.default_rng(args.seed))
    simulate(robot, params, duration=0.05, dt=1e-3)  # compile outside the timings
    results = {}
    reference_run = simulate(
        robot,
        params,
        duration=10.0,
        dt=REFERENCE_MS * 1e-3,
        record_muscles=False,
        energy_model=None,
        integrator="extrapolated",
    )
    ref_speed, ref_amp, ref_fit = metrics(reference_run, robot)
    ref_ok = reference_run.ok
    for step_ms in STEPS_MS:
        start = time.perf_counter()
        traj = simulate(
            robot,
            params,
            duration=10.0,
            dt=step_ms * 1e-3,
            record_muscles=False,
            energy_model=None,
            integrator=args.integrator,
        )
        wall = time.perf_counter() - start
        results[step_ms] = (metrics(traj, robot), wall, traj.ok)
    print(
        "| step (ms) | speed error | amplitude error | fitness rank correlation | "
        "finite sets | wall s per set-second |"
    )
    print("|---|---|---|---|---|---|")
    for step_ms, ((speed, amp, fit), wall, ok) in results.items():
        good = ok & ref_ok
        speed_err = np.median(np.abs(speed[good] - ref_speed[good]) / ref_speed[good])
        amp_err = np.median(np.max(np.abs(amp[good] - ref_amp[good]) / ref_amp[good], axis=1))
        rho = spearmanr(fit[good], ref_fit[good]).statistic
        print(
            f"| {step_ms:g} | {speed_err:.2%} | {amp_err:.2%} | {rho:.4f} | "
            f"{ok.sum()}/{ok.size} | {wall / (args.sets * 10):.2e} |"
        )


if __name__ == "__main__":
    main()
