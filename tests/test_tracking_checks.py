"""Tracking inputs that used to give wrong numbers without a word (issue 12): a point
missing at a trial's edge, swapped views, a distortion table smaller than the image, the
sheet's step_frame, and the smoothing chosen from the data. Truth: the synthetic rig's
known joint angles."""

import warnings
from dataclasses import replace

import numpy as np
import pytest

from salamuscle.base.errors import InputError
from salamuscle.tracking import formats, signals, synthetic, trials
from salamuscle.tracking.calibration import Calibration, DistortionTable, read_calibration
from salamuscle.tracking.pipeline import run_kinematics
from salamuscle.tracking.tracks import TrackingWarning
from salamuscle.tracking.trial import analyse_trial, lateral_bend

TRUTH = synthetic.SyntheticSwim()


@pytest.fixture(scope="module")
def one_trial(tmp_path_factory):
    """A 4 Hz trial tracked every 3rd frame from video frame 1, with its roles, little
    noise and no lost points."""
    folder = tmp_path_factory.mktemp("one")
    data = synthetic.write_trials(folder, frequencies=(4.0,), noise_px=0.05, missing=0.0, seed=3)
    entry = trials.read_trial_sheet(data["sheet"])[0]
    mapping = formats.read_point_map(data["point_map"])
    tracks = formats.apply_point_map(formats.read_tracks(entry.tracks), mapping)
    return tracks, read_calibration(data["calibration"]), entry.fps


def _without(tracks, view, role, rows):
    views = {v: np.array(xy) for v, xy in tracks.views.items()}
    views[view][rows, tracks.labels.index(role)] = np.nan
    return replace(tracks, views=views)


# ---------------------------------------------------------------- edges: trim, never extrapolate


def test_a_point_missing_in_the_first_frames_trims_the_trial(one_trial):
    tracks, rig, fps = one_trial
    cut = _without(tracks, "top", "snout_tip", slice(0, 3))  # video frames 1, 4, 7
    with pytest.warns(
        TrackingWarning, match="snout_tip is untracked in the top view up to frame 7"
    ):
        trial = analyse_trial(cut, rig, fps, name="cut")
    # Extrapolating the snout over three frames made joint 1 1.8 times too large here.
    np.testing.assert_allclose(trial.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)
    assert trial.first_frame == 10 and trial.frames[0] == 10
    assert trial.trimmed.startswith("trimmed to frames 10 to ")
    assert trial.notes and "trial cut" in trial.notes[0]


def test_a_reference_point_missing_at_the_end_names_the_view_and_frame(one_trial):
    tracks, rig, fps = one_trial
    last = tracks.frames[-1]
    cut = _without(tracks, "side", "hip_right", slice(-2, None))
    cut = _without(cut, "top", "hip_right", slice(-2, None))
    with pytest.warns(
        TrackingWarning, match=f"hip_right is untracked in both views from frame {last - 3}"
    ):
        trial = analyse_trial(cut, rig, fps)
    assert trial.last_frame <= last - 6


def test_a_spine_point_missing_at_the_end_is_left_out_of_the_curve_not_trimmed(one_trial):
    # Before issue 26 this trimmed the trial: every point had to be tracked in a frame.
    tracks, rig, fps = one_trial
    cut = _without(tracks, "top", "spine_3", slice(-2, None))
    with warnings.catch_warnings():
        warnings.simplefilter("error", TrackingWarning)
        trial = analyse_trial(cut, rig, fps)
    assert trial.trimmed == "" and trial.last_frame >= tracks.frames[-1] - 15
    assert trial.spine_points_dropped == 2 and trial.left_out == 0
    np.testing.assert_allclose(trial.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)


def test_too_little_left_after_trimming_is_refused(one_trial):
    tracks, rig, fps = one_trial
    with pytest.raises(InputError, match="trial t: only 4 of its 53 frames can be segmented"):
        analyse_trial(_without(tracks, "top", "hip_left", slice(4, None)), rig, fps, name="t")
    short = _without(tracks, "top", "hip_left", slice(16, None))
    with (
        pytest.warns(TrackingWarning),
        pytest.raises(InputError, match=r"trimmed to frames 1 to 46 .*, and then the trial lasts"),
    ):
        analyse_trial(short, rig, fps)


# ---------------------------------------------------------------- views


def test_swapped_views_are_refused(one_trial):
    tracks, rig, fps = one_trial
    spine = [i for i, label in enumerate(tracks.labels) if label.startswith("spine_")]
    # The top view sees the lateral wave, the side view an almost straight body.
    assert lateral_bend(tracks.views["top"][:, spine]) > 0.03
    assert lateral_bend(tracks.views["side"][:, spine]) < 0.002
    swapped = replace(tracks, views={"top": tracks.views["side"], "side": tracks.views["top"]})
    # Without the check the amplitudes came out 20 times too small, with exit 0.
    with pytest.raises(InputError, match="trial s: the views look swapped: the spine bends"):
        analyse_trial(swapped, rig, fps, name="s")


def test_tracked_points_outside_the_distortion_table_are_refused(one_trial):
    tracks, rig, fps = one_trial
    table = rig.top.distortion
    inner = np.all((table.corrected > 300) & (table.corrected < 700), axis=1)
    small = DistortionTable(table.distorted[inner], table.corrected[inner], "small.csv")
    with pytest.warns(TrackingWarning, match="small.csv .* does not cover the 1024 x 1024 px"):
        top = replace(rig.top, distortion=small, image_size_px=(1024.0, 1024.0))
    cropped = Calibration(top, rig.side)
    with pytest.raises(
        InputError,
        match=r"tracked positions of the top view lie outside its "
        r"distortion table small\.csv \(x 3\d\d to 6\d\d px",
    ):
        analyse_trial(tracks, cropped, fps)


# ---------------------------------------------------------------- step_frame


def test_step_frame_reads_every_nth_row_of_a_dltdv_file(tmp_path):
    # A DLTdv file has a row per video frame; tracked every 4th, the rows between are NaN.
    data = synthetic.write_trials(
        tmp_path / "d", frequencies=(4.0,), step=4, noise_px=0.05, missing=0.0, format="dltdv"
    )
    # max_gap 2: the three NaN rows between tracked frames would be a gap too long to fill.
    result = run_kinematics(
        data["sheet"],
        data["calibration"],
        data["point_map"],
        tmp_path / "out",
        max_gap=2,
        read_options={"image_height": synthetic.IMAGE_SIZE},
    )
    trial = result.trials[0]
    assert np.all(np.diff(trial.frames) == 4) and trial.frames[0] == 1
    assert trial.interpolated == 0
    np.testing.assert_allclose(trial.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)


def test_step_frame_subsamples_a_file_tracked_in_every_frame(tmp_path):
    data = synthetic.write_trials(
        tmp_path / "d",
        frequencies=(4.0,),
        step=4,
        noise_px=0.05,
        missing=0.0,
        format="dltdv",
        every_frame=True,
    )
    lines = []
    result = run_kinematics(
        data["sheet"],
        data["calibration"],
        data["point_map"],
        tmp_path / "out",
        read_options={"image_height": synthetic.IMAGE_SIZE},
        progress=lines.append,
    )
    assert np.all(np.diff(result.trials[0].frames) == 4)
    # 157 video frames, 40 of them on the step: 117 tracked frames are left out, and said.
    assert (
        "trial 27001: 117 tracked frames between start_frame and end_frame are off its "
        "step_frame 4 and not used" in lines
    )
    np.testing.assert_allclose(result.trials[0].amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)


def test_a_sheet_whose_frames_miss_the_tracked_ones_is_refused(tmp_path):
    data = synthetic.write_trials(tmp_path / "d", frequencies=(4.0,), noise_px=0.05)
    sheet = data["sheet"]
    sheet.write_text(sheet.read_text().replace("swim,1,1,3,", "swim,1,2,3,"))
    with pytest.raises(InputError, match=r"trial 27001: only 0 of the 52 frames 2, 5, \.\.\. 155"):
        run_kinematics(sheet, data["calibration"], data["point_map"], tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- smoothing chosen from the data


def test_gcv_picks_a_smoothing_near_the_best_one():
    # Independent truth: the mean squared error against the noiseless signal over a grid.
    rng = np.random.default_rng(5)
    t = np.arange(0.0, 0.625, 0.012)
    clean = 0.1 * np.sin(2 * np.pi * 4 * t) + 0.02 * np.sin(2 * np.pi * 12 * t + 1)
    y = clean[:, None] + rng.normal(0.0, 0.01, (t.size, 4))
    lam = signals.gcv_lambda(t, y)
    from scipy.interpolate import make_smoothing_spline

    def mse(value):
        return np.mean((make_smoothing_spline(t, y, lam=value)(t) - clean[:, None]) ** 2)

    grid = np.geomspace(1e-12, 1e-3, 200)
    best = min(mse(v) for v in grid)
    assert mse(lam) < 1.3 * best
    smoothed, p = signals.smooth(t, y, "gcv")
    np.testing.assert_allclose(p, 1 / (1 + lam))
    assert np.mean((smoothed - clean[:, None]) ** 2) < 0.7 * np.mean((y - clean[:, None]) ** 2)


def test_harmonic_smoothing_keeps_a_non_sinusoidal_wave():
    rng = np.random.default_rng(6)
    t = np.arange(0.0, 0.5, 1 / 80)  # two cycles at 4 Hz, 20 frames per cycle
    clean = 0.2 * np.sin(2 * np.pi * 4 * t) + 0.05 * np.sin(2 * np.pi * 12 * t + 0.5)
    y = np.column_stack([clean + rng.normal(0.0, 0.005, t.size), 0.1 * np.cos(2 * np.pi * 4 * t)])
    fitted, harmonics = signals.harmonic_smooth(t, y, 4.0)
    assert harmonics[0] >= 3 and harmonics[1] == 1
    half_range = 0.5 * np.ptp(clean)
    assert 0.5 * np.ptp(fitted[:, 0]) == pytest.approx(half_range, rel=0.03)
    np.testing.assert_allclose(fitted[:, 1], y[:, 1], atol=1e-12)


@pytest.mark.parametrize("value", ["spline", "1.5", -0.1, True])
def test_smoothing_refusals(value):
    with pytest.raises(InputError, match="smoothing must be harmonics, gcv, csaps or a csaps p"):
        signals.check_smoothing(value)
    assert signals.check_smoothing("0.5") == 0.5 and signals.check_smoothing(None) == "harmonics"
