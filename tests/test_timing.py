"""The timing of activation against body curvature (issue 15, "For a swim"): phases, waves
and the lengthening/shortening call against synthetic signals whose answer is known, the
published table, and one swim whose metrics.json must equal the Python analysis."""

import json
import math

import numpy as np
import pytest

import salamuscle
from salamuscle import analysis, reference
from salamuscle.model import morphology
from salamuscle.model.emg import LEFT, RIGHT
from salamuscle.swim import prepare_swim, run_swim

F = 1.0  # Hz
THRESHOLD = 0.05
# A half-sine burst of duty D rises through 5 % of its peak D asin(0.05)/pi cycles after it
# starts and falls through it as long before it ends.
EDGE = math.asin(THRESHOLD) / math.pi


def _known_wave(positions, curvature_cycles_per_bl, emg_cycles_per_bl, emg_start, duty, dt=2e-3):
    """Left muscle length l = 0.1 + 0.01 cos(2 pi (f t - k x)): longest at f t = k x, the
    joint angle theta = -0.2 cos(...) bent furthest away from the left muscle (to the right)
    at the same instant, the right muscle in antiphase. Half-sine bursts of the left
    muscles start at f t = k_e x + emg_start, the right ones half a cycle later."""
    t = np.arange(5.0, 10.0, dt)
    x = np.asarray(positions, dtype=float)
    longest = curvature_cycles_per_bl * x
    wave = np.cos(2 * np.pi * (F * t[:, None] - longest))
    length = np.stack([0.1 + 0.01 * wave, 0.1 - 0.01 * wave], axis=-1)
    theta = -0.2 * wave
    onset = emg_cycles_per_bl * x + emg_start
    u = np.zeros_like(length)
    for side, delay in ((LEFT, 0.0), (RIGHT, 0.5)):
        s = np.mod(F * t[:, None] - onset - delay, 1.0)
        u[:, :, side] = np.where(s < duty, 0.8 * np.sin(np.pi * np.minimum(s, duty) / duty), 0.0)
    return t, length, u, theta, longest, onset


POSITIONS = 0.086 * np.arange(1, 9)  # the salamander robot's joints (BL)
K_BEND, K_EMG, DUTY = 1 / 0.7, 1.0, 0.3  # bending wave 0.7 BL/cycle, EMG wave 1 BL/cycle
# Chosen so that no detected onset lies within 0.018 cycle of the longest instant.
START = 0.1659 - EDGE * DUTY


@pytest.fixture(scope="module")
def known():
    t, length, u, theta, longest, onset = _known_wave(POSITIONS, K_BEND, K_EMG, START, DUTY)
    timing = analysis.activation_timing(t, length, u, theta, POSITIONS, F)
    return timing, longest, onset


def test_onset_and_offset_after_the_longest_length_and_the_angle_maximum(known):
    timing, longest, onset = known
    detected_on = onset + EDGE * DUTY
    detected_off = onset + DUTY * (1 - EDGE)
    expected_on = analysis.wrap_cycles(detected_on - longest)
    np.testing.assert_allclose(timing.onset_phase, expected_on, atol=1e-4)
    np.testing.assert_allclose(
        timing.offset_phase, expected_on + detected_off - detected_on, atol=1e-4
    )
    # The rigid geometry: the joint is bent furthest away from the muscle when it is longest.
    np.testing.assert_allclose(timing.onset_after_angle_max, expected_on, atol=1e-4)
    np.testing.assert_allclose(timing.offset_after_angle_max, timing.offset_phase, atol=1e-4)
    np.testing.assert_allclose(timing.shortest_phase, 0.5, atol=1e-4)
    assert np.all((timing.onset_phase > -0.5) & (timing.onset_phase <= 0.5))
    assert np.all(timing.offset_phase >= timing.onset_phase)


def test_onsets_before_the_longest_length_fall_during_lengthening(known):
    timing, longest, onset = known
    before_longest = analysis.wrap_cycles(onset + EDGE * DUTY - longest) < 0
    assert before_longest[-4:].all() and not before_longest[:4].any()  # the animal's pattern
    np.testing.assert_array_equal(timing.onset_lengthening_fraction, before_longest.astype(float))
    np.testing.assert_array_equal(timing.onset_during_lengthening, before_longest)


def test_wave_speeds_in_body_lengths_per_cycle(known):
    timing = known[0]
    assert timing.emg_wave_speed_bl_per_cycle == pytest.approx(1 / K_EMG, rel=1e-4)
    assert timing.curvature_wave_speed_bl_per_cycle == pytest.approx(1 / K_BEND, rel=1e-4)
    assert timing.wave_speed_ratio == pytest.approx(K_BEND / K_EMG, rel=2e-4)
    # The phases are those of the events, unwrapped along the body from the first joint.
    np.testing.assert_allclose(np.diff(timing.emg_phase), K_EMG * np.diff(POSITIONS), atol=1e-4)
    np.testing.assert_allclose(
        np.diff(timing.angle_max_phase), K_BEND * np.diff(POSITIONS), atol=1e-4
    )


def test_the_waves_are_unwrapped_over_more_than_one_cycle():
    """Twenty joints over 2 BL: the bending wave spans 2.9 cycles, the EMG wave 2."""
    positions = np.linspace(0.1, 2.1, 20)
    t, length, u, theta, *_ = _known_wave(positions, 1 / 0.7, 1.0, 0.1, 0.3, dt=5e-3)
    timing = analysis.activation_timing(t, length, u, theta, positions, F)
    assert timing.emg_wave_speed_bl_per_cycle == pytest.approx(1.0, rel=1e-3)
    assert timing.curvature_wave_speed_bl_per_cycle == pytest.approx(0.7, rel=1e-3)
    assert timing.angle_max_phase[-1] - timing.angle_max_phase[0] == pytest.approx(
        2 / 0.7, rel=1e-3
    )


def test_the_right_muscles_refer_to_their_own_length_and_bend():
    t, length, u, theta, longest, _ = _known_wave(POSITIONS, K_BEND, K_EMG, START, DUTY)
    right = analysis.activation_timing(t, length, u, theta, POSITIONS, F, side=RIGHT)
    left = analysis.activation_timing(t, length, u, theta, POSITIONS, F, side=LEFT)
    # Both the right muscle's length and its burst run half a cycle behind the left's.
    np.testing.assert_allclose(right.onset_phase, left.onset_phase, atol=1e-4)
    np.testing.assert_allclose(right.onset_after_angle_max, left.onset_after_angle_max, atol=1e-4)
    # Its angle maximum is the bend to the left, theta's maximum, half a cycle after the left's.
    np.testing.assert_allclose(
        analysis.wrap_cycles(F * (right.angle_max - 5.0) - longest - 0.5), 0.0, atol=1e-4
    )
    assert right.side_name == "right" and right.metrics()["timing_side"] == "right"


def test_body_wave_unwraps_and_skips_a_joint_without_a_burst():
    positions = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    phase = np.mod(0.45 + 2.5 * positions, 1.0)  # 0.4 BL/cycle, seen modulo one cycle
    phase[2] = np.nan
    unwrapped, speed = analysis.body_wave(positions, phase)
    assert speed == pytest.approx(0.4)
    np.testing.assert_allclose(unwrapped[[0, 1, 3, 4]], 0.7 + 2.5 * (positions[[0, 1, 3, 4]] - 0.1))
    assert math.isnan(unwrapped[2])
    assert math.isnan(analysis.body_wave(positions, np.full(5, np.nan))[1])
    # A standing wave does not travel: no speed.
    assert math.isnan(analysis.body_wave(positions, np.zeros(5))[1])


def test_the_published_phases_are_the_abstract_converted_to_cycles_after_the_longest_length():
    table = reference.published_emg_timing()
    assert "Wardle and Videler 1993" in table.reference[0]
    assert len(table.species) == len(table.conversion) == table.position_bl.size == 4
    # Wardle and Videler give strain phases with 0 deg at the resting length while
    # lengthening; the longest length of a sinusoidal strain comes 90 deg later.
    for degrees, position in ((30.0, 0.40), (350.0, 0.65)):
        rows = table.position_bl == position
        expected = analysis.wrap_cycles((degrees - 90.0) / 360.0)
        np.testing.assert_allclose(table.onset_after_longest_cycles[rows], expected, atol=1e-4)
    durations = table.offset_after_longest_cycles - table.onset_after_longest_cycles
    np.testing.assert_allclose(np.sort(durations), [0.25, 0.27, 0.41, 0.47], atol=1e-4)
    assert "docs/timing.md" in table.source


def test_a_swims_metrics_json_is_the_python_analysis(tmp_path):
    """One source of truth: the timing keys metrics.json holds are those the Python API
    computes from its own simulation of the same swim; the report shows them."""
    robot = morphology.preset("salamander")
    setup = prepare_swim(robot, duration=3.0, transient=1.0, animation=False)
    run_swim(setup, tmp_path / "swim")
    written = json.loads((tmp_path / "swim" / "metrics.json").read_text())

    traj = salamuscle.simulate(
        robot, setup.params, setup.stimulation, setup.duration, setup.dt, water=setup.water
    )
    timing = analysis.analyse(traj, target=setup.target, transient=setup.transient)[0].timing
    expected = timing.metrics()
    assert len(expected) == 11
    for key, value in expected.items():
        if isinstance(value, str):
            assert written[key] == value, key
        else:
            assert written[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    # The EMG wave is the input's: the reconstructed EMG lags one cycle per BL (the 5 %
    # threshold delays each onset by a little under 0.02 duty cycle, which varies along the body).
    assert written["emg_wave_speed_bl_per_cycle"] == pytest.approx(1.0, abs=0.02)
    assert written["timing_side"] == "left"
    page = (tmp_path / "swim" / "report.html").read_text()
    assert "<h2>Timing</h2>" in page and "Wardle and Videler 1993" in page


def test_a_cycle_with_two_runs_is_timed_by_its_main_burst_from_its_own_peak():
    """Issue 24: with a small run before the main burst (as an inverse gives), the onset was
    the small run's (the first crossing of 5 % of the window's peak): +0.38 cycle read for a
    main burst at +0.08. Now the cycle's main burst counts, measured from its own peak."""
    t, length, _, theta, longest, _ = _known_wave(POSITIONS, K_BEND, K_EMG, START, DUTY)
    main_start, small_start, small_duty = 0.40, 0.05, 0.12
    u = np.zeros_like(length)
    for start, duty, peak in ((small_start, small_duty, 0.25), (main_start, DUTY, 0.9)):
        s = np.mod(F * t[:, None] - start, 1.0)
        burst = np.where(s < duty, peak * np.sin(np.pi * np.minimum(s, duty) / duty), 0.0)
        u[:, :, LEFT] = np.maximum(u[:, :, LEFT], burst)
    timing = analysis.activation_timing(t, length, u, theta, POSITIONS, F)
    expected_on = analysis.wrap_cycles(main_start + EDGE * DUTY - longest)
    np.testing.assert_allclose(timing.onset_phase, expected_on, atol=2e-3)
    burst = DUTY * (1 - 2 * EDGE)  # its own 5 % edges, not the small run's end
    np.testing.assert_allclose(timing.offset_phase - timing.onset_phase, burst, atol=2e-3)
