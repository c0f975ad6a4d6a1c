"""Cutting a tracked body into the robot's segments (thesis 2.1.3) or the animal's own.

Per frame, in the horizontal plane (x, y in cm, y to the left of x):

1. the spine is a curve through the vertebral points ``spine_1`` (the first vertebra, at
   the head base) to ``spine_N`` that the frame has, parametrised by arc length (a cubic
   spline through the points by chord length, or straight lines between them): a point
   missing in the frame (NaN) is left out of its curve, which the chord-length
   parametrisation takes as uneven spacing; ``spine_1`` cannot be left out, the segments
   start there;
2. the reference length L runs along it from the first vertebra to where it crosses the
   line between the hips (the animal's body length cannot be measured: the tail tip is
   not visible in water);
3. the robot segmentation puts joints every L/4.5 along the spine from the first vertebra
   (8 segments behind a head that runs from the snout tip to the first vertebra); the
   animal segmentation puts 16 trunk vertebrae in L (joints every L/16);
4. each link points forward (from its back end to its front end); joint j's angle is the
   heading of the link in front minus that of the link behind, wrapped to (-pi, pi]:
   positive when the body is concave on the left, the engine's convention.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import make_interp_spline

from salamuscle.analysis import wrap_angle
from salamuscle.base.errors import InputError

ROBOT_SEGMENTS = 8
ROBOT_SEGMENTS_PER_REFERENCE = 4.5  # the robot has 4.5 segments from head base to hips
ANIMAL_TRUNK_VERTEBRAE = 16
SPINE_SAMPLES = 2000  # points along the spine curve used to measure arc length


@dataclass(frozen=True)
class Segmented:
    """A segmentation of F frames: ``points`` (F, n_joints + 2, 2) cm, the snout tip, the
    joints and the end of the last segment; ``angles`` (F, n_joints) rad; ``reference``
    (F,) the reference length L in cm; ``segment_length`` (F,) cm. ``skipped`` maps the
    index of each frame that could not be segmented (its rows NaN) to the reason."""

    points: np.ndarray
    angles: np.ndarray
    reference: np.ndarray
    segment_length: np.ndarray
    skipped: dict[int, str] = field(default_factory=dict)


def _spine_curve(spine: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Dense points along the spine (S, 2) and their arc length from spine_1 (S,)."""
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(spine, axis=0), axis=1))])
    if np.any(np.diff(chord) <= 0):
        raise InputError("two successive spine points coincide; the spine has no direction.")
    if kind == "linear" or (kind == "cubic" and spine.shape[0] < 4):
        return spine, chord  # straight lines: the chord length is the arc length
    if kind != "cubic":
        raise InputError(f"spine curve must be 'cubic' or 'linear', got {kind!r}.")
    dense = make_interp_spline(chord, spine, k=3)(np.linspace(0.0, chord[-1], SPINE_SAMPLES))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    return dense, arc


def _hip_crossing(dense: np.ndarray, arc: np.ndarray, hip_left, hip_right) -> float:
    """Arc length (cm) where the spine first crosses the line through the two hips."""
    direction = np.asarray(hip_right, dtype=float) - np.asarray(hip_left, dtype=float)
    if not np.linalg.norm(direction) > 0:
        raise InputError("the two hips coincide; the hind-limb line is undefined.")
    normal = np.array([-direction[1], direction[0]])
    side = (dense - hip_left) @ normal
    change = np.flatnonzero(np.sign(side[:-1]) * np.sign(side[1:]) <= 0)
    if change.size == 0:
        raise InputError("the spine never crosses the line between the hips.")
    i = change[0]
    frac = side[i] / (side[i] - side[i + 1]) if side[i] != side[i + 1] else 0.0
    return float(arc[i] + frac * (arc[i + 1] - arc[i]))


def _at_arc(dense: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(s, arc, dense[:, k]) for k in range(2)])


def segment_frame(
    snout: np.ndarray,
    spine: np.ndarray,
    hip_left: np.ndarray,
    hip_right: np.ndarray,
    segments: int = ROBOT_SEGMENTS,
    per_reference: float = ROBOT_SEGMENTS_PER_REFERENCE,
    curve: str = "cubic",
) -> tuple[np.ndarray, np.ndarray, float]:
    """One frame: (points (segments + 2, 2) cm, joint angles (segments,) rad, reference L cm)
    for ``segments`` links of L/``per_reference`` behind the head. Spine points missing
    (NaN) are left out of the curve; spine_1 (the first row) must be there."""
    spine = np.asarray(spine, dtype=float)
    present = np.isfinite(spine).all(axis=1)
    if spine.shape[0] == 0 or not present[0]:
        raise InputError("spine_1 (the head base, where the segments start) is missing.")
    if present.sum() < 2:
        raise InputError("the spine needs at least two tracked vertebral points.")
    for name, point in (("snout tip", snout), ("left hip", hip_left), ("right hip", hip_right)):
        if not np.all(np.isfinite(point)):
            raise InputError(f"the {name} is missing.")
    dense, arc = _spine_curve(spine[present], curve)
    reference = _hip_crossing(dense, arc, hip_left, hip_right)
    step = reference / per_reference
    needed = segments * step
    if needed > arc[-1] + 1e-9:
        raise InputError(
            f"the tracked spine is {arc[-1]:.3g} cm long, but {segments} segments of "
            f"{step:.3g} cm need {needed:.3g} cm: track further down the tail."
        )
    joints = _at_arc(dense, arc, step * np.arange(segments + 1))
    points = np.vstack([np.asarray(snout, dtype=float)[None], joints])
    forward = points[:-1] - points[1:]  # each link, from its back end to its front end
    heading = np.arctan2(forward[:, 1], forward[:, 0])
    angles = wrap_angle(heading[:-1] - heading[1:])
    return points, angles, reference


def segment(
    snout: np.ndarray,
    spine: np.ndarray,
    hip_left: np.ndarray,
    hip_right: np.ndarray,
    segments: int = ROBOT_SEGMENTS,
    per_reference: float = ROBOT_SEGMENTS_PER_REFERENCE,
    curve: str = "cubic",
    frames: np.ndarray | None = None,
    skip: bool = False,
) -> Segmented:
    """Every frame: ``snout``, ``hip_left``, ``hip_right`` (F, 2) cm, ``spine`` (F, K, 2) cm
    (spine_1 first; NaN where a point is missing in a frame, left out of its curve). The
    robot's segmentation by default; the animal's is ``segments=16, per_reference=16``.
    ``frames`` (F,) numbers the frames in messages (the video frame numbers; default 1 to
    F). A frame that cannot be segmented is an InputError naming it, or with ``skip`` a
    row of NaN whose reason `Segmented.skipped` keeps."""
    count = spine.shape[0]
    numbers = np.arange(1, count + 1) if frames is None else np.asarray(frames)
    points = np.full((count, segments + 2, 2), np.nan)
    angles = np.full((count, segments), np.nan)
    reference = np.full(count, np.nan)
    skipped = {}
    for f in range(count):
        try:
            points[f], angles[f], reference[f] = segment_frame(
                snout[f], spine[f], hip_left[f], hip_right[f], segments, per_reference, curve
            )
        except InputError as exc:
            if not skip:
                raise InputError(f"frame {numbers[f]}: {exc}") from None
            skipped[f] = str(exc)
    return Segmented(points, angles, reference, reference / per_reference, skipped)
