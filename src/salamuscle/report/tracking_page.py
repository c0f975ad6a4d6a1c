"""The short HTML summary of `salamuscle kinematics`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from salamuscle.base.version import __version__
from salamuscle.model.joint import rescaled_w
from salamuscle.report.html import Figure, Section, Table, write_page

CAPTIONS = {
    "fit": "Sine fits on the smoothed joint angles of the first trial (thesis figs 2.7-2.8).",
    "amplitude": "Median amplitude with its standard deviation; grey: each trial (fig 2.9).",
    "phase_lag": "Median phase lag with its standard deviation; grey: each trial (fig 2.10).",
    "kinematics": "The target: one cycle of the median kinematics at 1 Hz (fig 2.11).",
    "segmentation": "Amplitude along the trunk for both segmentations (fig 3.22).",
}


def write_summary_page(
    entries, trials, summary, figures: dict, path: Path, failed: dict[str, str] | None = None
) -> Path:
    """The page: the target, the correlations and the sheet's trials, each analysed,
    rejected by the sheet, or failed (``failed``: video -> why) with its reason, and a
    warning above them all when some trial failed."""
    failed = failed or {}
    by_video = {t.name: t for t in trials}
    rows = []
    for e in entries:
        t = by_video.get(e.video)
        if t is None:
            why = failed.get(e.video)
            status = f"rejected: {e.rejected}" if why is None else f"failed: {why}"
            rows.append([e.video, e.kind, e.animal, status, None, None, None, None])
        else:
            rows.append(
                [
                    e.video,
                    e.kind,
                    e.animal,
                    "analysed",
                    t.frequency_hz,
                    t.speed_l_per_s,
                    t.reference_cm,
                    f"{t.first_frame} to {t.last_frame}" + (" (trimmed)" if t.trimmed else ""),
                ]
            )
    sheet = Table(
        "Trials",
        [
            "video",
            "kind",
            "animal",
            "status",
            "frequency (Hz)",
            "speed (L/s)",
            "L (cm)",
            "frames",
        ],
        rows,
    )
    n = summary.amplitude_median.size
    lag = np.concatenate([[np.nan], summary.lag_median])
    lag_sd = np.concatenate([[np.nan], summary.lag_sd])
    target = Table(
        "Median kinematics at 1 Hz (the target)",
        [
            "joint",
            "amplitude (rad)",
            "sd",
            "sine-fit amplitude (rad)",
            "sd",
            "phase lag (rad)",
            "sd",
        ],
        [
            [
                j + 1,
                float(summary.amplitude_median[j]),
                float(summary.amplitude_sd[j]),
                float(summary.sinefit_amplitude_median[j]),
                float(summary.sinefit_amplitude_sd[j]),
                float(lag[j]),
                float(lag_sd[j]),
            ]
            for j in range(n)
        ],
    )
    correlations = Table(
        "Correlation with frequency (Pearson, as appendix A.5)",
        ["quantity", "R", "p", "trials"],
        [[c.quantity, c.r, c.p, c.n] for c in summary.correlations],
    )
    notes = [
        f"{summary.n_trials} trials analysed; median frequency "
        f"{summary.frequency_median_hz:.3g} Hz; median stride {summary.stride_median_l:.3g} L "
        "per cycle (L: head base to hips); amplitude slope ratio of the animal's segmentation "
        f"to the robot's {summary.segmentation_ratio:.3g} (thesis: 0.32).",
        f"Amplitudes are (max-min)/2 of the angles smoothed by {trials[0].smoothing} "
        "(target.csv); the sine-fit amplitudes are in target_sinefit.csv.",
    ]
    notes += [note for t in trials for note in t.notes]
    if failed:
        notes.insert(
            0,
            f"Warning: {len(failed)} of the sheet's trials could not be analysed and are left "
            f"out of the target ({', '.join(failed)}); the Trials table says why.",
        )
    if 0 < summary.segmentation_ratio < 1:
        notes.append(
            f"With this ratio the robot's force-length width would be w = "
            f"{rescaled_w(angle_ratio=summary.segmentation_ratio):.3f} (thesis eq. 3.4; "
            f"0.630 with the thesis' 0.32): pass it to simulate(w=...) to use it."
        )
    sections = [
        Section("Summary", notes=notes, tables=[target, correlations, sheet]),
        Section("Figures", figures=[Figure(figures[k], CAPTIONS[k]) for k in CAPTIONS]),
    ]
    return write_page(path, "Salamander kinematics", sections, f"salamuscle {__version__}")
