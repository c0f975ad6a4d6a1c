"""Fit a small swarm of muscle parameters to the salamander's kinematics, then swim the
best set and check that the swim scores the error the fit found.

    python examples/fit_and_swim.py [OUT]        (default OUT: example-output/fit_and_swim)

Writes the run store OUT/runs.sqlite, the best set OUT/best.toml and the swim's results
(report, metrics, figures) in OUT/swim/. Running it again continues or reuses the run.
"""

import sys
from pathlib import Path

import salamuscle

out = Path(sys.argv[1] if len(sys.argv) > 1 else "example-output/fit_and_swim")
out.mkdir(parents=True, exist_ok=True)

# A tiny CMA-ES search (the thesis' protocol is 200 x 200 PSO, `salamuscle fit`), at the
# default step so that the swim below is the same simulation.
config = salamuscle.FitConfig(
    optimizer="cmaes",
    population=16,
    iterations=4,
    duration=6.0,
    transient=3.0,
    dt=0.002,
    integrator="bdf2",
    seed=1,
)
with salamuscle.RunStore(out / "runs.sqlite") as store:
    known = "example" in store.names()
    if known and store.run("example").status == "done":
        print("the run is done already; reusing it")
    else:
        salamuscle.run_fit(
            config if not known else None,
            store,
            "example",
            resume=known,
            progress=lambda r: print(f"iteration {r.iteration}/{r.iterations}: {r.best_error}"),
        )
    record = store.run("example")
    salamuscle.export_parameters(store, "example", out / "best.toml")

robot = salamuscle.preset("salamander")
params, source = salamuscle.load_parameters(out / "best.toml", robot)
setup = salamuscle.prepare_swim(
    robot, params, duration=6.0, transient=3.0, animation=False, params_source=source
)
swum = salamuscle.run_swim(setup, out / "swim", overwrite=True)
fitted_error = 1.0 / record.best_fitness
print(f"error in the fit {fitted_error:.5f}, in the swim {swum.result.error:.5f}")
for note in swum.result.limit_warnings():
    print("warning:", note)
if abs(swum.result.error - fitted_error) > 1e-9 * fitted_error:
    sys.exit("the swim does not reproduce the fit")
print(f"wrote {out / 'swim' / 'report.html'}")
