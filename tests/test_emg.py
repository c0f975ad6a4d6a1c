"""Stimulation: reconstructed bursts against their definition, recorded EMG from CSV."""

import numpy as np
import pytest

from salamuscle import InputError, reference
from salamuscle.model import emg, morphology

ROBOT = morphology.preset("salamander")


def _burst_windows(signal, dt):
    """(start times, durations) of the intervals where ``signal`` > 0."""
    on = np.concatenate([[0], (signal > 0).astype(int), [0]])
    starts = np.flatnonzero(np.diff(on) == 1)
    ends = np.flatnonzero(np.diff(on) == -1)
    return starts * dt, (ends - starts) * dt


def test_bursts_are_half_sines_of_amplitude_0_8_lasting_the_duty_cycle():
    pattern = emg.ReconstructedEMG.for_robot(ROBOT, frequency=1.0)
    dt = 1e-4
    s = pattern.sample(3.0, dt)
    for j in range(ROBOT.n_joints):
        right = s.u[:, j, emg.RIGHT]
        assert right.max() == pytest.approx(0.8, abs=1e-6)
        _, durations = _burst_windows(right[10000:20000], dt)  # one full cycle, 1..2 s
        assert durations[0] == pytest.approx(pattern.duty_cycles[j], abs=2 * dt)
    # Half-sine: a quarter into the burst the value is 0.8 sin(pi/4).
    j, onset = 0, pattern.onset_cycles[0, emg.RIGHT]
    t = onset + pattern.duty_cycles[0] / 4
    assert pattern.at([t])[0, j, emg.RIGHT] == pytest.approx(0.8 * np.sin(np.pi / 4))


def test_duty_cycles_interpolate_delvolve_at_the_joints():
    pattern = emg.ReconstructedEMG.for_robot(ROBOT)
    positions_svl, means = reference.delvolve_duty_cycles().mean_by_position()
    positions_bl = positions_svl * 0.479638009
    # Joint 1 (0.086 BL) lies before the first measurement (0.12 BL): held constant.
    assert pattern.duty_cycles[0] == pytest.approx(means[0])
    # Joint 4 at 4*0.095/1.105 BL, between 0.74 and 0.76 SVL.
    x = 4 * 0.095 / 1.105
    lo = np.searchsorted(positions_bl, x) - 1
    frac = (x - positions_bl[lo]) / (positions_bl[lo + 1] - positions_bl[lo])
    assert pattern.duty_cycles[3] == pytest.approx(means[lo] + frac * (means[lo + 1] - means[lo]))


def test_left_fires_half_a_cycle_after_right_and_time_lag_shifts_everything():
    f = 0.8
    base = emg.ReconstructedEMG.for_robot(ROBOT, frequency=f)
    t = np.linspace(0, 5, 2001)
    u = base.at(t)
    np.testing.assert_allclose(base.at(t + 0.5 / f)[:, :, emg.LEFT], u[:, :, emg.RIGHT], atol=1e-9)
    # Sampled with a lag, each burst starts 0.3 s later: right muscle 1 at 0.3 s, not 0.
    lagged = base.sample(5.0, 0.0025, time_lag=0.3)
    step = round(0.3 / 0.0025)
    np.testing.assert_allclose(lagged.u[step:], base.sample(5.0, 0.0025).u[:-step], atol=1e-9)
    first = np.flatnonzero(lagged.u[:, 0, emg.RIGHT] > 0)[0]
    assert lagged.time[first - 1] == pytest.approx(0.3)


def test_default_lag_is_one_cycle_per_body_length():
    pattern = emg.ReconstructedEMG.for_robot(ROBOT)
    onsets = pattern.onset_cycles[:, emg.RIGHT]
    np.testing.assert_allclose(np.diff(onsets), 0.095 / 1.105)
    assert "assumption" in pattern.phase_lag.source


def test_frequency_scales_time():
    slow = emg.ReconstructedEMG.for_robot(ROBOT, frequency=0.5)
    fast = emg.ReconstructedEMG.for_robot(ROBOT, frequency=1.0)
    t = np.linspace(0, 2, 501)
    np.testing.assert_allclose(slow.at(2 * t), fast.at(t), atol=1e-12)


def test_user_phase_lag_table(tmp_path):
    table = tmp_path / "lags.csv"
    table.write_text("# measured\nposition_bl,lag_cycles\n0.0,0.0\n0.5,0.25\n1.0,0.75\n")
    lag = emg.phase_lag_profile_from_csv(table)
    pattern = emg.ReconstructedEMG([0.25, 0.75], phase_lag=lag)
    np.testing.assert_allclose(pattern.onset_cycles[:, emg.RIGHT], [0.0, 0.5 - 0.125])


def test_any_robot():
    pattern = emg.ReconstructedEMG.for_robot(morphology.preset("realistic-30"), frequency=1.2)
    assert pattern.sample(1.0, 0.01).u.shape == (101, 29, 2)


def _write_recording(path, rows, header=None):
    header = header or "time,left_1,right_1,left_2,right_2"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def test_recorded_emg_resampled_by_linear_interpolation(tmp_path):
    path = _write_recording(
        tmp_path / "rec.csv", ["0.0,0.0,1.0,0.2,0.0", "0.1,1.0,0.0,0.4,0.5", "0.2,0.0,0.5,0.6,1.0"]
    )
    rec = emg.RecordedEMG.from_csv(path)
    assert rec.n_joints == 2
    s = rec.resample(0.025)
    assert s.time.size == 9
    np.testing.assert_allclose(s.u[1, 0], [0.25, 0.75])
    np.testing.assert_allclose(s.u[:, 1, emg.LEFT], np.linspace(0.2, 0.6, 9))
    periodic = rec.resample(0.05, duration=0.4, periodic=True)
    np.testing.assert_allclose(periodic.u[6], rec.at([0.1])[0], atol=1e-12)
    with pytest.raises(InputError, match="periodic"):
        rec.resample(0.05, duration=0.4)


@pytest.mark.parametrize(
    ("rows", "header", "message"),
    [
        (["0.0,0.1,0.2,0.3", "0.1,0.1,0.2,0.3"], "time,left_1,right_1,left_2", "right_2"),
        (
            ["0.0,0.1,abc,0.3,0.4", "0.1,0.1,0.2,0.3,0.4"],
            None,
            "row 2, column 'right_1' holds 'abc'",
        ),
        (["0.0,0.1,0.2,0.3,0.4", "0.1,nan,0.2,0.3,0.4"], None, "row 3, column 'left_1' is 'nan'"),
        (["0.0,0.1,,0.3,0.4", "0.1,0.1,0.2,0.3,0.4"], None, "column 'right_1' is empty"),
        (["0.0,0.1,0.2,0.3,1.4", "0.1,0.1,0.2,0.3,0.4"], None, r"\[0, 1\]"),
        (["0.1,0.1,0.2,0.3,0.4", "0.0,0.1,0.2,0.3,0.4"], None, "increase"),
    ],
)
def test_bad_recordings_are_refused_with_one_sentence(tmp_path, rows, header, message):
    path = _write_recording(tmp_path / "bad.csv", rows, header)
    with pytest.raises(InputError, match=message):
        emg.RecordedEMG.from_csv(path, n_joints=2)


def test_recorded_emg_missing_time_column(tmp_path):
    path = _write_recording(tmp_path / "bad.csv", ["0.1,0.2"], "left_1,right_1")
    with pytest.raises(InputError, match="no column 'time'"):
        emg.RecordedEMG.from_csv(path)


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"frequency": 0.0}, "frequency"),
        ({"amplitude": 1.2}, "amplitude"),
    ],
)
def test_bad_pattern_options(options, field):
    with pytest.raises(InputError, match=field):
        emg.ReconstructedEMG.for_robot(ROBOT, **options)


@pytest.mark.parametrize("duty", [0.0, 1.0, 1.3])
def test_duty_cycle_outside_open_unit_interval_is_refused(duty):
    profile = emg.BodyProfile(np.array([0.0, 1.0]), np.array([0.3, duty]), "test duty")
    with pytest.raises(InputError, match="duty cycle"):
        emg.ReconstructedEMG([0.2, 1.0], duty_cycle=profile)
