"""The pieces of the frame rule (issue 26), each against a truth it did not make: a chain of
known joint angles, world points projected through a known calibration, a known sine."""

import numpy as np
import pytest
from chain import chain

from salamuscle.base.errors import InputError
from salamuscle.tracking import depth, frame_rule, segmentation, signals, synthetic
from salamuscle.tracking.calibration import Calibration

ANGLES = np.array([0.1, -0.2, 0.15, 0.3, -0.1, 0.05, 0.2, -0.25])


def test_a_frame_curve_goes_without_its_missing_spine_points():
    snout, spine, hip_l, hip_r = chain(ANGLES)
    # Points between two joints (every third point is a joint): the polyline through the
    # others is the same body, so the angles stay exact.
    holed = spine.copy()
    holed[[1, 5, 8, 14]] = np.nan
    _, angles, reference = segmentation.segment_frame(snout, holed, hip_l, hip_r, curve="linear")
    np.testing.assert_allclose(angles, ANGLES, atol=1e-9)
    assert reference == pytest.approx(4.5, rel=1e-9)
    holed[0] = np.nan
    with pytest.raises(
        InputError, match=r"spine_1 \(the head base, where the segments start\) is missing"
    ):
        segmentation.segment_frame(snout, holed, hip_l, hip_r)


def test_frames_that_cannot_be_segmented_are_skipped_with_their_reason():
    snout, spine, hip_l, hip_r = chain(ANGLES)
    frames = 3
    spines = np.repeat(spine[None], frames, axis=0)
    spines[1, 20:] = np.nan  # too short to hold 8 segments
    hips_l = np.repeat(hip_l[None], frames, axis=0)
    hips_l[2] = np.nan
    seg = segmentation.segment(
        np.repeat(snout[None], frames, axis=0),
        spines,
        hips_l,
        np.repeat(hip_r[None], frames, axis=0),
        skip=True,
    )
    assert set(seg.skipped) == {1, 2}
    assert "track further down the tail" in seg.skipped[1]
    assert seg.skipped[2] == "the left hip is missing."
    np.testing.assert_allclose(seg.angles[0], ANGLES, atol=0.02)
    assert np.isnan(seg.angles[1:]).all()
    with pytest.raises(InputError, match="frame 2: the tracked spine is"):
        segmentation.segment(
            np.repeat(snout[None], frames, axis=0),
            spines,
            hips_l,
            np.repeat(hip_r[None], frames, axis=0),
        )


def test_a_point_the_side_view_lost_is_placed_by_the_top_view_at_its_depth():
    rig = synthetic.Camera.default()
    calibration = Calibration(rig.top, rig.side)
    rng = np.random.default_rng(3)
    frames, points = 30, 12
    # A body heaving up and down, one point sitting 0.4 cm above the others.
    xy = rng.uniform(-5.0, 20.0, (frames, points, 2))
    z = 4.0 + 0.8 * np.sin(np.linspace(0, 6, frames))[:, None] + np.zeros((1, points))
    z[:, 5] += 0.4
    world = np.concatenate([xy, z[..., None]], axis=-1)
    top, side = calibration.project(world)
    lost = rng.random((frames, points)) < 0.3
    side[lost] = np.nan
    fill = depth.horizontal_positions(calibration, top, side)
    np.testing.assert_array_equal(fill.estimated, lost)
    np.testing.assert_allclose(fill.plane, xy, atol=1e-9)
    assert fill.residual_cm < 1e-9
    top[0, 0] = np.nan  # the top view lost it too: no horizontal position
    assert np.isnan(depth.horizontal_positions(calibration, top, side).plane[0, 0]).all()


def _plane(frames, roles):
    return np.zeros((frames, len(roles), 2))


ROLES = ["snout_tip", "hip_left", "hip_right", "spine_1", "spine_2"]


def test_the_frames_used_trim_at_the_edges_and_leave_holes_inside():
    video = 1 + 3 * np.arange(20)
    plane = _plane(20, ROLES)
    plane[:2, 0] = np.nan  # the snout tip at the start: trimmed
    plane[8:12, 1] = np.nan  # hip_left inside: left out
    plane[:, 4] = np.nan  # a spine point is no reference: nothing happens
    seen = np.isfinite(plane).all(axis=2)
    chosen = frame_rule.choose(plane, seen, seen, ROLES, video, {15: "the spine is short."}, 3)
    assert (chosen.start, chosen.stop) == (2, 20)
    assert chosen.trimmed.startswith("trimmed to frames 7 to 58 of 1 to 58, as snout_tip is")
    assert "untracked in both views up to frame 4" in chosen.trimmed
    assert chosen.n_left_out == 5 and not chosen.used[[6, 7, 8, 9, 13]].any()
    assert "hip_left is untracked in both views in frames 25 to 34" in chosen.left_out
    assert "frame 46 could not be segmented (the spine is short)" in chosen.left_out
    plane[4:, 2] = np.nan
    with pytest.raises(InputError, match="only 2 of its 20 frames can be segmented"):
        frame_rule.choose(plane, seen, seen, ROLES, video, {}, 3)
    plane[:, 2] = np.nan
    with pytest.raises(InputError, match="hip_right is not tracked in the top view in any"):
        frame_rule.choose(plane, seen, seen, ROLES, video, {}, 3)


def test_smoothing_fits_through_left_out_frames():
    t = np.arange(60) / 80.0  # 3 cycles at 4 Hz, 20 frames per cycle
    truth = 0.2 * np.sin(2 * np.pi * 4 * t + 0.3) + 0.05 * np.sin(2 * np.pi * 12 * t)
    used = np.ones(t.size, dtype=bool)
    used[[5, 6, 7, 8, 30, 31, 45]] = False
    fitted, harmonics = signals.harmonic_smooth(
        t[used], truth[used, None], 4.0, at=t, step=1 / 80.0
    )
    np.testing.assert_allclose(fitted[:, 0], truth, atol=1e-9)
    assert harmonics[0] >= 3  # the third harmonic is needed (more fit it as exactly)
    # A spline (p = 1 interpolates) through single left-out frames: a cubic in time.
    used[5:9] = True
    smoothed, _ = signals.smooth(t[used], truth[used, None], 1.0, at=t)
    np.testing.assert_allclose(smoothed[used, 0], truth[used], atol=1e-9)
    # (the 12 Hz part has under 7 frames per cycle: a cubic across the hole misses by ~5e-3)
    np.testing.assert_allclose(smoothed[~used, 0], truth[~used], atol=1e-2)
