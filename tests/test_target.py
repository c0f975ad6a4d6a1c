"""Target kinematics: the thesis table, CSV files and the desired angles."""

import numpy as np
import pytest

from salamuscle.errors import InputError
from salamuscle.target import Target, target_from_csv, thesis_target, write_target_csv


def test_thesis_target_follows_summed_lags():
    t = thesis_target()
    # At 2*pi*f*t = Phi_8 joint 8 crosses zero upwards; Phi_8 = sum of the lags = 5.59 rad.
    time = np.array([5.59 / (2 * np.pi)])
    theta = t.desired_angles(time)
    assert theta[0, 7] == pytest.approx(0.0, abs=1e-12)
    assert theta[0, 0] == pytest.approx(0.085 * np.sin(5.59))
    assert thesis_target("sinefit").amplitude_rad[0] == 0.073


def test_desired_angles_at_another_frequency_keep_the_phases():
    t = thesis_target()
    # Half a period at 0.5 Hz is 1 s: sin(pi - Phi_j) = sin(Phi_j).
    theta = t.desired_angles(np.array([1.0]), frequency=0.5)
    np.testing.assert_allclose(
        theta[0], t.amplitude_rad * np.sin(t.cumulative_phase_rad), atol=1e-15
    )


def test_csv_round_trip_with_spread(tmp_path):
    t = Target([0.1, 0.2, 0.3], [np.nan, 0.5, 0.6], [0.01, 0.02, 0.03], [np.nan, 0.1, 0.2])
    path = write_target_csv(t, tmp_path / "target.csv")
    back = target_from_csv(path)
    np.testing.assert_allclose(back.amplitude_rad, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(back.phase_lag_rad[1:], [0.5, 0.6])
    np.testing.assert_allclose(back.amplitude_sd_rad, [0.01, 0.02, 0.03])
    assert np.isnan(back.phase_lag_sd_rad[0])


def test_csv_without_spread_columns(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("# source: made up\njoint,amplitude_rad,phase_lag_rad\n1,0.1,\n2,0.2,0.7\n")
    t = target_from_csv(path)
    assert t.source == "made up"
    assert np.all(np.isnan(t.amplitude_sd_rad))
    np.testing.assert_allclose(t.cumulative_phase_rad, [0.0, 0.7])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("joint,amplitude_rad\n1,0.1\n", "lacks the column"),
        ("joint,amplitude_rad,phase_lag_rad,colour\n1,0.1,,red\n", "unknown column"),
        ("joint,amplitude_rad,phase_lag_rad\n1,abc,\n", "not a number"),
        ("joint,amplitude_rad,phase_lag_rad\n2,0.1,\n", "numbered 1, 2"),
        ("joint,amplitude_rad,phase_lag_rad\n1,-0.1,\n", "amplitude"),
        ("joint,amplitude_rad,phase_lag_rad\n1,0.1,\n2,0.1\n", "cells"),
    ],
)
def test_bad_csv_is_refused_with_a_sentence(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        target_from_csv(path)


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        target_from_csv(tmp_path / "none.csv")
