"""One tracked trial from pixels to joint kinematics (thesis 2.1-2.2).

tracks (pixels, both views) -> calibration (3D cm) -> gaps filled -> horizontal plane ->
robot segmentation (8 joints) and animal segmentation (16 trunk vertebrae) -> joint angles
-> csaps smoothing -> the whole cycles -> amplitudes, sine fits, lags, frequency -> speed,
lateral displacement.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from salamuscle import analysis
from salamuscle.errors import InputError
from salamuscle.tracking import segmentation, signals
from salamuscle.tracking.tracks import Tracks

SPINE_ROLE = re.compile(r"spine_(\d+)$")


@dataclass(frozen=True)
class TrialKinematics:
    """Kinematics of one trial. Time series over the whole cycles: ``time`` (T,) s,
    ``angles`` (T, 8) rad as segmented, ``smoothed`` (T, 8) rad. Per joint:
    ``amplitude_rad`` ((max-min)/2 of the smoothed angles, the thesis' choice),
    ``fit`` (`analysis.SineFit` of the smoothed angles); ``phase_lag_rad`` (7,), joint 2
    on; ``frequency_hz`` (median over joints); ``reference_cm`` (median head-base-to-hips
    length L); ``distance_cm``, ``speed_cm_per_s``, ``speed_l_per_s`` (in L per second);
    ``lateral_cm`` (10,) for the snout tip, the 8 joints and the end of segment 8;
    ``animal_amplitude_rad`` (16,) at the animal's trunk joints, ``animal_positions_l`` and
    ``robot_positions_l`` their positions in L behind the head base; ``smoothing`` the
    csaps p used; ``interpolated`` how many point positions were filled in."""

    name: str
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
    smoothing: float
    interpolated: int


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
    smoothing: float | None = None,
    max_gap: int = signals.DEFAULT_MAX_GAP,
    curve: str = "cubic",
) -> TrialKinematics:
    """The kinematics of one trial whose tracks carry roles (`formats.apply_point_map`);
    ``calibration`` a `calibration.Calibration`, ``fps`` the video's frame rate (frames/s)."""
    if not fps > 0:
        raise InputError(f"{name}: the frame rate must be > 0 frames/s, got {fps!r}.")
    for view in ("top", "side"):
        if view not in tracks.views:
            raise InputError(f"{name}: the tracks have no {view} view; both are needed.")
    roles = _roles(tracks)
    index = [tracks.labels.index(r) for r in roles]
    world = calibration.reconstruct(tracks.views["top"][:, index], tracks.views["side"][:, index])
    world, filled = signals.fill_gaps(world, roles, max_gap)
    time = tracks.frames / fps
    plane = world[..., :2]  # the horizontal projection (x, y)
    snout, hip_l, hip_r, spine = plane[:, 0], plane[:, 1], plane[:, 2], plane[:, 3:]
    robot = segmentation.segment(snout, spine, hip_l, hip_r, curve=curve)
    animal = segmentation.segment(
        snout,
        spine,
        hip_l,
        hip_r,
        segmentation.ANIMAL_TRUNK_VERTEBRAE,
        segmentation.ANIMAL_TRUNK_VERTEBRAE,
        curve,
    )

    smoothed_all, p = signals.smooth(time, robot.angles, smoothing)
    first = analysis.sine_fit(time, smoothed_all)
    frequency = float(np.median(first.frequency))
    if not frequency > 0:
        raise InputError(f"{name}: the joint angles do not oscillate.")
    cycles = signals.whole_cycles(time, frequency)
    t, smoothed = time[cycles], smoothed_all[cycles]
    fit = analysis.sine_fit(t, smoothed)
    lags = analysis.phase_lags(fit.phase)
    amplitude = 0.5 * (smoothed.max(axis=0) - smoothed.min(axis=0))
    animal_smoothed, _ = signals.smooth(time, animal.angles, p)
    animal_amplitude = 0.5 * np.ptp(animal_smoothed[cycles], axis=0)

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
        smoothing=p,
        interpolated=filled,
    )
