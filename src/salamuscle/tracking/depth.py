"""Horizontal positions of the tracked points, including those only the top view saw.

The top view gives a point's horizontal position (x, y) once its depth z is known, and the
side view gives that depth (`calibration.Calibration.reconstruct` solves both views at
once). A point the side view lost in a frame keeps its top-view pixels; its depth is
estimated from the other points of the same frame and from its own depth in the frames
both views saw it, by a two-way additive fit (Tukey's median polish):

    z[f, p] = level[f] + offset[p]

``level`` follows the body's height frame by frame (it heaves as it swims), ``offset`` a
point that sits steadily above or below the others (a raised head, a pitched body). A
depth error dz moves the point radially from the top view's principal point by
r * dz * d(cm/px)/dz / (cm/px), about 1.5 % of r per cm of dz on the synthetic rig, so the
estimate matters: the fit's residuals on the points both views saw are its measure
(`DepthFill.residual_cm`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_POINTS_FOR_LEVEL = 3  # points seen in both views that a frame needs for its own level
POLISH_ROUNDS = 4  # median-polish sweeps; the fit settles in two or three


@dataclass(frozen=True)
class DepthFill:
    """``plane`` (F, P, 2) cm, the horizontal positions (x, y), NaN where the top view lacks
    the point or its depth could not be estimated; ``estimated`` (F, P) True where the
    depth came from the fit (the side view lacked the point); ``residual_cm`` the median
    absolute residual of the fit on the points both views saw (cm; NaN if none)."""

    plane: np.ndarray
    estimated: np.ndarray
    residual_cm: float


def _median_polish(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(level (F,), offset (P,)) of z (F, P), NaN where unseen: z ~ level[f] + offset[p],
    by alternating medians; offsets have median 0, a frame with fewer than
    `MIN_POINTS_FOR_LEVEL` points gets its level interpolated in time from the others."""
    seen = np.isfinite(z)
    level = np.zeros(z.shape[0])
    offset = np.zeros(z.shape[1])
    enough = seen.sum(axis=1) >= MIN_POINTS_FOR_LEVEL
    if not enough.any():
        return np.full(z.shape[0], np.nan), offset
    frames = np.arange(z.shape[0])
    for _ in range(POLISH_ROUNDS):
        with np.errstate(all="ignore"):
            level = np.nanmedian(np.where(seen, z - offset, np.nan)[enough], axis=1)
        level = np.interp(frames, frames[enough], level)
        residual = np.where(seen, z - level[:, None], np.nan)
        counts = seen.sum(axis=0)
        offset = np.zeros(z.shape[1])
        offset[counts > 0] = np.nanmedian(residual[:, counts > 0], axis=0)
        offset -= np.median(offset[counts > 0])  # the level carries the common height
    return level, offset


def horizontal_positions(calibration, top_px: np.ndarray, side_px: np.ndarray) -> DepthFill:
    """The horizontal positions of raw pixels ``top_px`` and ``side_px`` (F, P, 2), NaN where
    a view lacks a point: both views where both saw it (`Calibration.reconstruct`), the top
    view at the depth `_median_polish` estimates where only it did."""
    world = calibration.reconstruct(top_px, side_px)
    z = world[..., 2]
    level, offset = _median_polish(z)
    top_seen = np.isfinite(top_px).all(axis=-1)
    estimated = top_seen & ~np.isfinite(z) & np.isfinite(level)[:, None]
    plane = world[..., :2].copy()
    if estimated.any():
        depth = (level[:, None] + offset[None, :])[estimated]
        corrected = calibration.top.correct(top_px[estimated])
        plane[estimated] = calibration.top.to_plane_cm(corrected, depth)
    seen = np.isfinite(z)
    if seen.any():
        residual = float(np.median(np.abs(z - level[:, None] - offset[None, :])[seen]))
    else:
        residual = float("nan")
    return DepthFill(plane, estimated, residual)
