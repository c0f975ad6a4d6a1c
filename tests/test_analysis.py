"""Swimming analysis on synthetic signals with known answers, and on prescribed swimming."""

import math

import fake
import numpy as np
import pytest

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.model import morphology
from salamuscle.model.target import Target, thesis_target
from salamuscle.model.wave import JointWave
from salamuscle.simulate import simulate


def test_sine_fit_recovers_amplitude_frequency_phase_and_offset():
    rng = np.random.default_rng(1)
    t = np.arange(0, 5, 0.01)
    y = 0.3 * np.sin(2 * np.pi * 1.2 * t + 0.7) + 0.02 + rng.normal(0, 0.01, t.size)
    fit = analysis.sine_fit(t, y[:, None])
    assert fit.amplitude[0] == pytest.approx(0.3, rel=5e-3)
    assert fit.frequency[0] == pytest.approx(1.2, rel=1e-3)
    assert fit.offset[0] == pytest.approx(0.02, abs=2e-3)
    # The phase refers to t_ref: shift it back to t = 0.
    phase0 = analysis.wrap_angle(fit.phase[0] - 2 * np.pi * fit.frequency[0] * fit.t_ref)
    assert phase0 == pytest.approx(0.7, abs=0.02)


def test_sine_fit_of_a_flat_signal():
    t = np.arange(0, 2, 0.01)
    fit = analysis.sine_fit(t, np.full((t.size, 1), 0.1))
    assert fit.amplitude[0] == 0.0 and np.isnan(fit.phase[0])


def test_phase_lags_and_wave_speed_of_a_travelling_wave():
    f, lag, spacing = 1.0, 0.6, 0.1
    t = np.arange(5, 10, 0.01)
    pos = 0.2 + spacing * np.arange(8)
    angles = 0.2 * np.sin(2 * np.pi * f * t[:, None] - lag * np.arange(8))
    lags = analysis.phase_lags(analysis.sine_fit(t, angles).phase)
    np.testing.assert_allclose(lags, lag, atol=1e-6)
    # The wave covers `spacing` BL in lag / (2 pi f) s.
    assert analysis.wave_speed(pos, lags, f) == pytest.approx(2 * np.pi * f * spacing / lag)


def test_phase_lags_wrap_to_half_a_turn():
    lags = analysis.phase_lags(np.array([0.0, -3.5, 3.0]))
    np.testing.assert_allclose(lags, [3.5 - 2 * np.pi, -6.5 + 2 * np.pi])


def test_analysis_window_takes_whole_cycles_after_the_transient():
    t = np.arange(0, 10.001, 0.01)
    w = analysis.analysis_window(t, 1.0, 5.0)
    assert t[w][0] == pytest.approx(5.0) and t[w][-1] == pytest.approx(10.0)
    w = analysis.analysis_window(t, 0.7, 5.0)  # 3 cycles of 1/0.7 s end at 10 s
    assert t[w][0] == pytest.approx(10 - 3 / 0.7, abs=0.01)
    with pytest.raises(InputError, match="less than one cycle"):
        analysis.analysis_window(t, 0.1, 5.0)


def test_kinematic_error_is_zero_on_target_and_two_over_pi_when_straight():
    target = thesis_target()
    t = np.arange(5, 10, 0.001)
    desired = target.desired_angles(t)
    assert analysis.kinematic_error(desired[None], t, target)[0] == pytest.approx(0, abs=1e-15)
    # |A sin| / A averages 2/pi over whole cycles, for every joint.
    straight = np.zeros((1, t.size, 8))
    assert analysis.kinematic_error(straight, t, target)[0] == pytest.approx(2 / np.pi, rel=1e-3)
    assert analysis.kinematic_error(np.full((1, t.size, 8), np.nan), t, target)[0] == np.inf
    with pytest.raises(InputError, match="8 joints"):
        analysis.kinematic_error(np.zeros((1, t.size, 3)), t, target)


def _lateral_wave(U, V, f, a, s, t, ds=0.0):
    """World points of a body whose lateral position is h(s, t) = a(s) sin(2 pi f (t - s/V)),
    s behind the snout (m), swimming at U along a direction 30 degrees from x."""
    h = a(s) * np.sin(2 * np.pi * f * (t[:, None] - s / V))
    x = U * t[:, None] - s
    c, sn = math.cos(math.pi / 6), math.sin(math.pi / 6)
    return np.stack([c * x - sn * h, sn * x + c * h], axis=-1) + np.array([0.3, -0.2])


def test_froude_efficiency_of_a_travelling_wave_is_one_plus_slip_over_two():
    f, V = 1.0, 0.4
    t = np.arange(0, 5, 0.001)
    for slip in (0.3, 0.6, 0.9):
        s = np.array([0.0, 0.5, 1.0 - 1e-4, 1.0])
        pts = _lateral_wave(slip * V, V, f, lambda s: 0.05 + 0 * s, s, t)
        frame, _ = analysis.swimming_frame(pts)
        eta = analysis.froude_efficiency(t, frame[:, -1], frame[:, -2], slip * V)
        assert eta == pytest.approx((1 + slip) / 2, abs=2e-3)


def _synthetic_trajectory(robot, U=0.12, V=0.9, f=1.0, duration=10.0):
    """A Trajectory with joint angles of a travelling wave and points of a lateral wave."""
    t = np.arange(0, duration + 1e-9, 0.01)
    bl = robot.reference_length
    pos = robot.joint_positions_bl
    lag = 2 * np.pi * f * np.diff(pos) * bl / V  # the same wave speed V (m/s)
    phase = np.concatenate([[0], np.cumsum(lag)])
    amp = np.linspace(0.1, 0.4, robot.n_joints)
    angles = amp * np.sin(2 * np.pi * f * t[:, None] - phase)
    n_points = robot.n_joints + 2 + (len(robot.tail.segments) if robot.tail else 0)
    edges = np.concatenate([[0.0], np.cumsum([m.length for m in robot.modules])])
    if robot.tail:
        edges = np.concatenate(
            [edges, edges[-1] + np.cumsum([p.length for p in robot.tail.segments])]
        )
    assert edges.size == n_points
    points = _lateral_wave(U, V, f, lambda s: 0.02 + 0.1 * s, edges, t)
    return (
        fake.trajectory(robot, t, angles[None], points[None], f),
        amp,
        lag,
        edges,
    )


def test_analyse_recovers_speed_wave_speed_amplitudes_and_lateral_displacement():
    robot = morphology.preset("salamander", tail=False)
    U, V = 0.12, 0.9
    traj, amp, lag, edges = _synthetic_trajectory(robot, U, V)
    result = analysis.analyse(traj)[0]
    bl = robot.reference_length
    assert (result.window_start_s, result.window_end_s) == pytest.approx((5.0, 10.0))
    np.testing.assert_allclose(result.amplitude_rad, amp, rtol=2e-3)
    np.testing.assert_allclose(result.amplitude_sinefit_rad, amp, rtol=1e-6)
    np.testing.assert_allclose(result.phase_lag_rad, lag, atol=1e-6)
    np.testing.assert_allclose(result.phase_lag_cycles, lag / (2 * np.pi), atol=1e-6)
    np.testing.assert_allclose(result.frequency_hz, 1.0, rtol=1e-6)
    assert result.speed_bl_per_s == pytest.approx(U / bl, rel=1e-3)
    assert result.distance_bl == pytest.approx(5 * U / bl, rel=1e-3)
    assert result.wave_speed_bl_per_s == pytest.approx(V / bl, rel=1e-6)
    assert result.efficiency == pytest.approx(U / V, rel=1e-3)
    np.testing.assert_allclose(result.direction, [math.cos(math.pi / 6), math.sin(math.pi / 6)])
    # Points 0..9: the snout tip, the joints and the tail tip; amplitude a(s) = 0.02 + 0.1 s.
    np.testing.assert_allclose(result.lateral_displacement_bl, (0.02 + 0.1 * edges) / bl, rtol=2e-3)
    assert np.isnan(result.error)
    metrics = result.metrics()
    assert len(metrics["lateral_displacement_bl"]) == 10
    assert len(metrics["phase_lag_rad"]) == 7
    assert metrics["error"] is None


def test_lateral_points_are_snout_joints_and_tail_tip():
    with_tail = morphology.preset("salamander")
    np.testing.assert_array_equal(analysis.lateral_point_indices(with_tail), [*range(9), 19])
    np.testing.assert_array_equal(
        analysis.lateral_point_indices(with_tail.without_tail()), range(10)
    )


def test_activation_timing_of_known_bursts():
    f = 1.0
    t = np.arange(5, 10, 0.001)
    n = 3
    longest = np.array([0.1, 0.3, 0.5])  # cycle fraction where each left muscle is longest
    length = np.zeros((t.size, n, 2))
    length[:, :, 0] = 0.1 + 0.01 * np.cos(2 * np.pi * (f * t[:, None] - longest))
    u = np.zeros_like(length)
    onset, duty = np.array([0.2, 0.5, 0.9]), 0.3
    phase = np.mod(f * t[:, None] - onset, 1.0)
    u[:, :, 0] = np.where(phase < duty, 0.8, 0.0)
    theta = -(length[:, :, 0] - 0.1) / 0.01  # bent away from the left muscle when it is longest
    positions = np.array([0.1, 0.2, 0.3])
    timing = analysis.activation_timing(t, length, u, theta, positions, f)
    np.testing.assert_allclose(timing.longest[0], 5 + longest, atol=2e-3)
    np.testing.assert_allclose(timing.shortest[0], 5 + np.mod(longest + 0.5, 1), atol=2e-3)
    np.testing.assert_allclose(timing.angle_max[0], timing.longest[0], atol=2e-3)
    # Onsets in (-0.5, 0.5] cycles after the longest instant, offsets a burst later.
    expected_onset = analysis.wrap_cycles(onset - longest)
    np.testing.assert_allclose(timing.onset_phase, expected_onset, atol=2e-3)
    np.testing.assert_allclose(timing.offset_phase, expected_onset + duty, atol=2e-3)
    np.testing.assert_allclose(timing.onset_after_angle_max, expected_onset, atol=2e-3)


def test_prescribed_swimming_is_measured_as_prescribed():
    """In the prescribed mode the joints follow the wave exactly; the analysis must return
    its amplitudes and lags, and the body must swim forward with U < V."""
    robot = morphology.preset("salamander")
    target = thesis_target()
    wave = JointWave(target.amplitude_rad, target.cumulative_phase_rad, 1.0)
    traj = simulate(robot, duration=7.0, mode="prescribed", wave=wave)
    result = analysis.analyse(traj, target=target, transient=3.0)[0]
    np.testing.assert_allclose(result.amplitude_rad, target.amplitude_rad, rtol=2e-3)
    np.testing.assert_allclose(result.phase_lag_rad, target.phase_lag_rad[1:], atol=1e-6)
    assert result.error < 2e-3
    assert 0 < result.speed_bl_per_s < result.wave_speed_bl_per_s
    assert 0 < result.froude_efficiency < 1


def test_analyse_refuses_a_bad_set_or_too_short_a_run():
    robot = morphology.preset("salamander", tail=False)
    traj, *_ = _synthetic_trajectory(robot, duration=3.0)
    with pytest.raises(InputError, match="less than one cycle"):
        analysis.analyse(traj)
    with pytest.raises(InputError, match="outside"):
        analysis.analyse(traj, transient=1.0)[3]
    three = Target(np.ones(3), np.zeros(3), np.nan, np.nan)
    with pytest.raises(InputError, match="the target has 3 joints"):
        analysis.analyse(traj, target=three, transient=1.0)


def test_a_trajectory_as_target_repeats_its_own_cycle():
    robot = morphology.preset("salamander", tail=False)
    traj, amp, lag, _ = _synthetic_trajectory(robot)
    target = analysis.target_from_trajectory(traj, 1.0)
    np.testing.assert_allclose(target.amplitude_rad, amp, rtol=2e-3)
    np.testing.assert_allclose(target.phase_lag_rad[1:], lag, atol=1e-6)
    t = np.linspace(5.0, 10.0, 777)
    phase = np.concatenate([[0], np.cumsum(lag)])
    exact = amp * np.sin(2 * np.pi * t[:, None] - phase)
    np.testing.assert_allclose(target.desired_angles(t), exact, atol=2e-3 * amp.max())
    # Its own angles score (almost) no error.
    window = analysis.analysis_window(traj.time, 1.0, 5.0)
    error = analysis.kinematic_error(traj.actuated_angles[:, window], traj.time[window], target)
    assert error[0] < 5e-3
    with pytest.raises(InputError, match="at least 4"):
        analysis.target_from_trajectory(traj, 30.0)
