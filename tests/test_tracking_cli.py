"""`salamuscle kinematics` on DeepLabCut files, one per view, named in the trial sheet's
top_tracks and side_tracks; the command run in-process with typer's CliRunner."""

import csv
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from salamuscle.cli import app
from salamuscle.model.target import target_from_csv
from salamuscle.tracking import synthetic

TRUTH = synthetic.SyntheticSwim()


@pytest.fixture(scope="module")
def dlc(tmp_path_factory):
    """Two trials as DeepLabCut would analyse them: every video frame, frame index from 0,
    top-left origin, lost points kept with a low likelihood; the sheet reads every 3rd."""
    folder = tmp_path_factory.mktemp("dlc")
    return synthetic.write_trials(
        folder, frequencies=(3.0, 5.0), noise_px=0.05, missing=0.03, seed=4, format="deeplabcut"
    )


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """One 5 Hz trial the same way, with no point lost."""
    folder = tmp_path_factory.mktemp("clean")
    return synthetic.write_trials(
        folder, frequencies=(5.0,), noise_px=0.05, missing=0.0, seed=4, format="deeplabcut"
    )


def kinematics(data, out, *extra):
    args = [
        "kinematics",
        str(data["sheet"]),
        "--calibration",
        str(data["calibration"]),
        "--point-map",
        str(data["point_map"]),
        "--out",
        str(out),
        *extra,
    ]
    return CliRunner().invoke(app, args)


def _copy(data, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(data["sheet"].parent, folder)
    return {k: folder / v.name for k, v in data.items()}


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_one_deeplabcut_file_per_view_from_the_command_line(dlc, tmp_path):
    result = kinematics(dlc, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 0, result.output
    assert "trial 2/2" in result.stdout and "warning" not in result.stderr
    target = target_from_csv(tmp_path / "k" / "target.csv")
    np.testing.assert_allclose(target.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)
    np.testing.assert_allclose(target.phase_lag_rad[1:], TRUTH.phase_lag_rad, atol=0.05)
    table = {row[0]: row for row in _rows(tmp_path / "k" / "trials.csv")}
    header = _rows(tmp_path / "k" / "trials.csv")[0]
    # DeepLabCut's index 0 is video frame 1, the sheet's start_frame; the sheet's end_frame
    # 208 is DeepLabCut's index 207, the file's last row.
    first, last = (table["27001"][header.index(c)] for c in ("first_frame", "last_frame"))
    assert (first, last) == ("1", "208")
    assert table["27001"][header.index("trimmed")] == "no"


def _lose(path, part, indices):
    """The DeepLabCut file at ``path`` with body part ``part`` (0 for pt1) lost (likelihood
    below the threshold) at the frame indices ``indices``."""
    lines = path.read_text().splitlines()
    for index in indices:
        cells = lines[3 + index].split(",")
        cells[3 * part + 3] = "0.01"
        lines[3 + index] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


def test_a_long_gap_of_a_reference_point_leaves_its_frames_out_and_names_them(clean, tmp_path):
    data = _copy(clean, tmp_path)
    # DeepLabCut indices 30-45, video frames 31-46: the snout tip lost in the top view.
    _lose(data["sheet"].parent / "trial1_top.csv", 0, range(30, 46))
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 0, result.output
    # The tracked frames (every 3rd from 1) in that stretch: 31, 34, ..., 46.
    assert (
        "warning: trial 27001: 6 of the 42 frames from 1 to 124 are left out, as snout_tip is "
        "untracked in the top view in frames 31 to 46" in " ".join(result.stderr.split())
    )
    table = {row[0]: row for row in _rows(tmp_path / "k" / "trials.csv")}
    header = _rows(tmp_path / "k" / "trials.csv")[0]
    assert table["27001"][header.index("left_out_frames")] == "6"
    target = target_from_csv(tmp_path / "k" / "target.csv")
    np.testing.assert_allclose(target.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)


def test_a_spine_point_lost_for_long_is_left_out_of_its_frames_curves(clean, tmp_path):
    # Before issue 26: "point 'spine_2' is missing for 6 tracked frames in a row", exit 2.
    data = _copy(clean, tmp_path)
    _lose(data["sheet"].parent / "trial1_top.csv", 4, range(30, 46))
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 0, result.output
    assert "warning" not in result.stderr
    table = {row[0]: row for row in _rows(tmp_path / "k" / "trials.csv")}
    header = _rows(tmp_path / "k" / "trials.csv")[0]
    assert table["27001"][header.index("spine_points_dropped")] == "6"
    target = target_from_csv(tmp_path / "k" / "target.csv")
    np.testing.assert_allclose(target.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)


def test_a_point_lost_at_the_start_trims_and_says_so(clean, tmp_path):
    data = _copy(clean, tmp_path)
    # Video frames 1-7, the tracked frames 1, 4 and 7: the snout tip lost in the top view.
    _lose(data["sheet"].parent / "trial1_top.csv", 0, range(0, 7))
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 0, result.output
    assert (
        "warning: trial 27001: trimmed to frames 10 to 124 of 1 to 124, as snout_tip is "
        "untracked in the top view up to frame 7" in " ".join(result.stderr.split())
    )
    table = {row[0]: row for row in _rows(tmp_path / "k" / "trials.csv")}
    header = _rows(tmp_path / "k" / "trials.csv")[0]
    assert table["27001"][header.index("first_frame")] == "10"
    assert table["27001"][header.index("trimmed")].startswith("trimmed to frames 10 to 124")


def test_a_point_the_side_view_lost_keeps_its_frames(clean, tmp_path):
    # The top view places it at the depth the other points give: nothing is trimmed.
    data = _copy(clean, tmp_path)
    _lose(data["sheet"].parent / "trial1_side.csv", 0, range(0, 7))
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 0, result.output
    assert "warning" not in result.stderr
    table = {row[0]: row for row in _rows(tmp_path / "k" / "trials.csv")}
    header = _rows(tmp_path / "k" / "trials.csv")[0]
    assert table["27001"][header.index("first_frame")] == "1"
    assert table["27001"][header.index("depth_estimated")] == "3"


def _failed_alone(result, out, video, reason):
    """The run exited 3: ``video`` failed for ``reason``, the other trial was written."""
    assert result.exit_code == 3, result.output
    message = " ".join(result.stderr.split())
    assert f"trial {video} could not be analysed and is left out of the results" in message
    assert reason in message
    assert "1 of 2 trials could not be analysed" in message and "exit status 3" in message
    status = {row[0]: row[3] for row in _rows(out / "trials.csv")}
    assert status[video].startswith("failed: ") and reason in " ".join(status[video].split())
    assert [v for v, s in status.items() if s == "analysed"] == ["27002"]
    page = " ".join((out / "summary.html").read_text().split())
    assert "Warning: 1 of the sheet" in page and "are left out of the target" in page
    assert "failed: " in page and "rejected: could not" not in page
    assert target_from_csv(out / "target.csv").amplitude_rad.size == 8


def test_a_view_shorter_than_the_sheet_is_named(dlc, tmp_path):
    data = _copy(dlc, tmp_path)
    path = data["sheet"].parent / "trial1_side.csv"
    path.write_text("\n".join(path.read_text().splitlines()[:-20]) + "\n")
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    _failed_alone(
        result,
        tmp_path / "k",
        "27001",
        "the side view's file trial1_side.csv holds frames 1 to 188, which do not cover the "
        "sheet's start_frame 1 to end_frame 208",
    )


def test_views_exchanged_in_the_sheet_are_refused(dlc, tmp_path):
    data = _copy(dlc, tmp_path)
    sheet = data["sheet"]
    text = sheet.read_text().replace("_top.csv", "_TMP.csv").replace("_side.csv", "_top.csv")
    sheet.write_text(text.replace("_TMP.csv", "_side.csv"))
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 2
    assert "none of the 2 trials could be analysed; trial 27001: the views look swapped" in (
        " ".join(result.stderr.split())
    )
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "k").exists()


def test_a_deeplabcut_file_in_the_tracks_column_is_refused(dlc, tmp_path):
    data = _copy(dlc, tmp_path)
    sheet = data["sheet"]
    sheet.write_text(
        sheet.read_text().replace(",,trial1_top.csv,trial1_side.csv,", ",trial1_top.csv,,,")
    )
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    _failed_alone(
        result,
        tmp_path / "k",
        "27001",
        "holds one view; name the top and side files in top_tracks and side_tracks",
    )


def test_a_distortion_table_smaller_than_the_image(dlc, tmp_path):
    data = _copy(dlc, tmp_path)
    table = data["sheet"].parent / "top_distortion.csv"
    lines = table.read_text().splitlines()
    keep = [ln for ln in lines[1:] if all(200 <= float(v) <= 800 for v in ln.split(",")[2:])]
    table.write_text("\n".join([lines[0], *keep]) + "\n")
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 2
    message = " ".join(result.stderr.split())
    assert "does not cover the 1024 x 1024 px image" in message  # the warning, from the TOML
    assert "tracked positions of the top view lie outside its distortion table" in message


def test_image_height_without_a_top_left_origin_is_refused(tmp_path):
    data = synthetic.write_trials(tmp_path / "long", frequencies=(4.0,), noise_px=0.05)
    result = kinematics(data, tmp_path / "k", "--image-height", "1024")
    assert result.exit_code == 2
    assert (
        "is read with a bottom-left origin (the long CSV's default), so image_height 1024.0 "
        "would flip nothing" in " ".join(result.stderr.split())
    )
    result = kinematics(data, tmp_path / "k", "--smoothing", "splines")
    assert result.exit_code == 2 and "smoothing must be harmonics, gcv, csaps" in result.stderr


def test_gcv_smoothing_from_the_command_line(dlc, tmp_path):
    result = kinematics(dlc, tmp_path / "k", "--image-height", "1024", "--smoothing", "gcv")
    assert result.exit_code == 0, result.output
    rows = _rows(tmp_path / "k" / "trials.csv")
    column = rows[0].index("smoothing")
    assert {row[column] for row in rows[1:] if row[3] == "analysed"} == {"gcv"}
    target = target_from_csv(tmp_path / "k" / "target.csv")
    np.testing.assert_allclose(target.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)
