"""`salamuscle kinematics`: every trial of a sheet, from tracked pixels to the median
target kinematics (target CSV), a per-trial table, the figures and a short HTML page.

All inputs (sheet, calibration, point map, every accepted trial) are read and analysed
before anything is written; the outputs go through a staging folder, so bad input or an
interruption leaves the output folder as it was.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from salamuscle.errors import InputError
from salamuscle.output_folder import check_replaceable, write_staged
from salamuscle.target import Target, write_target_csv
from salamuscle.tracking import formats, signals
from salamuscle.tracking.calibration import read_calibration
from salamuscle.tracking.trial import TrialKinematics, analyse_trial
from salamuscle.tracking.trials import Summary, TrialEntry, read_trial_sheet, summarise

RESULT_MARKER = "target.csv"


@dataclass(frozen=True)
class KinematicsResult:
    entries: list[TrialEntry]
    trials: list[TrialKinematics]
    summary: Summary
    target: Target
    out: Path
    files: list[Path]


def run_kinematics(
    sheet: Path,
    calibration: Path,
    point_map: Path,
    out: Path,
    *,
    fps: float | None = None,
    smoothing: float | None = None,
    max_gap: int = signals.DEFAULT_MAX_GAP,
    curve: str = "cubic",
    read_options: dict | None = None,
    overwrite: bool = False,
    progress: Callable[[str], None] = lambda text: None,
) -> KinematicsResult:
    """Analyse every accepted trial of ``sheet`` and write the results into ``out``.
    ``fps`` applies to trials whose sheet row gives none; ``read_options`` pass to the
    track importers (origin, image_height, cameras, likelihood_threshold)."""
    out = Path(out)
    check_replaceable(out, RESULT_MARKER, overwrite, "kinematics")
    entries = read_trial_sheet(sheet)
    rig = read_calibration(calibration)
    mapping = formats.read_point_map(point_map)
    analysed = []
    accepted = [e for e in entries if e.rejected is None]
    for k, entry in enumerate(accepted, start=1):
        progress(f"trial {k}/{len(accepted)}: video {entry.video}")
        rate = entry.fps or fps
        if rate is None:
            raise InputError(
                f"trial {entry.video}: the sheet gives no fps; add an fps column or pass --fps."
            )
        tracks = formats.read_tracks(entry.tracks, entry.format, **(read_options or {}))
        tracks = _frames_of(tracks, entry)
        tracks = formats.apply_point_map(tracks, mapping)
        try:
            analysed.append(
                analyse_trial(
                    tracks,
                    rig,
                    rate,
                    name=entry.video,
                    smoothing=smoothing,
                    max_gap=max_gap,
                    curve=curve,
                )
            )
        except InputError as exc:
            raise InputError(f"trial {entry.video}: {exc}") from None
    summary = summarise(analysed)
    target = summary.target(f"salamuscle kinematics of {Path(sheet).name}, {len(analysed)} trials")
    progress("writing")
    moved = write_staged(out, lambda staging: _write(staging, entries, analysed, summary, target))
    return KinematicsResult(entries, analysed, summary, target, out, moved)


def _frames_of(tracks, entry: TrialEntry):
    """The tracked frames between the sheet's start and end frames."""
    keep = (tracks.frames >= entry.start_frame) & (tracks.frames <= entry.end_frame)
    if keep.sum() < 4:
        raise InputError(
            f"trial {entry.video}: {int(keep.sum())} tracked frames lie between frames "
            f"{entry.start_frame} and {entry.end_frame}."
        )
    views = {v: xy[keep] for v, xy in tracks.views.items()}
    return replace(tracks, frames=tracks.frames[keep], views=views)


def _write(folder: Path, entries, trials, summary: Summary, target: Target) -> list[Path]:
    from salamuscle.report import tracking_figures as figs
    from salamuscle.report.tracking_page import write_summary_page

    files = [write_target_csv(target, folder / "target.csv")]
    files.append(_trials_table(entries, trials, folder / "trials.csv"))
    fig_dir = folder / "figures"
    figures = {
        "fit": figs.sine_fit_figure(trials[0], fig_dir / "sine_fit.png"),
        "amplitude": figs.median_figure(
            trials, "amplitude", summary, fig_dir / "median_amplitude.png"
        ),
        "phase_lag": figs.median_figure(
            trials, "phase_lag", summary, fig_dir / "median_phase_lag.png"
        ),
        "kinematics": figs.final_kinematics_figure(target, fig_dir / "final_kinematics.png"),
        "segmentation": figs.segmentation_figure(trials, summary, fig_dir / "segmentation.png"),
    }
    files += list(figures.values())
    files.append(write_summary_page(entries, trials, summary, figures, folder / "summary.html"))
    return files


def _trials_table(entries, trials, path: Path) -> Path:
    """One row per sheet entry: accepted ones with their kinematics, rejected with why."""
    by_video = {t.name: t for t in trials}
    n = trials[0].amplitude_rad.size
    header = (
        [
            "video",
            "kind",
            "animal",
            "status",
            "frequency_hz",
            "speed_cm_per_s",
            "speed_l_per_s",
            "reference_cm",
            "smoothing",
            "interpolated",
        ]
        + [f"amplitude_{j}_rad" for j in range(1, n + 1)]
        + [f"phase_lag_{j}_rad" for j in range(2, n + 1)]
    )
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        for e in entries:
            t = by_video.get(e.video)
            if t is None:
                row = [e.video, e.kind, e.animal, f"rejected: {e.rejected}"]
                writer.writerow(row + [""] * (len(header) - len(row)))
                continue
            writer.writerow(
                [e.video, e.kind, e.animal, "analysed"]
                + [
                    f"{v:.6g}"
                    for v in (
                        t.frequency_hz,
                        t.speed_cm_per_s,
                        t.speed_l_per_s,
                        t.reference_cm,
                        t.smoothing,
                    )
                ]
                + [t.interpolated]
                + [f"{v:.6g}" for v in np.concatenate([t.amplitude_rad, t.phase_lag_rad])]
            )
    return path
