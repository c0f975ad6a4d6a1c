"""`salamuscle kinematics`: every trial of a sheet, from tracked pixels to the median
target kinematics (target CSV), a per-trial table, the figures and a short HTML page.

All inputs (sheet, calibration, point map, every accepted trial) are read and analysed
before anything is written; the outputs go through a staging folder, so bad input or an
interruption leaves the output folder as it was.
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salamuscle.base.errors import InputError
from salamuscle.io.output_folder import check_replaceable, write_staged
from salamuscle.model.target import Target, write_target_csv
from salamuscle.tracking import formats, signals
from salamuscle.tracking.calibration import read_calibration
from salamuscle.tracking.tracks import TrackingWarning, Tracks
from salamuscle.tracking.trial import TrialKinematics, analyse_trial
from salamuscle.tracking.trials import Summary, TrialEntry, read_trial_sheet, summarise

RESULT_MARKER = "target.csv"
MIN_GRID_SHARE = 0.5  # of the sheet's frames a track file must hold, else the sheet is wrong


@dataclass(frozen=True)
class KinematicsResult:
    """What `run_kinematics` did: the sheet's ``entries``, the ``trials`` analysed, their
    ``summary`` and ``target``, the folder ``out`` and the ``files`` written; ``failed``
    maps the video of each accepted trial that could not be analysed to why (left out of
    the results, listed in trials.csv and summary.html)."""

    entries: list[TrialEntry]
    trials: list[TrialKinematics]
    summary: Summary
    target: Target
    out: Path
    files: list[Path]
    failed: dict[str, str] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Whether every accepted trial of the sheet was analysed."""
        return not self.failed


def _warn(text: str) -> None:
    warnings.warn(text, TrackingWarning, stacklevel=3)


@contextmanager
def _routed(warn: Callable[[str], None]) -> Iterator[None]:
    """Send the `TrackingWarning`s raised inside to ``warn``; other warnings go on."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", TrackingWarning)
        yield
    for message in caught:
        if issubclass(message.category, TrackingWarning):
            warn(str(message.message))
        else:
            warnings.warn_explicit(
                message.message, message.category, message.filename, message.lineno
            )


def run_kinematics(
    sheet: Path,
    calibration: Path,
    point_map: Path,
    out: Path,
    *,
    fps: float | None = None,
    smoothing: str | float | None = None,
    max_gap: int = signals.DEFAULT_MAX_GAP,
    curve: str = "cubic",
    read_options: dict | None = None,
    overwrite: bool = False,
    progress: Callable[[str], None] = lambda text: None,
    warn: Callable[[str], None] = _warn,
) -> KinematicsResult:
    """Analyse every accepted trial of ``sheet`` and write the results into ``out``.
    ``fps`` applies to trials whose sheet row gives none; ``smoothing`` as
    `signals.check_smoothing`; ``read_options`` pass to the track importers (origin,
    image_height, cameras, likelihood_threshold, first_frame; each file gets those its
    format's reader takes, `formats.options_for`). Each trial is read at the sheet's frames
    start_frame, start_frame + step_frame, ... up to end_frame. ``progress`` gets a line per
    step, ``warn`` a sentence per thing worked around (a trimmed trial, frames left out, a
    trial that could not be analysed; by default a `TrackingWarning`).

    A trial that cannot be analysed (its tracks unreadable, too few usable frames, ...) is
    left out with its reason (`KinematicsResult.failed`) and the others go on; when none
    can be analysed, or the sheet, the calibration, the point map or an option is wrong,
    an InputError says why and nothing is written."""
    out = Path(out)
    smoothing = signals.check_smoothing(smoothing)
    options = formats.check_read_options(read_options or {})
    if not (isinstance(max_gap, int | np.integer) and max_gap >= 0):
        raise InputError(f"max_gap must be a whole number of frames >= 0, got {max_gap!r}.")
    check_replaceable(out, RESULT_MARKER, overwrite, "kinematics")
    entries = read_trial_sheet(sheet)
    with _routed(warn):
        rig = read_calibration(calibration)
    mapping = formats.read_point_map(point_map)
    analysed, failed, taken = [], {}, set()
    accepted = [e for e in entries if e.rejected is None]
    for k, entry in enumerate(accepted, start=1):
        progress(f"trial {k}/{len(accepted)}: video {entry.video}")
        try:
            with _routed(warn):
                trial, used = _trial(
                    entry, rig, mapping, fps, options, smoothing, max_gap, curve, progress
                )
        except InputError as exc:
            failed[entry.video] = _reason(str(exc), entry.video)
            continue
        taken |= used
        analysed.append(trial)
    if not analysed:
        raise InputError(_none_analysed(failed))
    for video, why in failed.items():
        warn(f"trial {video} could not be analysed and is left out of the results: {why}")
    unused = [name for name in options if name not in taken]
    if unused:
        warn(
            f"the reading option{'s' if len(unused) > 1 else ''} {', '.join(unused)} changed "
            "nothing: no analysed trial has a file of a format that takes "
            f"{'them' if len(unused) > 1 else 'it'}."
        )
    summary = summarise(analysed)
    source = f"salamuscle kinematics of {Path(sheet).name}, {len(analysed)} trials"
    target = summary.target(source)
    fitted = summary.target(f"{source}, sine-fit amplitudes", amplitude="sinefit")
    progress("writing")
    moved = write_staged(
        out, lambda staging: _write(staging, entries, analysed, failed, summary, target, fitted)
    )
    return KinematicsResult(entries, analysed, summary, target, out, moved, failed)


def _reason(text: str, video: str) -> str:
    """A trial's error without the 'trial VIDEO: ' its sentences may start with."""
    return text.removeprefix(f"trial {video}: ")


def _none_analysed(failed: dict[str, str]) -> str:
    """One sentence for a sheet none of whose accepted trials could be analysed."""
    (first, why), *others = failed.items()
    if not others:
        return f"trial {first}: {why}"
    if all(reason == why for _, reason in others):
        return f"none of the {len(failed)} trials could be analysed: {why}"
    names = ", ".join(video for video, _ in others)
    return (
        f"none of the {len(failed)} trials could be analysed; trial {first}: "
        f"{why.rstrip('.')} (trials {names} failed too)."
    )


def _trial(entry, rig, mapping, fps, options, smoothing, max_gap, curve, progress):
    """(the kinematics of one sheet entry, the reading options its files took)."""
    rate = entry.fps or fps
    if rate is None:
        raise InputError(
            f"trial {entry.video}: the sheet gives no fps; add an fps column or pass --fps."
        )
    tracks, spans, used = _read(entry, options)
    tracks, unused = _frames_of(tracks, entry, spans)
    if unused:
        progress(
            f"trial {entry.video}: {unused} tracked frames between start_frame and "
            f"end_frame are off its step_frame {entry.step_frame} and not used"
        )
    tracks = formats.apply_point_map(tracks, mapping)
    trial = analyse_trial(
        tracks, rig, rate, name=entry.video, smoothing=smoothing, max_gap=max_gap, curve=curve
    )
    return trial, used


def _read(entry: TrialEntry, options: dict):
    """(the trial's tracks, both views; the file each view came from with its tracks; the
    reading options its files took)."""
    if entry.tracks is not None:
        format = entry.format or formats.detect_format(entry.tracks)
        if format == "deeplabcut":
            raise InputError(
                f"trial {entry.video}: tracks names the DeepLabCut file {entry.tracks}, which "
                "holds one view; name the top and side files in top_tracks and side_tracks."
            )
        taken = formats.options_for(format, options)
        tracks = formats.read_tracks(entry.tracks, format, **taken)
        return tracks, {view: (entry.tracks, tracks) for view in tracks.views}, set(taken)
    files = {"top": entry.top_tracks, "side": entry.side_tracks}
    per_view, used = {}, set()
    for view, path in files.items():
        format = entry.format or formats.detect_format(path)
        taken = formats.options_for(format, options)
        per_view[view] = formats.read_view(path, view, format, **taken)
        used |= set(taken)
    spans = {v: (files[v], per_view[v]) for v in files}
    return formats.merge_views(per_view["top"], per_view["side"]), spans, used


def _frames_of(tracks: Tracks, entry: TrialEntry, spans) -> tuple[Tracks, int]:
    """(tracks at the sheet's frames start_frame + k step_frame <= end_frame, NaN where a
    file lacks one, how many other tracked frames in between are left out). A file that
    does not reach from start_frame to end_frame is refused, naming its view when the
    views come from two files; so is one holding under half of the sheet's frames."""
    start, step, end = entry.start_frame, entry.step_frame, entry.end_frame
    for view, (path, held) in spans.items():
        if held.frames[0] > start or held.frames[-1] < end:
            whose = "" if entry.tracks is not None else f"the {view} view's file "
            raise InputError(
                f"trial {entry.video}: {whose}{path.name} holds frames {held.frames[0]} to "
                f"{held.frames[-1]}, which do not cover the sheet's start_frame {start} to "
                f"end_frame {end}; check the sheet or the file (video frames count from 1)."
            )
    grid = np.arange(start, end + 1, step)
    present = np.isin(grid, tracks.frames)
    if present.sum() < MIN_GRID_SHARE * grid.size or present.sum() < 4:
        raise InputError(
            f"trial {entry.video}: only {int(present.sum())} of the {grid.size} frames "
            f"{start}, {start + step}, ... {grid[-1]} (start_frame, step_frame, end_frame) are "
            f"in {' and '.join(sorted({path.name for path, _ in spans.values()}))}; check "
            "start_frame and step_frame."
        )
    rows = np.searchsorted(tracks.frames, grid[present])
    inside = (tracks.frames >= start) & (tracks.frames <= end) & ~np.isin(tracks.frames, grid)
    unused = 0
    views = {}
    for view, xy in tracks.views.items():
        xy = np.asarray(xy)
        picked = np.full((grid.size, *xy.shape[1:]), np.nan)
        picked[present] = xy[rows]
        views[view] = picked
        unused = max(unused, int(np.isfinite(xy[inside]).any(axis=(1, 2)).sum()))
    return Tracks(grid, tracks.labels, views, tracks.source), unused


def _write(
    folder: Path, entries, trials, failed, summary: Summary, target: Target, fitted: Target
) -> list[Path]:
    from salamuscle.report import tracking_figures as figs
    from salamuscle.report.tracking_page import write_summary_page

    files = [write_target_csv(target, folder / "target.csv")]
    files.append(write_target_csv(fitted, folder / "target_sinefit.csv"))
    files.append(_trials_table(entries, trials, failed, folder / "trials.csv"))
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
    files.append(
        write_summary_page(entries, trials, summary, figures, folder / "summary.html", failed)
    )
    return files


def _trials_table(entries, trials, failed, path: Path) -> Path:
    """One row per sheet entry: analysed ones with their kinematics, rejected (by the sheet)
    and failed (by the analysis) ones with why."""
    by_video = {t.name: t for t in trials}
    n = trials[0].amplitude_rad.size
    joints = range(1, n + 1)
    header = (
        [
            "video",
            "kind",
            "animal",
            "status",
            "first_frame",
            "last_frame",
            "trimmed",
            "frequency_hz",
            "speed_cm_per_s",
            "speed_l_per_s",
            "reference_cm",
            "smoothing",
            "interpolated",
            "depth_estimated",
            "spine_points_dropped",
            "left_out_frames",
        ]
        + [f"amplitude_{j}_rad" for j in joints]
        + [f"phase_lag_{j}_rad" for j in range(2, n + 1)]
        + [f"sinefit_amplitude_{j}_rad" for j in joints]
        + [f"smoothing_{j}" for j in joints]
    )
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        for e in entries:
            t = by_video.get(e.video)
            if t is None:
                status = f"failed: {failed[e.video]}" if e.video in failed else None
                row = [e.video, e.kind, e.animal, status or f"rejected: {e.rejected}"]
                writer.writerow(row + [""] * (len(header) - len(row)))
                continue
            writer.writerow(
                [e.video, e.kind, e.animal, "analysed", t.first_frame, t.last_frame]
                + [t.trimmed or "no"]
                + [
                    f"{v:.6g}"
                    for v in (t.frequency_hz, t.speed_cm_per_s, t.speed_l_per_s, t.reference_cm)
                ]
                + [t.smoothing, t.interpolated, t.depth_estimated]
                + [t.spine_points_dropped, t.left_out]
                + [
                    f"{v:.6g}"
                    for v in np.concatenate([t.amplitude_rad, t.phase_lag_rad, t.fit.amplitude])
                ]
                # p is 1 - 1e-7 or so for time in s: 12 digits keep it apart from 1.
                + [f"{v:.12g}" for v in t.smoothing_parameter]
            )
    return path
