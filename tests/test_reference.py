"""Loaded tables against numbers typed in by hand from the thesis."""

import numpy as np
import pytest

from salamuscle import reference


def test_target_kinematics_table_2_1():
    t = reference.target_kinematics()
    np.testing.assert_array_equal(t.joint, np.arange(1, 9))
    np.testing.assert_allclose(
        t.amplitude_max_rad, [0.085, 0.110, 0.171, 0.228, 0.260, 0.261, 0.392, 0.462]
    )
    np.testing.assert_allclose(
        t.amplitude_sinefit_rad, [0.073, 0.088, 0.141, 0.193, 0.201, 0.209, 0.335, 0.390]
    )
    assert np.isnan(t.phase_lag_rad[0])
    np.testing.assert_allclose(t.phase_lag_rad[1:], [0.91, 1.14, 0.81, 0.63, 0.64, 0.67, 0.79])
    assert "2.1" in t.source


def test_delvolve_tables_appendix_a4():
    d = reference.delvolve_duty_cycles()
    np.testing.assert_array_equal(d.cycle_classes_ms, [427, 473, 521])
    # 19 positions per table; the thesis leaves 4 cells blank in the first and 1 in the third.
    assert d.position_svl.size == 19 * 3 - 3 - 1
    row = (d.position_svl == 0.74) & (d.cycle_duration_ms == 473)
    assert d.burst_duration_ms[row] == [196]
    assert d.duty_cycle[row] == pytest.approx(0.414376321)
    assert not np.any((d.position_svl == 0.8) & (d.cycle_duration_ms == 521))


@pytest.mark.parametrize(
    ("position", "a2_mean"),
    # Thesis appendix A.2, "Duty_cycle_avg", at positions where its column is legible.
    [
        (0.25, 0.3547304177),
        (0.3, 0.3211400259),
        (0.46, 0.3016539343),
        (0.51, 0.2393850827),
        (0.8, 0.3854835595),
        (0.85, 0.2787122258),
        (1.0, 0.3743337971),
        (1.5, 0.2971234226),
    ],
)
def test_mean_duty_cycle_matches_appendix_a2(position, a2_mean):
    positions, means = reference.delvolve_duty_cycles().mean_by_position()
    assert means[positions == position][0] == pytest.approx(a2_mean, abs=1e-8)


def test_profiles_tables_4_1_to_4_4():
    np.testing.assert_allclose(
        reference.tail_spring_constants().value,
        [22.50, 8.22, 4.79, 2.76, 1.48, 0.88, 0.71, 0.77, 0.95, 1.12],
    )
    np.testing.assert_allclose(
        reference.width_profile().value, [0.800, 0.962, 0.995, 0.790, 0.487, 0.429, 0.384, 0.332]
    )
    np.testing.assert_allclose(
        reference.weight_profile().value, [0.902, 0.997, 0.946, 0.708, 0.417, 0.245, 0.134, 0.066]
    )
    widths = reference.shaped_widths()
    assert widths.segment == ("head", "1", "2", "3", "4", "5", "6", "7", "8")
    np.testing.assert_allclose(
        widths.width_m * 100, [7.9, 11.8, 13.7, 13.4, 9.5, 6.6, 5.8, 5.3, 4.2]
    )


def test_morphometrics():
    m = reference.morphometrics()
    assert m.svl_per_bl == pytest.approx(0.4796, abs=1e-4)
    assert m.width_per_bl == 0.13


def test_every_table_names_its_source():
    for table in (
        reference.target_kinematics(),
        reference.delvolve_duty_cycles(),
        reference.tail_spring_constants(),
        reference.width_profile(),
        reference.weight_profile(),
        reference.shaped_widths(),
        reference.morphometrics(),
    ):
        assert "thesis" in table.source


def test_cached_tables_are_read_only():
    with pytest.raises(ValueError):
        reference.target_kinematics().amplitude_max_rad[0] = 1.0
