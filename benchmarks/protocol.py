"""One thesis fitting run end to end: PSO, 200 particles x 200 iterations, 10 s of
swimming each, salamander robot with its tail, Full space, 1 Hz, at the fit's default
search step (docs/fitting.md), into a throw-away store.

    python benchmarks/protocol.py [--iterations N] [--population P] [--optimizer pso|cmaes]

The engine is compiled (or loaded from numba's cache) before the clock starts. The last
line is exactly ``protocol_wall_seconds=T population=P iterations=N``. Goal: the full run
in 300 s or less on the 2-core development machine.
"""

import argparse
import tempfile
import time
from pathlib import Path

from salamuscle.fitting.run import FitConfig, run_fit
from salamuscle.fitting.store import RunStore


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--population", type=int, default=200)
    parser.add_argument("--optimizer", default="pso", choices=("pso", "cmaes"))
    args = parser.parse_args()
    config = FitConfig(
        population=args.population, iterations=args.iterations, optimizer=args.optimizer
    )
    with tempfile.TemporaryDirectory() as folder:
        with RunStore(Path(folder) / "runs.sqlite") as store:
            # Compile outside the timing: one short iteration of a tiny swarm.
            run_fit(FitConfig(population=8, iterations=1, duration=6.0), store, "warm-up")
            start = time.perf_counter()
            result = run_fit(
                config,
                store,
                "protocol",
                progress=lambda r: print(
                    f"iteration {r.iteration}/{r.iterations}: best fitness "
                    f"{r.best_fitness:.4g}, {r.wall_s:.2f} s",
                    flush=True,
                ),
            )
            wall = time.perf_counter() - start
    print(f"best fitness {result.best_fitness:.6g} after {result.iterations_done} iterations")
    print(
        f"protocol_wall_seconds={wall:.1f} population={args.population} "
        f"iterations={args.iterations}"
    )


if __name__ == "__main__":
    main()
