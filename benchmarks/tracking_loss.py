"""How well `salamuscle kinematics` recovers known kinematics when tracked points are lost at
random (issue 26): the error of the target (the medians over a data set's trials) against
the fraction of points lost and the tracking noise, on the default settings.

    python benchmarks/tracking_loss.py [--seeds 5] [--lost 0,0.1,0.2,0.3,0.4] [--noise 0.05,0.5]

Each data set is `tracking.synthetic.write_trials`: three trials (3, 4 and 5 Hz, 2.5 cycles
tracked every 3rd frame at 250 frames/s, about 17-28 frames per cycle) of a chain swimming
with thesis table 2.1's joint angles, seen through the synthetic two-view rig. Each point
of each view is lost independently with the given probability in every frame, the first
and last frames included (``lose_edges``), as a tracker drops its low-likelihood points.
The truth is the generator's own `SyntheticSwim` (amplitudes, lags), not an output of the
pipeline. Per data set: the largest error over the joints of the median amplitude
(relative) and of the median lag (rad); the table gives their median and worst over the
seeds, the share of frames left out and the trials that could not be analysed.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from salamuscle.base.errors import InputError
from salamuscle.tracking import run_kinematics, synthetic


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def one_data_set(folder: Path, noise: float, lost: float, seed: int) -> dict:
    """The errors of one synthetic data set's target against the truth."""
    truth = synthetic.SyntheticSwim()
    data = synthetic.write_trials(
        folder / "data", noise_px=noise, missing=lost, seed=seed, lose_edges=True
    )
    try:
        result = run_kinematics(
            data["sheet"],
            data["calibration"],
            data["point_map"],
            folder / "out",
            warn=lambda text: None,
        )
    except InputError:
        return {"amplitude": np.nan, "lag": np.nan, "left_out": np.nan, "failed": 3}
    s = result.summary
    frames = sum(t.frames.size for t in result.trials)
    return {
        "amplitude": float(np.max(np.abs(s.amplitude_median / truth.amplitude_rad - 1))),
        "lag": float(np.max(np.abs(s.lag_median - truth.phase_lag_rad))),
        "left_out": sum(t.left_out for t in result.trials) / frames,
        "failed": len(result.failed),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="data sets per cell")
    parser.add_argument("--lost", type=_floats, default=[0.0, 0.1, 0.2, 0.3, 0.4])
    parser.add_argument("--noise", type=_floats, default=[0.05, 0.5], help="px")
    args = parser.parse_args()
    start = time.perf_counter()
    print(
        "| noise (px) | points lost | amplitude error, median (worst) | phase-lag error (rad), "
        "median (worst) | frames left out | trials failed |"
    )
    print("|---|---|---|---|---|---|")
    for noise in args.noise:
        for lost in args.lost:
            rows = []
            for seed in range(args.seeds):
                with tempfile.TemporaryDirectory() as folder:
                    rows.append(one_data_set(Path(folder), noise, lost, seed))
            amp = np.array([r["amplitude"] for r in rows])
            lag = np.array([r["lag"] for r in rows])
            left = np.nanmean([r["left_out"] for r in rows])
            failed = sum(r["failed"] for r in rows)
            print(
                f"| {noise:g} | {100 * lost:.0f} % | {100 * np.nanmedian(amp):.1f} % "
                f"({100 * np.nanmax(amp):.1f} %) | {np.nanmedian(lag):.3f} ({np.nanmax(lag):.3f}) "
                f"| {100 * left:.1f} % | {failed} of {3 * args.seeds} |",
                flush=True,
            )
    print(
        f"\n{args.seeds} data sets of 3 trials per row, seeds 0 to {args.seeds - 1}; "
        f"{time.perf_counter() - start:.0f} s"
    )


if __name__ == "__main__":
    main()
