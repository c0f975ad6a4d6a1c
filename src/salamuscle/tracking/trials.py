"""Across trials (thesis 2.2, appendix A.1 and A.5): the trial sheet, the correlation of
frequency with speed, amplitude and phase lag, and the median kinematics at 1 Hz.

Rescaling to 1 Hz keeps amplitudes and phase lags (rad, or fractions of a cycle): the
thesis found them uncorrelated with frequency, and the animals speed up by beating faster.
Speeds become stride lengths (L per cycle).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.stats import pearsonr

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.target import Target
from salamuscle.tracking.trial import TrialKinematics

SHEET_COLUMNS = (
    "video",
    "kind",
    "animal",
    "start_frame",
    "step_frame",
    "end_frame",
    "cycles",
    "top",
    "side",
    "comments",
    "tracks",
)
OPTIONAL_COLUMNS = ("fps", "format", "top_tracks", "side_tracks")


@dataclass(frozen=True)
class TrialEntry:
    """One row of the trial sheet. ``rejected`` holds the reason a trial is left out
    (None when it is analysed); frames are video frame numbers, None where blank.
    ``tracks`` is one file holding both views; ``top_tracks`` and ``side_tracks`` are one
    file per view instead (DeepLabCut, say), None where the row does not give them."""

    video: str
    kind: str
    animal: str
    start_frame: int | None
    step_frame: int | None
    end_frame: int | None
    cycles: str
    top: str
    side: str
    comments: str
    tracks: Path | None
    fps: float | None
    format: str | None
    rejected: str | None
    top_tracks: Path | None = None
    side_tracks: Path | None = None


def _int_cell(path, line, name, cell):
    if not cell:
        return None
    try:
        value = int(cell)
    except ValueError:
        raise InputError(f"{path}, line {line}: {name} is {cell!r}, not a whole number.") from None
    if value < 0:
        raise InputError(f"{path}, line {line}: {name} must be >= 0, got {value}.")
    return value


def read_trial_sheet(path: str | Path) -> list[TrialEntry]:
    """The trial sheet (CSV, columns as appendix A.1 plus ``tracks``, the tracks file
    relative to the sheet, and optionally ``fps``, ``format``, and ``top_tracks`` and
    ``side_tracks``, one file per view in place of ``tracks``). A trial is rejected, and
    kept with its reason, when its frames are blank, a view is not marked OK, or it has no
    tracks file; a row naming both ``tracks`` and a per-view file, or only one per-view
    file, is refused."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the trial sheet {path}: {exc.strerror}.") from None
    rows = list(csv.reader(line for line in text.splitlines() if line.strip()))
    if not rows:
        raise InputError(f"the trial sheet {path} is empty.")
    header = [h.strip() for h in rows[0]]
    validation.header_columns(f"the trial sheet {path}", header, SHEET_COLUMNS, OPTIONAL_COLUMNS)
    entries, seen = [], set()
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(
                f"{path}, line {line}: {len(row)} cells where the header has {len(header)}."
            )
        cell = dict(zip(header, (c.strip() for c in row), strict=True))
        video = cell["video"]
        if not video:
            raise InputError(f"{path}, line {line}: the video is blank.")
        if video in seen:
            raise InputError(f"{path}, line {line}: video {video} appears twice.")
        seen.add(video)
        start, step, end = (
            _int_cell(path, line, k, cell[k]) for k in ("start_frame", "step_frame", "end_frame")
        )
        fps = None
        if cell.get("fps"):
            try:
                fps = float(cell["fps"])
            except ValueError:
                raise InputError(f"{path}, line {line}: fps is {cell['fps']!r}.") from None
            if not fps > 0:
                raise InputError(f"{path}, line {line}: fps must be > 0, got {fps:g}.")
        reason = None
        if start is None or end is None or step is None:
            reason = "not tracked (blank frames)"
        elif end <= start or step < 1:
            raise InputError(
                f"{path}, line {line}: frames must run from start to a later end by a step "
                f">= 1, got {start}, {step}, {end}."
            )
        elif cell["top"].upper() != "OK" or cell["side"].upper() != "OK":
            view = "top" if cell["top"].upper() != "OK" else "side"
            reason = f"{view} view marked {cell[view]!r}, not OK"
        per_view = {v: cell.get(f"{v}_tracks", "") for v in ("top", "side")}
        if cell["tracks"] and any(per_view.values()):
            raise InputError(
                f"{path}, line {line}: give either tracks (one file with both views) or "
                "top_tracks and side_tracks (one file per view), not both."
            )
        if any(per_view.values()) and not all(per_view.values()):
            given = "top" if per_view["top"] else "side"
            other = "side" if given == "top" else "top"
            raise InputError(
                f"{path}, line {line}: {given}_tracks names a file but {other}_tracks is "
                "blank; one file per view needs both."
            )
        if reason is None and not cell["tracks"] and not all(per_view.values()):
            reason = "no tracks file"
        entries.append(
            TrialEntry(
                video,
                cell["kind"],
                cell["animal"],
                start,
                step,
                end,
                cell["cycles"],
                cell["top"],
                cell["side"],
                cell["comments"],
                path.parent / cell["tracks"] if cell["tracks"] else None,
                fps,
                cell.get("format") or None,
                reason,
                *(path.parent / per_view[v] if per_view[v] else None for v in ("top", "side")),
            )
        )
    if not entries:
        raise InputError(f"the trial sheet {path} lists no trials.")
    return entries


@dataclass(frozen=True)
class Correlation:
    """Pearson R and two-sided p of frequency against one quantity over the trials."""

    quantity: str
    r: float
    p: float
    n: int


@dataclass(frozen=True)
class Summary:
    """Medians and standard deviations over the trials, per joint (amplitudes (8,), the
    (max-min)/2 ones and the sine-fit ones, lags (7,)), at 1 Hz; the correlations with
    frequency (appendix A.5); the stride (L per cycle); the amplitude ratio of the animal's
    segmentation to the robot's (the slopes of amplitude against body position, thesis fig
    3.22)."""

    amplitude_median: np.ndarray
    amplitude_sd: np.ndarray
    lag_median: np.ndarray
    lag_sd: np.ndarray
    stride_median_l: float
    frequency_median_hz: float
    correlations: list[Correlation]
    segmentation_ratio: float
    n_trials: int
    sinefit_amplitude_median: np.ndarray
    sinefit_amplitude_sd: np.ndarray

    def target(self, source: str, amplitude: str = "max") -> Target:
        """The 1 Hz target the fitting reads (median, with the spreads); ``amplitude`` picks
        the (max-min)/2 amplitudes (``"max"``, the thesis' choice) or the sine-fit ones
        (``"sinefit"``), as `salamuscle.model.target.thesis_target` does."""
        rows = {
            "max": (self.amplitude_median, self.amplitude_sd),
            "sinefit": (self.sinefit_amplitude_median, self.sinefit_amplitude_sd),
        }
        if amplitude not in rows:
            raise InputError(f"amplitude must be 'max' or 'sinefit', got {amplitude!r}.")
        median, sd = rows[amplitude]
        return Target(
            median,
            np.concatenate([[np.nan], self.lag_median]),
            sd,
            np.concatenate([[np.nan], self.lag_sd]),
            1.0,
            source,
        )


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(x, y, 1)[0])


def summarise(trials: list[TrialKinematics]) -> Summary:
    """Statistics over the analysed trials (at least one)."""
    if not trials:
        raise InputError("no trial could be analysed; there is nothing to summarise.")
    amp = np.array([t.amplitude_rad for t in trials])
    fitted = np.array([t.fit.amplitude for t in trials])
    lag = np.array([t.phase_lag_rad for t in trials])
    freq = np.array([t.frequency_hz for t in trials])
    speed = np.array([t.speed_l_per_s for t in trials])
    correlations = []
    for quantity, values in (
        ("speed (L/s)", speed),
        ("median amplitude (rad)", np.median(amp, axis=1)),
        ("median phase lag (rad)", np.median(lag, axis=1)),
    ):
        if len(trials) >= 3 and np.ptp(freq) > 0 and np.ptp(values) > 0:
            result = pearsonr(freq, values)
            correlations.append(
                Correlation(quantity, float(result.statistic), float(result.pvalue), len(trials))
            )
        else:
            correlations.append(Correlation(quantity, np.nan, np.nan, len(trials)))
    # Both segmentations' amplitudes over the trunk (0 to 1 L), fitted by straight lines.
    robot_x = trials[0].robot_positions_l
    trunk = robot_x <= 1.0 + 1e-9
    robot_amp = np.median(amp, axis=0)
    animal_amp = np.median([t.animal_amplitude_rad for t in trials], axis=0)
    ratio = _slope(trials[0].animal_positions_l, animal_amp) / _slope(
        robot_x[trunk], robot_amp[trunk]
    )
    ddof = 1 if len(trials) > 1 else 0
    return Summary(
        amplitude_median=np.median(amp, axis=0),
        amplitude_sd=np.std(amp, axis=0, ddof=ddof),
        lag_median=np.median(lag, axis=0),
        lag_sd=np.std(lag, axis=0, ddof=ddof),
        stride_median_l=float(np.median(speed / freq)),
        frequency_median_hz=float(np.median(freq)),
        correlations=correlations,
        segmentation_ratio=float(ratio),
        n_trials=len(trials),
        sinefit_amplitude_median=np.median(fitted, axis=0),
        sinefit_amplitude_sd=np.std(fitted, axis=0, ddof=ddof),
    )
