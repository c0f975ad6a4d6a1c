"""One fitting run end to end, as `salamuscle fit` runs it with its defaults (CMA-ES,
32 sets x 450 iterations at the swim's own step) or, with ``--thesis``, the thesis'
protocol (PSO, 200 particles x 200 iterations): 10 s of swimming each, salamander robot
with its tail, Full space, 1 Hz, into a throw-away store.

    python benchmarks/protocol.py [--thesis] [--iterations N] [--population P]
        [--optimizer pso|cmaes] [--dt S] [--integrator euler|bdf2|extrapolated] [--seed K]
        [--target-error E]

The engine is compiled (or loaded from numba's cache) before the clock starts. The last
two lines are exactly ``protocol_wall_seconds=T population=P iterations=N dt=S
integrator=I`` and ``time_to_error_seconds=T error=E``: the wall time until the best set's
error (at the search step, as the run store keeps it) first reached E (0.127, the thesis'
best, by default), ``nan`` if it never did. Goal: the thesis' error at the default step in
60 s or less on the 2-core development machine.
"""

import argparse
import math
import tempfile
import time
from pathlib import Path

from salamuscle.fitting import defaults
from salamuscle.fitting.run import FitConfig, run_fit
from salamuscle.fitting.store import RunStore
from salamuscle.simulate import INTEGRATORS

THESIS_ERROR = 0.127  # thesis 4.4: the best of its fits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--thesis", action="store_true", help="PSO 200 x 200, the thesis'")
    parser.add_argument("--iterations", type=int)
    parser.add_argument("--population", type=int)
    parser.add_argument("--optimizer", choices=("pso", "cmaes"))
    parser.add_argument("--dt", type=float, default=defaults.SEARCH_DT, help="search step (s)")
    parser.add_argument("--integrator", default=defaults.SEARCH_INTEGRATOR, choices=INTEGRATORS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target-error", type=float, default=THESIS_ERROR)
    args = parser.parse_args()
    protocol = (
        (defaults.THESIS_OPTIMIZER, defaults.THESIS_POPULATION, defaults.THESIS_ITERATIONS)
        if args.thesis
        else (defaults.OPTIMIZER, defaults.POPULATION, defaults.ITERATIONS)
    )
    config = FitConfig(
        optimizer=args.optimizer or protocol[0],
        population=args.population or protocol[1],
        iterations=args.iterations or protocol[2],
        dt=args.dt,
        integrator=args.integrator,
        seed=args.seed,
    )
    reached = math.nan
    with tempfile.TemporaryDirectory() as folder:
        with RunStore(Path(folder) / "runs.sqlite") as store:
            # Compile outside the timing: one short iteration of a tiny swarm.
            warm_up = FitConfig(
                population=8, iterations=1, duration=6.0, dt=args.dt, integrator=args.integrator
            )
            run_fit(warm_up, store, "warm-up")
            start = time.perf_counter()

            def progress(r) -> None:
                nonlocal reached
                error = math.inf if r.best_error is None else r.best_error
                if math.isnan(reached) and error <= args.target_error:
                    reached = time.perf_counter() - start
                print(
                    f"iteration {r.iteration}/{r.iterations}: best fitness "
                    f"{r.best_fitness:.4g} (error {error:.4g}), {r.wall_s:.2f} s",
                    flush=True,
                )

            result = run_fit(config, store, "protocol", progress=progress)
            wall = time.perf_counter() - start
    print(f"best fitness {result.best_fitness:.6g} after {result.iterations_done} iterations")
    print(
        f"protocol_wall_seconds={wall:.1f} population={config.population} "
        f"iterations={config.iterations} dt={config.dt:g} integrator={config.integrator}"
    )
    print(f"time_to_error_seconds={reached:.1f} error={args.target_error:g}")


if __name__ == "__main__":
    main()
