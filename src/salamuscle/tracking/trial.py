"""One tracked trial from pixels to joint kinematics (thesis 2.1-2.2).

tracks (pixels, both views) -> checks (the views not swapped, every point inside its
view's distortion table) -> horizontal positions (cm; `depth`: both views, or the top view
at an estimated depth) -> the reference points' short gaps filled in time -> robot
segmentation (8 joints) and animal segmentation (16 trunk vertebrae) of every frame, each
frame's spine curve through the points it has -> the frames used (`frame_rule`: trimmed at
the edges, holes inside) -> joint angles -> smoothing (`signals`) over the whole cycles,
through the holes -> amplitudes, sine fits, lags, frequency -> speed, lateral displacement.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass

import numpy as np

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.tracking import depth, frame_rule, segmentation, signals
from salamuscle.tracking.tracks import TrackingWarning, Tracks

SPINE_ROLE = re.compile(r"spine_(\d+)$")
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
    (the number of harmonics, or the csaps p); in the frames used, ``interpolated`` how
    many reference-point positions were filled in time, ``depth_estimated`` how many
    positions the top view alone gave (`depth`), ``spine_points_dropped`` how many spine
    positions were missing and left out of their frame's curve; ``left_out`` how many
    frames of ``frames`` were left out (their ``angles`` NaN; the smoothing fits through
    them, `frame_rule`); ``first_frame``, ``last_frame`` the video frames analysed after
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
    depth_estimated: int
    spine_points_dropped: int
    left_out: int
    first_frame: int
    last_frame: int
    trimmed: str
    notes: tuple[str, ...]


def lateral_bend(px: np.ndarray) -> float:
    """How much a chain of points bends in one view: per frame, the RMS distance of the
    points ``px`` (F, K, 2) tracked in that frame from their principal axis divided by
    their extent along it, the median over the frames where at least half of the points
    (and 3) are tracked (NaN if none). Scale-free, so two views with different
    magnifications compare; points lost at random thin the chain but do not bend it."""
    px = np.asarray(px, dtype=float)
    seen = np.isfinite(px).all(axis=2)
    bends = []
    for f in np.flatnonzero(seen.sum(axis=1) >= max(3, 0.5 * px.shape[1])):
        points = px[f, seen[f]]
        centred = points - points.mean(axis=0)
        _, _, axes = np.linalg.svd(centred, full_matrices=False)  # axes[0]: the body axis
        extent = np.ptp(centred @ axes[0])
        if extent > 0:
            bends.append(np.sqrt(np.mean((centred @ axes[1]) ** 2)) / extent)
    return float(np.median(bends)) if bends else float("nan")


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

    Which positions and frames are used is `frame_rule`'s rule: a point the side view
    lost is placed by the top view at an estimated depth (`depth`); any point missing for
    at most ``max_gap`` tracked frames in a row is filled in time; a spine point still
    missing is left out of its frame's curve; a frame still lacking a reference point
    (snout tip, spine_1, hips) is left out. Left-out frames at the edges trim the trial,
    inside they are holes the smoothing fits through (each with a `TrackingWarning`; the
    gap filling does not extrapolate across the trial's edges).

    Refused (InputError, prefixed with ``name``): views that look swapped, a tracked point
    outside its view's distortion table, a reference point never tracked, fewer than
    `frame_rule.MIN_FRAMES` frames used or fewer than `frame_rule.MIN_USED_SHARE` of those
    between the first and the last used, less than one cycle."""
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


def _bridged(time: np.ndarray, angles: np.ndarray, used: np.ndarray) -> np.ndarray:
    """``angles`` (T, n) with the rows not ``used`` interpolated linearly in ``time`` (s)."""
    out = np.array(angles, dtype=float)
    for j in range(out.shape[1]):
        out[~used, j] = np.interp(time[~used], time[used], out[used, j])
    return out


def _never_tracked(plane: np.ndarray, roles: list[str]) -> str:
    """The sentence naming spine points tracked in no frame (the curves go without them)."""
    never = [
        role
        for p, role in enumerate(roles)
        if role not in frame_rule.REFERENCE_ROLES and not np.isfinite(plane[:, p]).any()
    ]
    if not never:
        return ""
    return (
        f"{', '.join(never)} {'is' if len(never) == 1 else 'are'} tracked in no frame (in the "
        "top view); the spine curves go without" + (" it" if len(never) == 1 else " them")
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
    top_seen, side_seen = (np.isfinite(pixels[v]).all(axis=2) for v in ("top", "side"))
    fill = depth.horizontal_positions(calibration, pixels["top"], pixels["side"])
    # A point the side view lost keeps the top view's measurement (at an estimated
    # depth); then every point's short gaps are filled in time (exact for a smooth path,
    # and what the pipeline always did); a spine point still missing is left out of its
    # frame's curve, a frame whose reference point is still missing is left out.
    plane, filled = signals.fill_short_gaps(fill.plane, max_gap, tracks.frames)
    snout, hip_l, hip_r, spine = plane[:, 0], plane[:, 1], plane[:, 2], plane[:, 3:]
    robot = segmentation.segment(
        snout, spine, hip_l, hip_r, curve=curve, frames=tracks.frames, skip=True
    )
    animal = segmentation.segment(
        snout,
        spine,
        hip_l,
        hip_r,
        segmentation.ANIMAL_TRUNK_VERTEBRAE,
        segmentation.ANIMAL_TRUNK_VERTEBRAE,
        curve,
        tracks.frames,
        skip=True,
    )
    skipped = {**animal.skipped, **robot.skipped}
    chosen = frame_rule.choose(plane, top_seen, side_seen, roles, tracks.frames, skipped, max_gap)
    notes = []
    prefix = f"trial {name}: " if name else ""
    for sentence in (chosen.trimmed, chosen.left_out, _never_tracked(plane, roles)):
        if sentence:
            notes.append(f"{prefix}{sentence}.")
            warnings.warn(notes[-1], TrackingWarning, stacklevel=3)
    trimmed = chosen.trimmed
    keep = slice(chosen.start, chosen.stop)
    used = chosen.used
    frames = tracks.frames[keep]
    time = frames / fps
    step = float(np.median(np.diff(time)))
    robot_angles, animal_angles = robot.angles[keep], animal.angles[keep]
    spine_rows = plane[keep, 3:]
    dropped = int((~np.isfinite(spine_rows).all(axis=2))[used].sum())

    # The frequency first, from a sine fit (of the raw angles for the periodic fit, which
    # needs it; of the smoothed ones otherwise, as the thesis did), then the whole cycles.
    # The sine fit starts from an FFT of evenly spaced samples: frames left out are bridged
    # by straight lines for it alone.
    if smoothing == "harmonics":
        first = analysis.sine_fit(time, _bridged(time, robot_angles, used))
    else:
        smoothed_all, parameter = signals.smooth(time[used], robot_angles[used], smoothing, at=time)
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
    ok = used[cycles]
    if smoothing == "harmonics":
        smoothed, parameter = signals.harmonic_smooth(
            t[ok], robot_angles[cycles][ok], frequency, at=t, step=step
        )
        animal_smoothed, _ = signals.harmonic_smooth(
            t[ok], animal_angles[cycles][ok], frequency, at=t, step=step
        )
    else:
        smoothed = smoothed_all[cycles]
        # The animal's angles get the robot's p, so that the two segmentations compare.
        animal_smoothed = signals.smooth(
            time[used], animal_angles[used], float(parameter[0]), at=time
        )[0][cycles]
    fit = analysis.sine_fit(t, smoothed)
    lags = analysis.phase_lags(fit.phase)
    amplitude = 0.5 * (smoothed.max(axis=0) - smoothed.min(axis=0))
    animal_amplitude = 0.5 * np.ptp(animal_smoothed, axis=0)

    distance, speed, frame = signals.path_speed(t[ok], robot.points[keep][cycles][ok])
    reference = float(np.median(robot.reference[keep][used]))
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
        angles=robot_angles[cycles],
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
        interpolated=int(filled[keep][used].sum()),
        depth_estimated=int(fill.estimated[keep][used].sum()),
        spine_points_dropped=dropped,
        left_out=int((~ok).sum()),
        first_frame=int(frames[0]),
        last_frame=int(frames[-1]),
        trimmed=trimmed,
        notes=tuple(notes),
    )
