"""The tracking pipeline: segmentation, gaps, the trial sheet, and recovery of known
kinematics from synthetic X-ray tracks seen through a known camera."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from chain import chain
from clirun import cli

from salamuscle.base.errors import InputError
from salamuscle.model.target import target_from_csv
from salamuscle.tracking import segmentation, signals, synthetic, trials
from salamuscle.tracking.pipeline import run_kinematics

TRUTH = synthetic.SyntheticSwim()


@pytest.mark.parametrize("curve", ["linear", "cubic"])
def test_segmentation_of_a_known_chain(curve):
    angles = np.array([0.1, -0.2, 0.15, 0.3, -0.1, 0.05, 0.2, -0.25])
    snout, spine, hip_l, hip_r = chain(angles)
    points, measured, reference = segmentation.segment_frame(
        snout, spine, hip_l, hip_r, curve=curve
    )
    assert reference == pytest.approx(4.5, rel=1e-3)
    tolerance = 1e-9 if curve == "linear" else 0.02  # a cubic rounds the corners
    np.testing.assert_allclose(measured, angles, atol=tolerance)
    np.testing.assert_allclose(points[0], snout)


def test_a_straight_body_has_no_joint_angles_and_16_vertebrae_fit_in_l():
    snout, spine, hip_l, hip_r = chain(np.zeros(8))
    seg = segmentation.segment(snout[None], spine[None], hip_l[None], hip_r[None], 16, 16)
    np.testing.assert_allclose(seg.angles, 0.0, atol=1e-12)
    assert seg.segment_length[0] == pytest.approx(4.5 / 16)


def test_segmentation_refuses_a_short_spine_and_no_hip_crossing():
    snout, spine, hip_l, hip_r = chain(np.zeros(8), extra=0)
    with pytest.raises(InputError, match="track further down the tail"):
        segmentation.segment_frame(snout, spine[:20], hip_l, hip_r)
    with pytest.raises(InputError, match="never crosses"):
        far = hip_l + np.array([20.0, 0.0])
        segmentation.segment_frame(snout, spine, far, far + np.array([0.0, 1.0]))


def test_short_gaps_are_filled_and_long_or_edge_gaps_are_left_missing():
    # A point on a parabola: the cubic through the tracked frames fills it exactly.
    frames = np.arange(12.0)
    values = np.stack([frames, 0.1 * frames**2], axis=1)[:, None, :].repeat(2, axis=1)
    values[3:5, 1] = np.nan
    video = 100 + 4 * np.arange(12)  # every 4th video frame from 100
    filled, where = signals.fill_short_gaps(values, max_gap=2, frames=video)
    np.testing.assert_allclose(filled[:, 1, 1], 0.1 * frames**2, atol=1e-9)
    assert where.sum() == 2 and where[3:5, 1].all()
    # Longer than max_gap, or at an edge (it would extrapolate): left missing.
    values[3:7, 1] = np.nan
    values[:2, 0] = np.nan
    filled, where = signals.fill_short_gaps(values, max_gap=3, frames=video)
    assert np.isnan(filled[3:7, 1]).all() and np.isnan(filled[:2, 0]).all()
    assert not where.any()


def test_edge_trim_keeps_the_first_to_the_last_complete_frame():
    tracked = np.ones((10, 3), dtype=bool)
    tracked[:2, 1] = False
    tracked[2, 2] = False  # the next frame lacks another point: it is cut too
    tracked[-3:, 0] = False
    tracked[5, 1] = False  # inside: a gap to fill, not an edge
    assert signals.edge_trim(tracked) == (3, 7)
    assert signals.edge_trim(np.ones((4, 2), dtype=bool)) == (0, 4)
    assert signals.edge_trim(np.zeros((4, 2), dtype=bool)) == (0, 0)


def test_trial_sheet_rejects_with_reasons(tmp_path):
    sheet = tmp_path / "s.csv"
    header = "video,kind,animal,start_frame,step_frame,end_frame,cycles,top,side,comments,tracks"
    sheet.write_text(
        header + "\n28011,swim,1,120,8,440,2,OK,OK,,a.csv\n28013,fall-swim,1,,,,,,,,\n"
        "28003,swim,1,100,8,300,1,OK,bad,something strange,b.csv\n"
    )
    entries = trials.read_trial_sheet(sheet)
    assert [e.rejected for e in entries] == [
        None,
        "not tracked (blank frames)",
        "side view marked 'bad', not OK",
    ]
    assert entries[0].tracks == tmp_path / "a.csv"
    sheet.write_text(header.replace(",tracks", "") + "\n")
    with pytest.raises(InputError, match="lacks the column"):
        trials.read_trial_sheet(sheet)
    sheet.write_text(header + "\n1,swim,1,x,8,440,2,OK,OK,,a.csv\n")
    with pytest.raises(InputError, match="line 2: start_frame is 'x'"):
        trials.read_trial_sheet(sheet)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synthetic")
    # 0.05 px of tracking noise at 25-29 px/cm, 0.02 mm: the (max-min)/2 amplitudes the
    # thesis uses grow with noise (docs/tracking.md has the table), sine fits do not.
    return synthetic.write_trials(folder, noise_px=0.05, missing=0.03, seed=1)


def test_the_pipeline_recovers_known_kinematics(dataset, tmp_path):
    result = run_kinematics(
        dataset["sheet"], dataset["calibration"], dataset["point_map"], tmp_path / "out"
    )
    s = result.summary
    np.testing.assert_allclose(s.amplitude_median, TRUTH.amplitude_rad, rtol=0.05)
    np.testing.assert_allclose(s.lag_median, TRUTH.phase_lag_rad, atol=0.05)
    for trial, f in zip(result.trials, (3.0, 4.0, 5.0), strict=True):
        assert trial.frequency_hz == pytest.approx(f, rel=0.01)
        stride = TRUTH.speed_cm_per_s / TRUTH.frequency
        assert trial.speed_cm_per_s == pytest.approx(stride * f, rel=0.05)
        assert trial.reference_cm == pytest.approx(TRUTH.reference_cm, rel=0.01)
        assert trial.interpolated > 0  # the missing frames were filled
    # Speed grows with frequency at a fixed stride: the correlation is clear.
    assert s.correlations[0].r > 0.99
    # The animal's 16-vertebra segmentation sees smaller angles (thesis: 0.32; the
    # segment-length ratio 4.5/16 = 0.28 bounds it for a body bending between joints).
    assert 0.2 < s.segmentation_ratio < 0.45
    target = target_from_csv(tmp_path / "out" / "target.csv")
    np.testing.assert_allclose(target.amplitude_rad, s.amplitude_median, rtol=1e-5)
    assert np.all(target.amplitude_sd_rad[1:] > 0)
    table = (tmp_path / "out" / "trials.csv").read_text()
    assert "rejected: not tracked (blank frames)" in table
    for name in ("summary.html", "figures/median_amplitude.png", "figures/segmentation.png"):
        assert (tmp_path / "out" / name).stat().st_size > 1000


def test_the_default_smoothing_holds_amplitudes_to_5_percent_at_0_2_px(tmp_path):
    # With csaps' automatic p the (max-min)/2 amplitudes of these tracks come out 6-11 %
    # too large (docs/tracking.md); the periodic fit with harmonics chosen by GCV does not.
    data = synthetic.write_trials(tmp_path / "noisy", noise_px=0.2, missing=0.03, seed=2)
    result = run_kinematics(data["sheet"], data["calibration"], data["point_map"], tmp_path / "o")
    s = result.summary
    assert result.trials[0].smoothing == signals.DEFAULT_SMOOTHING == "harmonics"
    np.testing.assert_allclose(s.amplitude_median, TRUTH.amplitude_rad, rtol=0.05)
    np.testing.assert_allclose(s.sinefit_amplitude_median, TRUTH.amplitude_rad, rtol=0.05)
    np.testing.assert_allclose(s.lag_median, TRUTH.phase_lag_rad, atol=0.05)
    # The sine-fit amplitudes are written out: a target of their own and a column per joint.
    fitted = target_from_csv(tmp_path / "o" / "target_sinefit.csv")
    np.testing.assert_allclose(fitted.amplitude_rad, s.sinefit_amplitude_median, rtol=1e-5)
    with open(tmp_path / "o" / "trials.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "analysed"]
    column = np.median([float(r["sinefit_amplitude_1_rad"]) for r in rows])
    assert column == pytest.approx(s.sinefit_amplitude_median[0], rel=1e-5)
    assert {r["smoothing"] for r in rows} == {"harmonics"}


def _cli(dataset, out, *extra):
    """`salamuscle kinematics` in-process (tests/clirun.py)."""
    return cli(
        "kinematics",
        dataset["sheet"],
        "--calibration",
        dataset["calibration"],
        "--point-map",
        dataset["point_map"],
        "--out",
        out,
        *extra,
    )


def test_kinematics_command_writes_a_target_the_fit_reads(dataset, tmp_path):
    result = _cli(dataset, tmp_path / "k")
    assert result.returncode == 0, result.stderr
    assert "trial 3/3" in result.stdout and "left out: not tracked" in result.stdout
    # The fit, as a user runs it, in a real subprocess.
    fit = subprocess.run(
        [
            sys.executable,
            "-m",
            "salamuscle",
            "fit",
            "--target",
            str(tmp_path / "k" / "target.csv"),
            "--population",
            "8",
            "--iterations",
            "1",
            "--duration",
            "6",
            "--store",
            str(tmp_path / "s.sqlite"),
        ],
        capture_output=True,
        text=True,
    )
    assert fit.returncode == 0, fit.stderr


def _broken(dataset, tmp_path, what):
    """A copy of the data set with one thing wrong."""
    import shutil

    folder = tmp_path / "broken"
    shutil.copytree(dataset["sheet"].parent, folder)
    if what == "header":
        path = folder / "trial1.csv"
        path.write_text(path.read_text().replace("frame,view,point,x,y", "frame,camera,point,x,y"))
    elif what == "point":
        path = folder / "point_map.csv"
        path.write_text(path.read_text() + "pt999,spine_50\n")
    elif what == "short":
        path = folder / "trials.csv"
        lines = path.read_text().splitlines()
        cells = lines[1].split(",")
        cells[5] = str(int(cells[3]) + 60)  # 60 frames at 250 fps: 0.7 of a 3 Hz cycle
        lines[1] = ",".join(cells)
        path.write_text("\n".join(lines) + "\n")
    elif what == "scale":
        path = folder / "calibration.toml"
        path.write_text(
            path.read_text().replace("near_scale_px_per_cm = 29.0", "near_scale_px_per_cm = -29.0")
        )
    return {k: folder / v.name for k, v in dataset.items()}


@pytest.mark.parametrize(
    ("what", "message"),
    [
        ("point", "pt999"),
        ("scale", "[top]: near_scale_px_per_cm must be > 0 px/cm, got -29."),
    ],
)
def test_bad_input_stops_with_one_sentence_and_writes_nothing(dataset, tmp_path, what, message):
    broken = _broken(dataset, tmp_path, what)
    out = tmp_path / "out"
    result = _cli(broken, out)
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("what", "message"),
    [
        ("header", "cannot tell the format of"),
        ("short", "less than one cycle"),
    ],
)
def test_one_bad_trial_is_left_out_and_the_others_are_written(dataset, tmp_path, what, message):
    # Before issue 26 one such trial stopped the run (exit 2) and nothing was written.
    broken = _broken(dataset, tmp_path, what)
    out = tmp_path / "out"
    result = _cli(broken, out)
    assert result.returncode == 3, result.stdout + result.stderr
    stderr = " ".join(result.stderr.split())
    assert "trial 27001 could not be analysed and is left out of the results" in stderr
    assert message in stderr and "Traceback" not in stderr
    with open(out / "trials.csv", newline="") as f:
        status = {row["video"]: row["status"] for row in csv.DictReader(f)}
    assert status["27001"].startswith("failed: ") and message in status["27001"]
    assert status["27002"] == status["27003"] == "analysed"
    assert "could not be analysed" in (out / "summary.html").read_text()
    assert "over 2 trials" in result.stdout
