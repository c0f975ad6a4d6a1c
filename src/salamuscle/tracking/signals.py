"""Signals of one trial (thesis 2.2): gaps in the tracks, smoothing, sine fits, lags,
frequency, speed and lateral displacement.

Smoothing uses ``csaps``, the smoothing spline of Matlab's ``csaps`` that the thesis used,
with its automatic smoothing parameter unless one is given. The sine fit and the lags are
`salamuscle.analysis`'s (the same equations measure the robot and the animal).
"""

from __future__ import annotations

import math

import numpy as np
from csaps import csaps
from scipy.interpolate import CubicSpline

from salamuscle import analysis
from salamuscle.errors import InputError

DEFAULT_MAX_GAP = 3  # tracked frames in a row that may be missing and interpolated


def fill_gaps(
    values: np.ndarray, labels: list[str], max_gap: int = DEFAULT_MAX_GAP
) -> tuple[np.ndarray, int]:
    """Fill runs of at most ``max_gap`` missing frames of each point by a cubic spline in
    time through the frames it was tracked in (a body point's path curves within a few
    frames, and a straight line would cut the curve); runs at the start or end are
    extrapolated by the same spline. ``values`` (F, P, D), NaN where point p is missing.
    A longer run is an InputError naming the point. Returns (values, count filled)."""
    values = np.array(values, dtype=float)
    missing = ~np.isfinite(values).all(axis=2)  # (F, P)
    index = np.arange(values.shape[0])
    filled = 0
    for p in range(values.shape[1]):
        gone = missing[:, p]
        if not gone.any():
            continue
        edges = np.diff(np.concatenate([[0], gone.astype(int), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        longest = int(np.max(stops - starts))
        if longest > max_gap or (~gone).sum() < 4:
            first = int(starts[np.argmax(stops - starts)])
            raise InputError(
                f"point {labels[p]!r} is missing for {longest} frames in a row from tracked "
                f"frame {first + 1}; at most {max_gap} can be interpolated."
            )
        spline = CubicSpline(index[~gone], values[~gone, p], axis=0)
        values[gone, p] = spline(index[gone])
        filled += int(gone.sum())
    return values, filled


def smooth(
    time: np.ndarray, signals: np.ndarray, smoothing: float | None = None
) -> tuple[np.ndarray, float]:
    """(smoothed values, p): the smoothing spline of each column of ``signals`` (T, n) at
    ``time`` (s), with csaps' automatic p (Matlab's default rule, for time in seconds)
    when ``smoothing`` is None, else p in [0, 1] (1 interpolates, 0 is a straight line)."""
    if smoothing is not None and not 0.0 <= smoothing <= 1.0:
        raise InputError(f"smoothing must lie in [0, 1], got {smoothing!r}.")
    result = csaps(time, np.asarray(signals, dtype=float).T, time, smooth=smoothing)
    if smoothing is None:
        return np.asarray(result.values).T, float(result.smooth)
    return np.asarray(result).T, float(smoothing)


def whole_cycles(time: np.ndarray, frequency: float) -> np.ndarray:
    """Mask of the instants in the largest whole number of cycles from the first one."""
    period = 1.0 / frequency
    n = math.floor((time[-1] - time[0]) / period + 1e-9)
    if n < 1:
        raise InputError(
            f"the trial lasts {time[-1] - time[0]:.3g} s, less than one cycle "
            f"({period:.3g} s at {frequency:.3g} Hz)."
        )
    return time <= time[0] + n * period + 1e-9


def path_speed(time: np.ndarray, points: np.ndarray):
    """(distance, speed, points in the swimming frame): the body's centroid displacement
    (cm) and speed (cm/s) from first to last instant, with the points (T, n, 2) rotated so
    that it runs along x (`analysis.swimming_frame`)."""
    frame, _ = analysis.swimming_frame(points)
    centroid = frame.mean(axis=1)
    distance = float(centroid[-1, 0] - centroid[0, 0])
    return distance, distance / float(time[-1] - time[0]), frame
