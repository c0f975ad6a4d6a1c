"""The CPG run by the robot's head: the same bursts as the engine's when locked, the same
equations with the measured angles fed back, and the emulated robot swimming on it."""

import json

import numpy as np
import pandas as pd
import pytest
from clirun import cli
from scipy.interpolate import interp1d

from salamuscle.io.parameter_file import load_parameters
from salamuscle.model import morphology
from salamuscle.model.cpg import CPG, integrate, muscle_stretch
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.robot.controller import LoopSettings
from salamuscle.robot.drive import Drive
from salamuscle.robot.emulator import Timing
from salamuscle.robot.session import emulate

ROBOT = morphology.salamander()
PARAMS = load_parameters("fitted", ROBOT)[0]


def test_without_feedback_the_heads_cpg_fires_the_engines_bursts():
    drive = Drive(ROBOT, "muscle", PARAMS, CPG.for_robot(ROBOT, 1.0))
    emg = ReconstructedEMG.for_robot(ROBOT)
    lag = float(PARAMS.time_lag[0])
    rng = np.random.default_rng(0)
    for k in range(1, 400):
        t = 0.008 * k
        drive.step(t, 0.008, rng.uniform(-0.3, 0.3, 8), np.zeros(8))
        expected = emg.at(np.array([t - lag]))[0]
        np.testing.assert_allclose(drive.stimulation_at(t), expected, atol=1e-6)


def test_with_feedback_the_heads_cpg_solves_the_same_equations():
    cpg = CPG.for_robot(ROBOT, 1.0, feedback_phase=5.0, feedback_amplitude=0.25, feedback_lead=0.1)
    drive = Drive(ROBOT, "muscle", PARAMS, cpg)
    period = 0.008
    times = period * np.arange(1, 376)
    wave = 2 * np.pi * (times[:, None] - 0.1 * np.arange(8))
    angles, rates = 0.3 * np.sin(wave), 0.6 * np.pi * np.cos(wave)
    for t, theta, theta_dot in zip(times, angles, rates, strict=True):
        drive.step(t, period, theta, theta_dot)

    # the head holds each cycle's measured stretch until the next: the same in scipy
    def held(values):
        return interp1d(
            np.concatenate([[0.0], times]),
            np.concatenate([values[:1], values]),
            kind="next",
            axis=0,
            bounds_error=False,
            fill_value=(values[0], values[-1]),
        )

    angle, rate = held(angles), held(rates)
    rest, r = ROBOT.segment_lengths, PARAMS.r[0]

    def stretch(t):
        return muscle_stretch(angle(t), rest, r, rate(t), 0.1)

    reference = integrate(cpg, times[-1], period, stretch=stretch)
    np.testing.assert_allclose(drive.cpg.state[:, 0], reference.phase[-1], atol=2e-3)
    np.testing.assert_allclose(drive.cpg.state[:, 1], reference.amplitude[-1], atol=1e-3)
    open_loop = integrate(CPG.for_robot(ROBOT, 1.0), times[-1], period)
    assert np.abs(open_loop.phase[-1] - reference.phase[-1]).max() > 0.05


def test_the_emulated_robot_swims_on_the_heads_cpg_like_the_engine():
    cpg = CPG.for_robot(ROBOT, 1.0)
    loop = LoopSettings(period_s=2e-3, duration_s=4.0, torque_pause_s=0.0)
    run = emulate(ROBOT, Drive(ROBOT, "muscle", PARAMS, cpg), loop, timing=Timing.ideal())
    emg = emulate(
        ROBOT, Drive(ROBOT, "muscle", PARAMS, ReconstructedEMG.for_robot(ROBOT)), loop,
        timing=Timing.ideal(),
    )  # fmt: skip
    np.testing.assert_allclose(run.trajectory.joint_angles, emg.trajectory.joint_angles, atol=1e-4)
    assert run.trajectory.oscillator_frequency == pytest.approx([1.0], rel=1e-6)


def test_robot_emulate_takes_a_cpg_and_says_so(tmp_path):
    path = tmp_path / "cpg.toml"
    path.write_text("feedback_phase = 3.0\n")
    out = tmp_path / "emulated"
    done = cli(
        "robot", "emulate", "--params", "fitted", "--cpg", path, "--frequency", "1",
        "--duration", "7", "--no-animation", "--out", out,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["run"]["cpg"]["feedback_phase_rad_s"] == [3.0] * 8
    assert abs(metrics["run"]["cpg"]["frequency_hz"] - 1.0) > 1e-3  # feedback moved it
    log = pd.read_parquet(out / "cycles.parquet")
    assert log["stimulation_right_1"].max() > 0.5
    refused = cli(
        "robot", "emulate", "--architecture", "modules", "--mode", "pd", "--out", tmp_path / "m",
    )  # fmt: skip
    assert refused.returncode == 2 and "the PD and the passive modes" in refused.stderr
