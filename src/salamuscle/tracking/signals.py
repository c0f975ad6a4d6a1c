"""Signals of one trial (thesis 2.2): gaps in the tracks, trimming, smoothing, sine fits,
lags, frequency, speed and lateral displacement.

Smoothing (`SMOOTHING_METHODS`, docs/tracking.md has the measurements behind the default):

- ``"harmonics"`` (the default): per joint, a Fourier series at the trial's frequency over
  its whole cycles, the number of harmonics chosen by generalised cross-validation (GCV);
- ``"gcv"``: a cubic smoothing spline whose smoothing parameter is chosen by GCV, one for
  all joints of a trial;
- ``"csaps"``: the smoothing spline of Matlab's ``csaps`` that the thesis used, with its
  automatic smoothing parameter;
- a number p in [0, 1]: the same spline with that csaps p (time in s).

The sine fit and the lags are `salamuscle.analysis`'s (the same equations measure the robot
and the animal).
"""

from __future__ import annotations

import math
from numbers import Real

import numpy as np
from csaps import csaps
from scipy.interpolate import CubicSpline, make_smoothing_spline
from scipy.optimize import minimize_scalar

from salamuscle import analysis
from salamuscle.base.errors import InputError

DEFAULT_MAX_GAP = 3  # tracked frames in a row that may be missing and interpolated
SMOOTHING_METHODS = ("harmonics", "gcv", "csaps")
DEFAULT_SMOOTHING = "harmonics"
MAX_HARMONICS = 5  # the most harmonics a joint's periodic fit may use
GCV_GRID = 41  # log-spaced smoothing parameters tried before the GCV minimum is refined


def _runs(gone: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices of the runs of True in ``gone``."""
    edges = np.diff(np.concatenate([[0], gone.astype(int), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def edge_trim(tracked: np.ndarray) -> tuple[int, int]:
    """(start, stop) for ``tracked`` (F, P), True where point p is tracked in frame f: rows
    start:stop run from the first to the last row that has every point, so that gaps
    inside can be interpolated and none needs extrapolating; (0, 0) when no row has
    every point."""
    complete = np.flatnonzero(np.asarray(tracked, dtype=bool).all(axis=1))
    if complete.size == 0:
        return 0, 0
    return int(complete[0]), int(complete[-1]) + 1


def fill_short_gaps(
    values: np.ndarray,
    max_gap: int = DEFAULT_MAX_GAP,
    frames: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Fill each point's runs of at most ``max_gap`` missing frames by a cubic spline in
    time through the frames it was tracked in (a body point's path curves within a few
    frames, and a straight line would cut the curve). ``values`` (F, P, D), NaN where point
    p is missing; ``frames`` (F,) the video frame numbers (default 1 to F), the spline's
    abscissa. Longer runs, and runs at the first or last frame (which would need
    extrapolating), stay NaN. Returns (values, filled (F, P) True where a position was
    filled)."""
    values = np.array(values, dtype=float)
    count = values.shape[0]
    frames = np.arange(1, count + 1) if frames is None else np.asarray(frames)
    missing = ~np.isfinite(values).all(axis=2)  # (F, P)
    filled = np.zeros(missing.shape, dtype=bool)
    for p in range(values.shape[1]):
        gone = missing[:, p]
        if not gone.any() or gone.all():
            continue
        starts, stops = _runs(gone)
        short = [
            (a, b)
            for a, b in zip(starts, stops, strict=True)
            if b - a <= max_gap and a > 0 and b < count
        ]
        if not short or (~gone).sum() < 2:
            continue
        spline = CubicSpline(frames[~gone], values[~gone, p], axis=0)
        for a, b in short:
            values[a:b, p] = spline(frames[a:b])
            filled[a:b, p] = True
    return values, filled


def missing_runs(gone: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of True in the boolean vector ``gone``."""
    starts, stops = _runs(np.asarray(gone, dtype=bool))
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def check_smoothing(smoothing) -> str | float:
    """The smoothing asked for: one of `SMOOTHING_METHODS`, or a csaps p in [0, 1] (a number
    or its text); None is `DEFAULT_SMOOTHING`."""
    if smoothing is None:
        return DEFAULT_SMOOTHING
    if isinstance(smoothing, str):
        if smoothing in SMOOTHING_METHODS:
            return smoothing
        try:
            value = float(smoothing)
        except ValueError:
            value = math.nan
    elif isinstance(smoothing, bool) or not isinstance(smoothing, Real):
        value = math.nan
    else:
        value = float(smoothing)
    if not 0.0 <= value <= 1.0:
        raise InputError(
            f"smoothing must be harmonics, gcv, csaps or a csaps p in [0, 1], got {smoothing!r}."
        )
    return value


def _spline(
    time: np.ndarray, values: np.ndarray, lam: float, at: np.ndarray | None = None
) -> np.ndarray:
    """The cubic smoothing spline of ``values`` (T, ...) at ``time`` with parameter ``lam``,
    evaluated at ``at`` (default ``time``)."""
    return make_smoothing_spline(time, values, lam=lam)(time if at is None else at)


def gcv_lambda(time: np.ndarray, signals: np.ndarray) -> float:
    """The smoothing parameter lambda (s^3 per unit of the signal's square, time in s) of
    the cubic smoothing spline sum (y - f)^2 + lambda int f''^2 that minimises the summed
    generalised cross-validation score of the columns of ``signals`` (T, n),
    GCV = T |y - A y|^2 / (T - tr A)^2, A the spline's hat matrix.

    The minimum is searched on a log grid scaled by the mean step h (lambda / h^3 from 1e-3,
    about interpolation, to T^4, about a straight line) and refined between its neighbours:
    scipy's own choice (``make_smoothing_spline(lam=None)``) searches lambda on a linear
    interval (0, T) whatever the time unit, and on our trials it sometimes lands on an
    almost straight line."""
    time = np.asarray(time, dtype=float)
    y = np.asarray(signals, dtype=float).reshape(time.size, -1)
    n = time.size
    identity = np.eye(n)

    def score(log_lam: float) -> float:
        both = _spline(time, np.hstack([y, identity]), 10.0**log_lam)
        fitted, hat = both[:, : y.shape[1]], both[:, y.shape[1] :]
        return float(n * np.sum((y - fitted) ** 2) / (n - np.trace(hat)) ** 2)

    h = float(np.mean(np.diff(time)))
    grid = 3 * math.log10(h) + np.linspace(-3.0, 4 * math.log10(n), GCV_GRID)
    scores = [score(g) for g in grid]
    k = int(np.argmin(scores))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best = minimize_scalar(score, bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
    return float(10.0 ** (best.x if best.fun <= scores[k] else grid[k]))


def smooth(
    time: np.ndarray,
    signals: np.ndarray,
    smoothing: str | float | None = "csaps",
    at: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(smoothed values (T', n), csaps p per column (n,)): the cubic smoothing spline of each
    column of ``signals`` (T, n) at ``time`` (s), evaluated at ``at`` (T',) s (default
    ``time``; frames left out of a trial are fitted through, not extrapolated).
    ``smoothing`` is ``"csaps"`` (or None: csaps' automatic p, Matlab's default rule),
    ``"gcv"`` (one p for all columns, by `gcv_lambda`) or a p in [0, 1] (1 interpolates, 0
    is a straight line); p and lambda are the same choice, p = 1 / (1 + lambda)."""
    smoothing = "csaps" if smoothing is None else check_smoothing(smoothing)
    if smoothing == "harmonics":
        raise InputError("harmonics smoothing needs the trial's frequency; use harmonic_smooth.")
    y = np.asarray(signals, dtype=float)
    if smoothing == "gcv":
        if time.size < 5:
            raise InputError(f"GCV smoothing needs at least 5 frames, got {time.size}.")
        lam = gcv_lambda(time, y)
        return _spline(time, y, lam, at), np.full(y.shape[1], 1.0 / (1.0 + lam))
    p = None if smoothing == "csaps" else smoothing
    result = csaps(time, y.T, time if at is None else at, smooth=p)
    if p is None:
        return np.asarray(result.values).T, np.full(y.shape[1], float(result.smooth))
    return np.asarray(result).T, np.full(y.shape[1], float(p))


def harmonic_smooth(
    time: np.ndarray,
    signals: np.ndarray,
    frequency: float,
    max_harmonics: int = MAX_HARMONICS,
    at: np.ndarray | None = None,
    step: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(fitted values (T', n), harmonics per column (n,)): each column of ``signals`` (T, n)
    at ``time`` (s) fitted by least squares with c + sum_k a_k cos(2 pi k f t) + b_k sin(2 pi
    k f t), k = 1..K, f = ``frequency`` (Hz), K per column minimising the GCV score
    T |y - fit|^2 / (T - (2K + 1))^2, evaluated at ``at`` (T',) s (default ``time``). K
    stays below the Nyquist frequency of the frame step ``step`` (s; default the mean step
    of ``time``) and leaves at least as many frames as parameters. Meant for the whole
    cycles of a trial: the fit is periodic, one averaged cycle repeated, so frames left out
    of a trial are fitted through by the cycles that have them."""
    t = np.asarray(time, dtype=float)
    y = np.asarray(signals, dtype=float)
    n = t.size
    nyquist = 0.5 / (float(np.mean(np.diff(t))) if step is None else float(step))
    top = min(max_harmonics, (n - 1) // 4, math.floor(nyquist / frequency - 1e-9))
    if top < 1:
        raise InputError(
            f"a periodic fit at {frequency:.3g} Hz needs at least 5 frames and more than 2 "
            f"frames per cycle, got {n} frames at {2 * nyquist:.3g} frames/s."
        )
    out = t if at is None else np.asarray(at, dtype=float)

    def basis(times: np.ndarray, k: int) -> np.ndarray:
        phase = 2 * np.pi * frequency * (times - t[0])
        return np.column_stack(
            [np.ones(times.size)]
            + [g(m * phase) for m in range(1, k + 1) for g in (np.cos, np.sin)]
        )

    fitted = np.empty((out.size, y.shape[1]))
    harmonics = np.zeros(y.shape[1], dtype=int)
    best = np.full(y.shape[1], np.inf)
    for k in range(1, top + 1):
        rows = basis(t, k)
        coef, *_ = np.linalg.lstsq(rows, y, rcond=None)
        score = n * np.sum((y - rows @ coef) ** 2, axis=0) / (n - rows.shape[1]) ** 2
        better = score < best
        best[better], harmonics[better] = score[better], k
        fitted[:, better] = (basis(out, k) @ coef)[:, better]
    return fitted, harmonics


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
