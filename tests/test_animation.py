"""The swimming animation: frame sampling, muscle geometry and sides, and the files written."""

import numpy as np
import pytest
from PIL import Image

from salamuscle.base.errors import InputError
from salamuscle.model import morphology
from salamuscle.report import animation
from salamuscle.simulate import simulate

DURATION = 1.0  # s


@pytest.fixture(scope="module")
def robot():
    return morphology.preset("salamander")


@pytest.fixture(scope="module")
def traj(robot):
    return simulate(robot, duration=DURATION)


@pytest.fixture(scope="module")
def frames(traj, robot):
    return animation.body_outline_frames(traj, robot, fps=10.0)


def _recorded_index(traj, t):
    """Index of the recorded instant ``t`` (it must be one)."""
    (i,) = np.flatnonzero(np.isclose(traj.time, t, rtol=0, atol=1e-12))
    return i


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def test_frame_count_and_instants(traj, robot, frames):
    assert abs(frames.n_frames - 10.0 * DURATION) <= 1
    interval = traj.time[1] - traj.time[0]
    # Nearest recorded instants to 0, 0.1, 0.2, ... s, all of them recorded ones.
    np.testing.assert_allclose(frames.time, 0.1 * np.arange(frames.n_frames), atol=interval / 2)
    idx = [_recorded_index(traj, t) for t in frames.time]
    np.testing.assert_array_equal(frames.spine, traj.points[0, idx])
    n_joints = traj.n_actuated
    assert frames.muscles.shape == (frames.n_frames, n_joints, 2, 2, 2)
    assert frames.activation.shape == (frames.n_frames, n_joints, 2)


def test_start_fps_and_seconds(traj, robot):
    fr = animation.body_outline_frames(traj, robot, start=0.25, fps=20.0, seconds=0.5)
    assert fr.time[0] >= 0.25
    assert abs(fr.n_frames - 20.0 * 0.5) <= 1
    assert fr.time[-1] <= 0.75 + 1e-9
    # Faster than the recording: every recorded instant once, none repeated.
    dense = animation.body_outline_frames(traj, robot, fps=1000.0)
    np.testing.assert_array_equal(dense.time, traj.time)


def test_activation_is_the_recorded_one(traj, frames):
    idx = [_recorded_index(traj, t) for t in frames.time]
    np.testing.assert_array_equal(frames.activation, traj.activation[0, idx])


def test_muscles_lie_half_a_link_width_beside_the_link_middles(robot, frames):
    widths = np.array([m.width for m in robot.modules])
    n_joints = robot.n_joints
    for j in range(1, n_joints + 1):  # joint j: between module j-1 (front) and module j (back)
        for end, link in ((0, j - 1), (1, j)):
            a, b = frames.spine[:, link], frames.spine[:, link + 1]  # front, back end
            axis = (b - a) / np.linalg.norm(b - a, axis=-1, keepdims=True)
            for side in (0, 1):
                rel = frames.muscles[:, j - 1, side, end] - a
                along = np.sum(rel * axis, axis=-1)
                across = np.abs(_cross(axis, rel))
                np.testing.assert_allclose(along, 0.5 * robot.modules[link].length, atol=1e-9)
                np.testing.assert_allclose(across, 0.5 * widths[link], atol=1e-9)


def test_left_muscle_is_on_the_left_and_shortens_for_positive_angles(traj, robot, frames):
    # Looking forward (tail -> head) left is counter-clockwise, so the head -> tail direction
    # crossed with the offset towards a left muscle is negative.
    for j in range(1, robot.n_joints + 1):
        for end, link in ((0, j - 1), (1, j)):
            a, b = frames.spine[:, link], frames.spine[:, link + 1]
            middle = 0.5 * (a + b)
            left = _cross(b - a, frames.muscles[:, j - 1, 0, end] - middle)
            right = _cross(b - a, frames.muscles[:, j - 1, 1, end] - middle)
            assert (left < 0).all() and (right > 0).all()
    # joint.py: l_left = d - r tan(theta/2), the left muscle is the shorter for theta > 0.
    idx = [_recorded_index(traj, t) for t in frames.time]
    theta = traj.actuated_angles[0, idx]
    seg = frames.muscles[..., 1, :] - frames.muscles[..., 0, :]
    length = np.linalg.norm(seg, axis=-1)  # (F, n_joints, 2)
    bent = np.abs(theta) > 0.02
    assert (theta > 0.02).sum() > 10 and (theta < -0.02).sum() > 10
    shorter_left = length[..., 0] < length[..., 1]
    np.testing.assert_array_equal(shorter_left[bent], theta[bent] > 0)


def test_unrecorded_muscles_are_nan_and_still_drawn(robot, tmp_path):
    quiet = simulate(robot, duration=0.3, record_muscles=False)
    fr = animation.body_outline_frames(quiet, robot)
    assert np.isnan(fr.activation).all() and np.isfinite(fr.muscles).all()
    out = animation.write_animation(quiet, robot, tmp_path / "quiet.gif")
    assert Image.open(out).n_frames == fr.n_frames


def test_gif_has_one_image_per_frame(traj, robot, tmp_path):
    path = tmp_path / "deeper" / "swim.gif"
    fr = animation.body_outline_frames(traj, robot, start=0.2, fps=10.0, seconds=0.6)
    out = animation.write_animation(traj, robot, path, start=0.2, fps=10.0, seconds=0.6)
    assert out == path
    with Image.open(path) as im:
        assert im.n_frames == fr.n_frames
        assert im.size == (480, 320)  # 6 x 4 inches at 80 dpi


@pytest.mark.skipif(not animation.ffmpeg_available(), reason="ffmpeg is not installed")
def test_mp4_is_written_with_ffmpeg(traj, robot, tmp_path):
    out = animation.write_animation(traj, robot, tmp_path / "swim.mp4", seconds=0.3)
    assert out.stat().st_size > 0


def test_unknown_suffix_is_refused(traj, robot, tmp_path):
    with pytest.raises(InputError, match=r"\.gif or \.mp4"):
        animation.write_animation(traj, robot, tmp_path / "swim.avi")
    assert not (tmp_path / "swim.avi").exists()


def test_mp4_without_ffmpeg_is_refused(traj, robot, tmp_path, monkeypatch):
    monkeypatch.setattr(animation.shutil, "which", lambda name: None)
    assert not animation.ffmpeg_available()
    with pytest.raises(InputError, match="ffmpeg"):
        animation.write_animation(traj, robot, tmp_path / "swim.mp4")


def test_bad_inputs_are_refused(traj, robot):
    with pytest.raises(InputError, match="set_index"):
        animation.body_outline_frames(traj, robot, set_index=1)
    with pytest.raises(InputError, match="start"):
        animation.body_outline_frames(traj, robot, start=DURATION + 1.0)
    with pytest.raises(InputError, match="fps"):
        animation.body_outline_frames(traj, robot, fps=0.0)
    with pytest.raises(InputError, match="links"):
        animation.body_outline_frames(traj, robot.without_tail())
