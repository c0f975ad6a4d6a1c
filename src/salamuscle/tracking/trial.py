"""One tracked trial from pixels to joint kinematics (thesis 2.1-2.2).

tracks (pixels, both views) -> checks (the views not swapped, every point inside its
view's distortion table) -> calibration (3D cm) -> trimmed to the frames where every point
is tracked -> gaps filled -> horizontal plane -> robot segmentation (8 joints) and animal
segmentation (16 trunk vertebrae) -> joint angles -> smoothing (`signals`) over the whole
cycles -> amplitudes, sine fits, lags, frequency -> speed, lateral displacement.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import numpy as np

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.tracking import segmentation, signals
from salamuscle.tracking.tracks import TrackingWarning, Tracks

SPINE_ROLE = re.compile(r"spine_(\d+)$")
MIN_FRAMES = 5  # fewer frames with every point tracked cannot be smoothed or cut in cycles
# A top view sees the body's lateral wave, a side view mostly a straight body: the side
# view's bend at least SWAPPED_RATIO times the top view's, and above tracking noise
# (SWAPPED_MIN_BEND of the body's length), means the two views were exchanged.
SWAPPED_RATIO = 2.0
SWAPPED_MIN_BEND = 0.01


@dataclass(frozen=True)
class TrialKinematics:
    """Kinematics of one trial. Time series over the whole cycles: ``frames`` (T,) their
    video frame numbers, ``time`` (T,) s, ``angles`` (T, 8) rad as segmented, ``smoothed``
    (T, 8) rad. Per joint: ``amplitude_rad`` ((max-min)/2 of the smoothed angles, the
    thesis' choice), ``fit`` (`analysis.SineFit` of the smoothed angles; ``fit.amplitude``
    is the sine-fit amplitude); ``phase_lag_rad`` (7,), joint 2 on; ``frequency_hz``
    (median over joints); ``reference_cm`` (median head-base-to-hips length L);
    ``distance_cm``, ``speed_cm_per_s``, ``speed_l_per_s`` (in L per second);
    ``lateral_cm`` (10,) for the snout tip, the 8 joints and the end of segment 8;
    ``animal_amplitude_rad`` (16,) at the animal's trunk joints, ``animal_positions_l`` and
    ``robot_positions_l`` their positions in L behind the head base; ``smoothing`` the
    method (harmonics, gcv, csaps, or p=...) and ``smoothing_parameter`` (8,) per joint
    (the number of harmonics, or the csaps p); ``interpolated`` how many point positions
    were filled in; ``first_frame``, ``last_frame`` the video frames analysed after
    trimming; ``trimmed`` the sentence saying why the trial was trimmed ("" if it was not);
    ``notes`` every warning raised for the trial."""

    name: str
    frames: np.ndarray
    time: np.ndarray
    angles: np.ndarray
    smoothed: np.ndarray
    amplitude_rad: np.ndarray
    fit: analysis.SineFit
    phase_lag_rad: np.ndarray
    frequency_hz: float
    reference_cm: float
    distance_cm: float
    speed_cm_per_s: float
    speed_l_per_s: float
    lateral_cm: np.ndarray
    animal_amplitude_rad: np.ndarray
    animal_positions_l: np.ndarray
    robot_positions_l: np.ndarray
    smoothing: str
    smoothing_parameter: np.ndarray
    interpolated: int
    first_frame: int
    last_frame: int
    trimmed: str
    notes: tuple[str, ...]


def lateral_bend(px: np.ndarray) -> float:
    """How much a chain of points bends in one view: per frame, the RMS distance of the
    points ``px`` (F, K, 2) from their principal axis divided by their extent along it, the
    median over the frames where every point is tracked (NaN if none is). Scale-free, so
    two views with different magnifications compare."""
    px = np.asarray(px, dtype=float)
    full = np.isfinite(px).all(axis=(1, 2))
    if not full.any():
        return float("nan")
    centred = px[full] - px[full].mean(axis=1, keepdims=True)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)  # axes[:, 0]: the body axis
    along = np.einsum("fkd,fd->fk", centred, axes[:, 0])
    across = np.einsum("fkd,fd->fk", centred, axes[:, 1])
    extent = np.ptp(along, axis=1)
    bend = np.sqrt(np.mean(across**2, axis=1)) / np.where(extent > 0, extent, np.nan)
    return float(np.nanmedian(bend))


def _roles(tracks: Tracks) -> list[str]:
    """The roles used, in order: snout tip, hips, then the spine points by number."""
    spine = sorted(
        (label for label in tracks.labels if SPINE_ROLE.match(label)),
        key=lambda label: int(SPINE_ROLE.match(label).group(1)),
    )
    for role in ("snout_tip", "hip_left", "hip_right"):
        if role not in tracks.labels:
            raise InputError(
                f"{tracks.source}: no tracked point has the role {role!r}; check the point map."
            )
    if len(spine) < 4:
        raise InputError(
            f"{tracks.source}: {len(spine)} spine points (spine_1, spine_2, ...); at least 4 "
            "are needed to follow the body."
        )
    return ["snout_tip", "hip_left", "hip_right", *spine]


def analyse_trial(
    tracks: Tracks,
    calibration,
    fps: float,
    *,
    name: str = "",
    smoothing: str | float | None = None,
    max_gap: int = signals.DEFAULT_MAX_GAP,
    curve: str = "cubic",
) -> TrialKinematics:
    """The kinematics of one trial whose tracks carry roles (`formats.apply_point_map`);
    ``calibration`` a `calibration.Calibration`, ``fps`` the video's frame rate (frames/s),
    ``smoothing`` as `signals.check_smoothing` (None: `signals.DEFAULT_SMOOTHING`).

    Refused (InputError, prefixed with ``name``): views that look swapped, a tracked point
    outside its view's distortion table, fewer than `MIN_FRAMES` frames with every point
    tracked, a gap longer than ``max_gap``. A trial whose first or last frames lack a point
    is trimmed to the frames where every point is tracked, with a `TrackingWarning`: the
    gap filling does not extrapolate across the trial's edges."""
    try:
        return _analyse(tracks, calibration, fps, name, smoothing, max_gap, curve)
    except InputError as exc:
        if not name:
            raise
        raise InputError(f"trial {name}: {exc}") from None


def _check_views(top: np.ndarray, side: np.ndarray, roles: list[str]) -> None:
    """Refuse top and side pixels (F, P, 2) whose spines say the views were swapped."""
    spine = [i for i, role in enumerate(roles) if SPINE_ROLE.match(role)]
    top_bend, side_bend = lateral_bend(top[:, spine]), lateral_bend(side[:, spine])
    if side_bend > SWAPPED_MIN_BEND and side_bend > SWAPPED_RATIO * top_bend:
        raise InputError(
            f"the views look swapped: the spine bends by {100 * side_bend:.2g} % of its "
            f"length in the side view but {100 * top_bend:.2g} % in the top view, where the "
            "lateral wave should show; exchange the top and side tracks (or cameras)."
        )


def _check_distortion(calibration, pixels: dict, roles: list[str], frames: np.ndarray) -> None:
    """Refuse tracked pixels outside their view's distortion table (no correction there)."""
    for view, px in pixels.items():
        table = getattr(calibration, view).distortion
        if table is None:
            continue
        outside = table.outside(px)
        if outside.any():
            r, p = (int(i[0]) for i in np.nonzero(outside))
            lo, hi = table.distorted.min(axis=0), table.distorted.max(axis=0)
            raise InputError(
                f"{int(outside.sum())} tracked positions of the {view} view lie outside its "
                f"distortion table {table.source or ''} (x {lo[0]:.0f} to {hi[0]:.0f} px, y "
                f"{lo[1]:.0f} to {hi[1]:.0f} px), the first {roles[p]} at frame {frames[r]} "
                f"({px[r, p, 0]:.1f}, {px[r, p, 1]:.1f}) px; extend the table to cover the "
                "image."
            )


def _views_missing(pixels: dict, row: int, point: int) -> str:
    """Which views miss ``point`` in ``row``: 'the top view', 'both views'."""
    gone = [v for v, px in pixels.items() if not np.isfinite(px[row, point]).all()]
    return f"the {gone[0]} view" if len(gone) == 1 else "both views"


def _why(tracked, pixels, roles, frames, rows: range, before: bool) -> str:
    """The points untracked in ``rows`` (the frames cut off), nearest the kept frames
    first, each with its frame nearest them: 'spine_3 is untracked in the top view up to
    frame 10 and snout_tip in both views up to frame 7'."""
    nearest = {}
    for p in np.flatnonzero(~tracked[list(rows)].all(axis=0)):
        gone = [r for r in rows if not tracked[r, p]]
        nearest[p] = max(gone) if before else min(gone)
    order = sorted(nearest, key=lambda p: -nearest[p] if before else nearest[p])
    side = "up to" if before else "from"
    parts = [
        f"{roles[p]} in {_views_missing(pixels, nearest[p], p)} {side} frame {frames[nearest[p]]}"
        for p in order
    ]
    if len(parts) > 3:
        parts = [*parts[:2], f"{len(parts) - 2} more points"]
    parts[0] = parts[0].replace(" in ", " is untracked in ", 1)
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def _trim(world, pixels, roles, frames) -> tuple[int, int, str]:
    """(start, stop, sentence): from the first to the last frame with every point tracked."""
    tracked = np.isfinite(world).all(axis=2)
    start, stop = signals.edge_trim(tracked)
    if stop - start < MIN_FRAMES:
        raise InputError(
            f"only {max(stop - start, 0)} of its {frames.size} frames lie between the first "
            f"and the last frame where every point is tracked; at least {MIN_FRAMES} are needed."
        )
    if start == 0 and stop == frames.size:
        return start, stop, ""
    why = []
    for rows, before in ((range(0, start), True), (range(stop, frames.size), False)):
        if len(rows):
            why.append(_why(tracked, pixels, roles, frames, rows, before))
    return (
        start,
        stop,
        f"trimmed to frames {frames[start]} to {frames[stop - 1]} of {frames[0]} to "
        f"{frames[-1]}, as {'; and '.join(why)} (gaps are not extrapolated across the edges)",
    )


def _analyse(tracks, calibration, fps, name, smoothing, max_gap, curve) -> TrialKinematics:
    if not fps > 0:
        raise InputError(f"the frame rate must be > 0 frames/s, got {fps!r}.")
    for view in ("top", "side"):
        if view not in tracks.views:
            raise InputError(f"the tracks have no {view} view; both are needed.")
    smoothing = signals.check_smoothing(smoothing)
    roles = _roles(tracks)
    index = [tracks.labels.index(r) for r in roles]
    pixels = {view: np.asarray(tracks.views[view])[:, index] for view in ("top", "side")}
    _check_views(pixels["top"], pixels["side"], roles)
    _check_distortion(calibration, pixels, roles, tracks.frames)
    world = calibration.reconstruct(pixels["top"], pixels["side"])
    start, stop, trimmed = _trim(world, pixels, roles, tracks.frames)
    notes = []
    if trimmed:
        notes.append(f"trial {name}: {trimmed}." if name else f"{trimmed}.")
        warnings.warn(notes[-1], TrackingWarning, stacklevel=3)
    frames = tracks.frames[start:stop]
    world, filled = signals.fill_gaps(world[start:stop], roles, max_gap, frames)
    time = frames / fps
    plane = world[..., :2]  # the horizontal projection (x, y)
    snout, hip_l, hip_r, spine = plane[:, 0], plane[:, 1], plane[:, 2], plane[:, 3:]
    robot = segmentation.segment(snout, spine, hip_l, hip_r, curve=curve, frames=frames)
    animal = segmentation.segment(
        snout,
        spine,
        hip_l,
        hip_r,
        segmentation.ANIMAL_TRUNK_VERTEBRAE,
        segmentation.ANIMAL_TRUNK_VERTEBRAE,
        curve,
        frames,
    )

    # The frequency first, from a sine fit (of the raw angles for the periodic fit, which
    # needs it; of the smoothed ones otherwise, as the thesis did), then the whole cycles.
    if smoothing == "harmonics":
        first = analysis.sine_fit(time, robot.angles)
    else:
        smoothed_all, parameter = signals.smooth(time, robot.angles, smoothing)
        first = analysis.sine_fit(time, smoothed_all)
    frequency = float(np.median(first.frequency))
    if not frequency > 0:
        raise InputError("the joint angles do not oscillate.")
    try:
        cycles = signals.whole_cycles(time, frequency)
    except InputError as exc:
        if not trimmed:
            raise
        raise InputError(f"{trimmed}, and then {exc}") from None
    t = time[cycles]
    if smoothing == "harmonics":
        smoothed, parameter = signals.harmonic_smooth(t, robot.angles[cycles], frequency)
        animal_smoothed, _ = signals.harmonic_smooth(t, animal.angles[cycles], frequency)
    else:
        smoothed = smoothed_all[cycles]
        # The animal's angles get the robot's p, so that the two segmentations compare.
        animal_smoothed = signals.smooth(time, animal.angles, float(parameter[0]))[0][cycles]
    fit = analysis.sine_fit(t, smoothed)
    lags = analysis.phase_lags(fit.phase)
    amplitude = 0.5 * (smoothed.max(axis=0) - smoothed.min(axis=0))
    animal_amplitude = 0.5 * np.ptp(animal_smoothed, axis=0)

    distance, speed, frame = signals.path_speed(t, robot.points[cycles])
    reference = float(np.median(robot.reference))
    positions_robot = (
        np.arange(segmentation.ROBOT_SEGMENTS) / segmentation.ROBOT_SEGMENTS_PER_REFERENCE
    )
    positions_animal = (
        np.arange(segmentation.ANIMAL_TRUNK_VERTEBRAE) / segmentation.ANIMAL_TRUNK_VERTEBRAE
    )
    return TrialKinematics(
        name=name or tracks.source,
        frames=frames[cycles],
        time=t,
        angles=robot.angles[cycles],
        smoothed=smoothed,
        amplitude_rad=amplitude,
        fit=fit,
        phase_lag_rad=lags,
        frequency_hz=float(np.median(fit.frequency)),
        reference_cm=reference,
        distance_cm=distance,
        speed_cm_per_s=speed,
        speed_l_per_s=speed / reference,
        lateral_cm=analysis.lateral_displacement(frame),
        animal_amplitude_rad=animal_amplitude,
        animal_positions_l=positions_animal,
        robot_positions_l=positions_robot,
        smoothing=smoothing if isinstance(smoothing, str) else f"p={smoothing:g}",
        smoothing_parameter=np.asarray(parameter, dtype=float),
        interpolated=filled,
        first_frame=int(frames[0]),
        last_frame=int(frames[-1]),
        trimmed=trimmed,
        notes=tuple(notes),
    )
