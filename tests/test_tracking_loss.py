"""Tracks as they come (issue 26): points lost at random, a point lost for a whole trial,
one unreadable trial among several. Truth: the synthetic swimmer's own joint angles and
speeds (`synthetic.SyntheticSwim`), never an earlier output of the pipeline."""

import csv

import numpy as np
import pytest
from clirun import cli

from salamuscle.base.errors import InputError
from salamuscle.tracking import synthetic
from salamuscle.tracking.pipeline import run_kinematics

TRUTH = synthetic.SyntheticSwim()


def _run(data, out, **options):
    return run_kinematics(data["sheet"], data["calibration"], data["point_map"], out, **options)


def _status(out):
    with open(out / "trials.csv", newline="") as f:
        return {row["video"]: row for row in csv.DictReader(f)}


@pytest.mark.parametrize("lost", [0.1, 0.3])
def test_points_lost_at_random_recover_the_known_kinematics(tmp_path, lost):
    # Each point of each view lost at random, the trials' first and last frames included,
    # as a tracker drops its low-likelihood points. Before issue 26: at 10 % "point
    # 'hip_right' is missing for 4 tracked frames in a row" (exit 2), at 20 % and more no
    # frame had every point and no trial could be analysed.
    data = synthetic.write_trials(
        tmp_path / "d", noise_px=0.05, missing=lost, seed=11, lose_edges=True
    )
    warned = []
    result = _run(data, tmp_path / "out", warn=warned.append)
    assert result.complete
    s = result.summary
    np.testing.assert_allclose(s.amplitude_median, TRUTH.amplitude_rad, rtol=0.05)
    np.testing.assert_allclose(s.lag_median, TRUTH.phase_lag_rad, atol=0.05)
    stride = TRUTH.speed_cm_per_s / TRUTH.frequency
    for trial, f in zip(result.trials, (3.0, 4.0, 5.0), strict=True):
        assert trial.frequency_hz == pytest.approx(f, rel=0.01)
        assert trial.speed_cm_per_s == pytest.approx(stride * f, rel=0.05)
        assert trial.reference_cm == pytest.approx(TRUTH.reference_cm, rel=0.01)
        # The three ways a lost position is dealt with all happened.
        assert trial.interpolated > 0 and trial.depth_estimated > 0
    if lost == 0.3:
        assert sum(t.spine_points_dropped for t in result.trials) > 0
    table = _status(tmp_path / "out")
    assert {table[v]["status"] for v in ("27001", "27002", "27003")} == {"analysed"}


def _blank(path, label, frames=None):
    """The long CSV at ``path`` with ``label``'s positions emptied (in ``frames``, or all)."""
    lines = path.read_text().splitlines()
    out = [lines[0]]
    for line in lines[1:]:
        frame, view, point, *_ = line.split(",")
        if point == label and (frames is None or int(frame) in frames):
            line = f"{frame},{view},{point},,"
        out.append(line)
    path.write_text("\n".join(out) + "\n")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("whole")
    return synthetic.write_trials(folder, noise_px=0.05, missing=0.03, seed=5)


def _copy(dataset, tmp_path):
    import shutil

    folder = tmp_path / "copy"
    shutil.copytree(dataset["sheet"].parent, folder)
    return {k: folder / v.name for k, v in dataset.items()}


def test_a_point_lost_for_a_whole_trial(dataset, tmp_path):
    # Roles: pt1 snout_tip, pt2 hip_left, pt3 hip_right, pt(3 + k) spine_k.
    data = _copy(dataset, tmp_path)
    folder = data["sheet"].parent
    # spine_11, never tracked in trial 27002. (The synthetic chain bends only at its joints:
    # a point on a joint, spine_10 say, lost for a whole trial changes that joint's
    # amplitude by about 20 %; docs/tracking.md.)
    _blank(folder / "trial2.csv", "pt14")
    _blank(folder / "trial3.csv", "pt2")  # hip_left, never tracked in trial 27003
    warned = []
    result = _run(data, tmp_path / "out", warn=warned.append)
    # A spine point the segmentation can do without: the trial is processed without it.
    assert "trial 27002: spine_11 is tracked in no frame (in the top view); the spine curves" in (
        " ".join(warned)
    )
    trial = {t.name: t for t in result.trials}["27002"]
    assert trial.spine_points_dropped >= trial.frames.size
    np.testing.assert_allclose(trial.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)
    # A hip places the reference length: the trial is reported and skipped.
    assert set(result.failed) == {"27003"}
    assert result.failed["27003"].startswith("hip_left is not tracked in the top view in any")
    assert any(w.startswith("trial 27003 could not be analysed") for w in warned)
    assert result.summary.n_trials == 2
    table = _status(tmp_path / "out")
    assert table["27003"]["status"] == f"failed: {result.failed['27003']}"
    assert table["27002"]["status"] == "analysed"
    assert int(table["27002"]["spine_points_dropped"]) == trial.spine_points_dropped


def test_a_run_with_one_unreadable_trial_writes_the_others_and_says_so(dataset, tmp_path):
    data = _copy(dataset, tmp_path)
    (data["sheet"].parent / "trial2.csv").write_bytes(b"\x00\xff\xfe garbage")
    warned = []
    result = _run(data, tmp_path / "out", warn=warned.append)
    assert not result.complete and set(result.failed) == {"27002"}
    assert "is not UTF-8 text" in result.failed["27002"]
    assert [t.name for t in result.trials] == ["27001", "27003"]
    assert any("trial 27002 could not be analysed" in w for w in warned)
    assert (tmp_path / "out" / "target.csv").exists()
    page = (tmp_path / "out" / "summary.html").read_text()
    assert "27002" in page and "could not be analysed" in page
    # The command line tells a script: 3, done but not every trial (0 would say all).
    run = cli(
        "kinematics",
        data["sheet"],
        "--calibration",
        data["calibration"],
        "--point-map",
        data["point_map"],
        "--out",
        tmp_path / "cli",
    )
    assert run.returncode == 3, run.stderr
    assert "1 of 3 trials could not be analysed (27002)" in " ".join(run.stderr.split())


def test_a_run_where_no_trial_can_be_analysed_is_one_sentence_and_writes_nothing(dataset, tmp_path):
    data = _copy(dataset, tmp_path)
    for k in (1, 2, 3):
        (data["sheet"].parent / f"trial{k}.csv").write_bytes(b"\x00\xff")
    with pytest.raises(InputError, match=r"none of the 3 trials could be analysed; trial 27001"):
        _run(data, tmp_path / "out")
    assert not (tmp_path / "out").exists()
