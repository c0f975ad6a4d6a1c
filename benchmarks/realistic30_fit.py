"""The 30-segment model fitted: CMA-ES on the realistic-30 robot with its tail, the Full
space (88 dimensions) or another (``--space profile``, 32), 1 Hz, 10 s per particle (error
from 5 s), against thesis table 2.1 carried along the body to its 29 joints (docs/fitting.md,
"Targets for other robots"), at the robot's own swim step (BDF2, 0.25 ms) unless told.
The same fit as

    salamuscle fit --robot realistic-30 --population 100 --iterations 200 --seed 1 \\
        --store STORE --name realistic30-cmaes

Run it as

    python benchmarks/realistic30_fit.py [--population 100] [--iterations 200] [--seed 1]
        [--space full] [--dt S] [--integrator bdf2] [--start SET] [--sigma0 S]
        [--emg-wave-speed 1.0] [--name NAME] [--store /tmp/realistic30/runs.sqlite]
        [--max-minutes M]

``--emg-wave-speed 0.7 --start fitted --sigma0 0.1 --population 32 --iterations 4000
--max-minutes 10`` made the shipped set ``fitted-realistic-30`` (docs/fitting.md).

``--max-minutes M`` stops the run after the iteration that passes M minutes (the issue's
budget is 10); a run stopped or killed resumes where it stopped when the same command is
given again with the same store and name. The figures to compare across machines are the
evaluations and simulated steps, not seconds.

It prints, after the fit: the fit's wall time (the stored iterations' sum, s), the number
of evaluations (particle swims) and of simulated steps, the best set's error (the thesis'
error, MODEL.md section 6), the set re-evaluated, its error joint by joint, and the same
set swum with `salamuscle.swim` (BDF2) at a half, a quarter and an eighth of the search
step: how far the search step's error is from the converged one.
"""

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.fitting.run import FitConfig, best_parameters, run_fit
from salamuscle.fitting.store import RunStore
from salamuscle.swim import simulate_swim

NAME = "realistic30-cmaes"


def per_joint_error(traj, target, transient: float, frequency: float) -> np.ndarray:
    """Each joint's share of the thesis' error: mean over the window of
    |theta - theta_desired| / A_j (set 0; the error is their mean)."""
    window = analysis.analysis_window(traj.time, frequency, transient)
    angles = traj.actuated_angles[0, window]
    desired = target.desired_angles(traj.time[window], frequency)
    return np.mean(np.abs(angles - desired), axis=0) / target.amplitude_rad


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--population", type=int, default=100)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--space", default="full")
    parser.add_argument(
        "--dt", type=float, default=None, help="search step (s); default: the robot's own"
    )
    parser.add_argument("--integrator", default="bdf2", help="search integrator")
    parser.add_argument(
        "--start", default=None, help="start at this set (`fit --start`: e.g. fitted, carried)"
    )
    parser.add_argument("--sigma0", type=float, default=None, help="CMA-ES's initial step")
    parser.add_argument(
        "--emg-wave-speed", type=float, default=1.0, help="the reconstructed EMG's, BL/cycle"
    )
    parser.add_argument("--name", default=NAME, help="the run's name in the store")
    parser.add_argument("--store", type=Path, default=Path("/tmp/realistic30/runs.sqlite"))
    parser.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="stop (resumably) after the iteration that passes this much wall time",
    )
    args = parser.parse_args()
    config = FitConfig(
        robot="realistic-30",
        space=args.space,
        optimizer="cmaes",
        population=args.population,
        iterations=args.iterations,
        seed=args.seed,
        dt=args.dt,
        integrator=args.integrator,
        start=args.start,
        emg_wave_speed=args.emg_wave_speed,
        optimizer_options={} if args.sigma0 is None else {"sigma0": args.sigma0},
    )
    args.store.parent.mkdir(parents=True, exist_ok=True)
    with RunStore(args.store) as store:
        resume = args.name in store.names()
        if resume and FitConfig.from_dict(store.run(args.name).config) != config:
            raise SystemExit(f"{args.store} holds a {args.name} run with other settings.")
        if not resume or store.run(args.name).status != "done":
            # Compile (or load numba's cache) outside the timed iterations.
            warm_up = FitConfig(
                robot="realistic-30",
                population=2,
                iterations=1,
                duration=1.0,
                transient=0.0,
                dt=config.dt,
                integrator=args.integrator,
            )
            with tempfile.TemporaryDirectory() as folder, RunStore(Path(folder) / "w.sqlite") as w:
                run_fit(warm_up, w, "warm-up")
            start = time.perf_counter()
            run_fit(
                config,
                store,
                args.name,
                resume=resume,
                progress=lambda r: print(
                    f"iteration {r.iteration}/{r.iterations}: best fitness "
                    f"{r.best_fitness:.5g}, error {r.best_error or float('nan'):.4f}, "
                    f"{r.wall_s:.1f} s",
                    flush=True,
                ),
                should_stop=lambda: (
                    args.max_minutes is not None
                    and time.perf_counter() - start > 60 * args.max_minutes
                ),
            )
        record = store.run(args.name)
        wall = float(store.history(args.name).wall_s.sum())
    space, objective = config.build()
    params = best_parameters(config, record.best_unit)
    steps = round(config.duration / config.dt)
    evaluations = config.population * record.iterations
    print(
        f"robot realistic-30 ({objective.robot.n_joints} actuated joints), space {config.space} "
        f"({space.dimension} dimensions), CMA-ES {config.population} x {record.iterations}, "
        f"{config.duration:g} s per swim at {config.dt * 1e3:g} ms ({config.integrator})"
    )
    print(f"status={record.status} iterations={record.iterations}/{config.iterations}")
    print(f"evaluations={evaluations} simulated_steps={evaluations * steps}")
    print(f"fit_wall_seconds={wall:.0f} ({wall / record.iterations:.1f} s per iteration)")
    print(f"fit_error={record.best_evaluation['error']:.4f} fitness={record.best_fitness:.4f}")
    traj = objective.simulate(params)
    again = objective.score(traj).error[0]
    print(f"the best set re-evaluated by the objective: error {again:.4f}")
    shares = per_joint_error(traj, objective.target, config.transient, config.frequency)
    print("per joint |theta - target| / A: " + " ".join(f"{e:.2f}" for e in shares))
    amplitudes = objective.target.amplitude_rad
    print("target amplitudes (rad): " + " ".join(f"{a:.3f}" for a in amplitudes))
    # `salamuscle swim` integrates with BDF2; at finer steps it shows how far the search
    # step's error is from the converged one.
    base = config.swim_setup(record.best_unit, built=(space, objective))
    for dt in (config.dt / 2, config.dt / 4, config.dt / 8):
        setup = dataclasses.replace(base, dt=dt)
        _, swum, _ = simulate_swim(setup)
        print(
            f"swum (salamuscle.swim, BDF2) at {dt * 1e3:g} ms: error {swum.error:.4f}, "
            f"speed {swum.speed_bl_per_s:.3f} BL/s"
        )


if __name__ == "__main__":
    main()
