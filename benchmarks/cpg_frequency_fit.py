"""Muscles and the CPG's burst law fitted at several frequencies at once, beside the same
space fitted at 1 Hz alone, both swum across 0.5-2 Hz against the axolotl (D'Aout and
Aerts 1997: speed linear in tailbeat frequency, stride, wavelength and tail-tip amplitude
independent of it). docs/cpg.md, "Fitted across frequencies".

    python benchmarks/cpg_frequency_fit.py [--population 48] [--iterations 150] [--seed 1]
        [--store /tmp/cpg_frequency/runs.sqlite]

Both fits search `examples/spaces/full_cpg_burst.toml` (the Full muscles, the burst law
R = slope d + offset open) at BDF2 2 ms; a stopped run resumes from its store. Prints, per
fit, the error at each frequency (the objective's, the lag keeping its phase), the gait
there and the straight line of speed against frequency.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from salamuscle.fitting.objective import Objective
from salamuscle.fitting.run import FitConfig, run_fit
from salamuscle.fitting.store import RunStore
from salamuscle.studies.cpg import gait, speed_fit

SPACE = str(Path(__file__).resolve().parent.parent / "examples/spaces/full_cpg_burst.toml")
ACROSS = [0.5, 1.0, 1.5, 2.0]
SWUM = (0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)


def fit(store: RunStore, name: str, frequencies: list[float], args) -> FitConfig:
    config = FitConfig(
        space=SPACE,
        population=args.population,
        iterations=args.iterations,
        seed=args.seed,
        dt=0.002,
        integrator="bdf2",
        frequencies=frequencies,
    )
    resume = name in {r.name for r in store.runs()}
    if resume and store.run(name).status == "done":
        return FitConfig.from_dict(store.run(name).config)
    began = time.perf_counter()
    run_fit(None if resume else config, store, name, resume=resume)
    print(f"{name}: {time.perf_counter() - began:.0f} s wall")
    return config


def swum_across(config: FitConfig, best_unit: np.ndarray) -> list[dict]:
    """The best set's gait and error at each of `SWUM`, its lag keeping its phase."""
    space, objective = config.build()
    across = Objective(
        objective.robot,
        space,
        objective.target,
        dt=objective.dt,
        integrator=objective.integrator,
        frequencies=SWUM,
    )
    traj = across.swim_points(np.asarray(best_unit, dtype=float)[None], record_muscles=True)
    evaluation = across.score(traj)
    rows = []
    for k in range(len(SWUM)):
        one = traj.select(k)
        row = gait(one, float(one.oscillator_frequency[0]), config.transient)
        row["objective_error"] = float(evaluation.error_at[0, k])
        rows.append(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--population", type=int, default=48)
    parser.add_argument("--iterations", type=int, default=150)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--store", type=Path, default=Path("/tmp/cpg_frequency/runs.sqlite"))
    args = parser.parse_args()
    args.store.parent.mkdir(parents=True, exist_ok=True)
    with RunStore(args.store) as store:
        fits = {"at 1 Hz": ("burst_1hz", []), "at 0.5-2 Hz": ("burst_across", ACROSS)}
        for label, (name, frequencies) in fits.items():
            config = fit(store, name, frequencies, args)
            record = store.run(name)
            print(f"\n{label} (run {name}): best fitness {record.best_fitness:.5g}")
            tables = config.build()[0].cpg_tables(np.asarray(record.best_unit)[None])
            print(f"  burst law: {tables[0]['mapping']}")
            print("  beat Hz  error  U BL/s  stride  wavelength  tail tip BL")
            rows = swum_across(config, record.best_unit)
            for row in rows:
                print(
                    f"  {row['frequency_hz']:7.2f}  {row['objective_error']:5.3f}  "
                    f"{row['speed_bl_per_s']:6.3f}  {row['stride_bl_per_cycle']:6.3f}  "
                    f"{row['wavelength_bl']:10.3f}  {row['tail_tip_amplitude_bl']:11.3f}"
                )
            line = speed_fit(rows)
            print(
                f"  speed = {line['slope_bl_per_cycle']:.3f} BL/cycle x f + "
                f"{line['intercept_bl_per_s']:.3f} BL/s, r^2 {line['r2']:.2f}; spread: stride "
                f"{line['stride_spread']:.0%}, wavelength {line['wavelength_spread']:.0%}, "
                f"tail tip {line['tail_tip_amplitude_spread']:.0%}"
            )


if __name__ == "__main__":
    main()
