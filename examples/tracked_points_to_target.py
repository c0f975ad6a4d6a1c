"""From tracked X-ray points to the target kinematics, on a synthetic data set whose answers
are known: three trials (3, 4 and 5 Hz) of a chain swimming with the thesis' joint angles,
seen through a two-view X-ray rig with lens distortion and 0.2 px of tracking noise.

    python examples/tracked_points_to_target.py [OUT]
    (default OUT: example-output/tracked_points_to_target)

Writes OUT/data (the tracks, point map, calibration and trial sheet a lab would bring),
OUT/kinematics (target.csv, target_sinefit.csv, trials.csv, figures, summary.html) with
the default smoothing, OUT/kinematics_csaps with the thesis' csaps smoothing, and prints
the recovered amplitudes and phase lags against the truth.
"""

import sys
from pathlib import Path

import numpy as np

from salamuscle.tracking import run_kinematics, synthetic

out = Path(sys.argv[1] if len(sys.argv) > 1 else "example-output/tracked_points_to_target")
if out.exists() and any(out.iterdir()) and not (out / "data" / "trials.csv").exists():
    # The results below replace earlier ones of this script, never a folder of other files.
    sys.exit(f"{out} holds files this example did not write; give another folder.")

truth = synthetic.SyntheticSwim()
data = synthetic.write_trials(out / "data", noise_px=0.2, missing=0.03, seed=0)
runs = {
    smoothing: run_kinematics(
        data["sheet"],
        data["calibration"],
        data["point_map"],
        out / ("kinematics" if smoothing == "harmonics" else f"kinematics_{smoothing}"),
        smoothing=smoothing,
        overwrite=True,
    )
    for smoothing in ("harmonics", "csaps")
}
default, thesis = runs["harmonics"].summary, runs["csaps"].summary

print("Joint amplitudes (rad), median over 3 trials; in brackets the error against the truth")
print(f"{'joint':>5} {'truth':>7} {'(max-min)/2':>16} {'sine fit':>16} {'csaps (max-min)/2':>19}")
for j, true in enumerate(truth.amplitude_rad):
    cells = [
        f"{a:.3f} ({100 * (a / true - 1):+5.1f} %)"
        for a in (
            default.amplitude_median[j],
            default.sinefit_amplitude_median[j],
            thesis.amplitude_median[j],
        )
    ]
    print(f"{j + 1:>5} {true:7.3f} {cells[0]:>16} {cells[1]:>16} {cells[2]:>19}")
lag_error = np.abs(default.lag_median - truth.phase_lag_rad).max()
speeds = [t.speed_cm_per_s for t in runs["harmonics"].trials]
print(f"largest phase-lag error: {lag_error:.3f} rad; speeds {np.round(speeds, 1)} cm/s")
print(f"targets for `salamuscle fit --target`: {out / 'kinematics' / 'target.csv'}")
