"""The inverse (salamuscle.studies.inverse): the torque a prescribed motion takes, the
activations that make it, the stimulation behind them, checked against closed forms
written here from MODEL.md and against the forward engine."""

import math
from dataclasses import replace

import numpy as np
import pytest

from salamuscle.fitting.timing_objective import read_reference
from salamuscle.io.parameter_file import load_parameters
from salamuscle.model.morphology import Module, Robot, salamander
from salamuscle.model.muscle import activation_response
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import Target, thesis_target
from salamuscle.model.water import VACUUM
from salamuscle.studies.inverse import invert, needed_motion, stimulation_for

# MODEL.md section 2, written out independently of salamuscle.model.muscle.
C, K, N, V_PER_L_OPT = math.log(0.05), 5.0, 1.5, 2.0


def f_l(l, l_opt, w):
    return np.exp(C * np.abs((l - l_opt) / (l_opt * w)) ** 3)


def f_v(v, v_max):
    shortening = (v_max - v) / (v_max + K * v)
    lengthening = N + (N - 1) * (v_max + v) / (7.56 * K * v - v_max)
    return np.where(v > 0, np.maximum(shortening, 0.0), lengthening)


def f_pe(l, f_max, l_opt, w):
    return np.where(l > l_opt, f_max * ((l - l_opt) / (l_opt * w)) ** 2, 0.0)


HEAD = Module("head", 0.1, 0.05, 0.05, 1e7)  # so heavy that it stays put
ARM = Module("body", 0.1, 0.06, 0.05, 0.3)
ONE_JOINT = Robot("one-joint", (HEAD, ARM))
A, F = 0.3, 1.0  # rad, Hz


def test_a_single_joint_in_vacuum_needs_its_inertia_times_its_acceleration():
    """Against a head that does not move, the prescribed sine A sin(2 pi f t) takes
    I theta'' with I = m (L^2 + width^2)/12 + m (L/2)^2 about the joint."""
    target = Target(np.array([A]), np.array([np.nan]), np.array([np.nan]), np.array([np.nan]))
    motion = needed_motion(ONE_JOINT, target, F, VACUUM, dt=1e-3, duration=3.0, transient=1.0)
    omega = 2 * math.pi * F
    inertia = ARM.mass * (ARM.length**2 + ARM.width**2) / 12 + ARM.mass * (ARM.length / 2) ** 2
    expected = -inertia * A * omega**2 * np.sin(omega * motion.time)
    assert np.allclose(motion.angle[:, 0], A * np.sin(omega * motion.time), atol=1e-12)
    scale = inertia * A * omega**2
    assert np.max(np.abs(motion.torque[:, 0] - expected)) < 1e-6 * scale


def test_the_activations_of_a_single_joint_follow_in_closed_form():
    """The agonist alone at active torque / (arm F_max f_l f_v), after the passive forces
    of both muscles; then the stimulation whose activation dynamics give it."""
    target = Target(np.array([A]), np.array([np.nan]), np.array([np.nan]), np.array([np.nan]))
    f_max, l_opt, r = 4.0, 0.1, 0.06
    params = MuscleParameters(np.array([f_max]), np.array([l_opt]), np.array([r]), 0.0)
    w = 0.62
    answer = invert(ONE_JOINT, params, target, F, VACUUM, w=w, dt=1e-3, forward=False)
    theta, rate = answer.motion.angle[:, 0], answer.motion.rate[:, 0]
    t = np.tan(theta / 2)
    d = ARM.length
    l_left, l_right = d - r * t, d + r * t
    v_left = r / 2 * (1 + t * t) * rate
    arm = r / 2
    passive = arm * (f_pe(l_left, f_max, l_opt, w) - f_pe(l_right, f_max, l_opt, w))
    active = answer.needed_torque[:, 0] - passive
    v_max = V_PER_L_OPT * l_opt
    left = np.where(
        active > 0, active / (arm * f_max * f_l(l_left, l_opt, w) * f_v(v_left, v_max)), 0
    )
    right = np.where(
        active < 0, -active / (arm * f_max * f_l(l_right, l_opt, w) * f_v(-v_left, v_max)), 0
    )
    assert np.max(np.abs(answer.activation_needed[:, 0, 0] - left)) < 1e-6
    assert np.max(np.abs(answer.activation_needed[:, 0, 1] - right)) < 1e-6
    assert 0.05 < left.max() < 1  # a case inside the muscles' strength
    assert np.max(np.abs(answer.shortfall_torque)) < 1e-15


def test_the_stimulation_inverts_the_activation_dynamics():
    """Driving the activation dynamics with the inferred stimulation gives back the
    activation it was inferred from (a smooth periodic one, within [0, 1] throughout)."""
    k, period = 2000, 1.0
    time = np.arange(k) * period / k
    activation = 0.3 + 0.2 * np.sin(2 * math.pi * time) + 0.05 * np.cos(6 * math.pi * time)
    u = stimulation_for(activation, period)
    assert 0 < u.min() and u.max() < 1
    # Held over each step at its value in the step's middle, the exact update is second
    # order: 2e-6 here, where holding the step's first value lags by half a step (5e-4).
    held = 0.5 * (u + np.roll(u, -1))
    again = activation_response(np.tile(held, 3), period / k, a0=activation[0])
    assert np.max(np.abs(again[-k:] - np.roll(activation, -1))) < 1e-5


def test_the_engine_driven_by_the_answer_swims_the_target():
    """The forward check on the salamander robot with the shipped fitted muscles: the
    inferred stimulation, clipped where the muscles are too weak or cannot relax fast
    enough, swims the target from rest with an error below 0.06, under half the 0.120 the
    fit reaches on Delvolve's EMG, with every joint's amplitude within 15 % of the
    target's."""
    robot = salamander()
    fitted, _ = load_parameters("fitted", robot)
    answer = invert(robot, fitted, thesis_target(), label="fitted")
    assert answer.forward.ok and answer.forward.error < 0.06
    target = answer.target.amplitude_rad
    assert np.all(np.abs(answer.forward.amplitude - target) < 0.15 * target)
    # The same numbers reach the summary (study.json) unchanged.
    assert answer.summary()["forward"]["error"] == answer.forward.error


def test_the_march_recovers_a_known_stimulation_of_two_fibre_types():
    """A smooth stimulation u*(t) held over 2 ms steps drives the slow and fast fibres
    (recruitment, and each type's activation dynamics, from salamuscle.model); the force
    it makes is the target. Marching recovers u* to 1e-9."""
    from salamuscle.model.fibres import T_ACTIVATION_FAST, recruitment
    from salamuscle.model.muscle import activation_step
    from salamuscle.studies.inverse import march_stimulation

    k, h = 500, 2e-3
    t = np.arange(k) * h
    u_true = 0.5 + 0.35 * np.sin(2 * math.pi * t) * np.cos(4 * math.pi * t)
    slow, fast = np.full(k, 30.0), np.full(k, 12.0)
    a_s = a_f = 0.0
    force = np.zeros(k)
    for _ in range(3):  # to the periodic state
        for i in range(k):
            u_s, u_f = recruitment(u_true[i])
            a_s = float(activation_step(a_s, u_s, h))
            a_f = float(activation_step(a_f, u_f, h, t_act=T_ACTIVATION_FAST))
            force[(i + 1) % k] = a_s * slow[(i + 1) % k] + a_f * fast[(i + 1) % k]
    u, code = march_stimulation(force[:, None], slow[:, None], fast[:, None], h, 3, 50)
    assert np.all(code == 0)
    assert np.max(np.abs(u[:, 0] - u_true)) < 1e-9


def test_the_engine_with_fibre_types_driven_by_the_answer_swims_the_target():
    """The forward check with slow and fast fibres (fast share 0.3 on every joint of the
    shipped set): the engine driven by the marched stimulation swims the target with an
    error below 0.05 (0.035 measured; the fast fibres relax faster than the rigid
    muscle's one population, whose answer scores 0.051)."""
    robot = salamander()
    fitted, _ = load_parameters("fitted", robot)
    params = replace(fitted, fast_fraction=np.full((1, robot.n_joints), 0.3))
    answer = invert(robot, params, thesis_target(), label="fibres")
    assert answer.forward.ok and answer.forward.error < 0.05
    assert answer.stimulation.min() >= 0 and answer.stimulation.max() <= 1


def test_a_short_tendon_tends_to_the_rigid_muscle():
    """On the single joint, with both muscles pre-stretched (l_opt 0.08 m against a 0.1 m
    rest length, so no tendon ever goes slack), the activations with tendon ratio rho
    differ from the rigid muscle's by O(rho): 1.9e-3 at rho = 1e-3 (the needed ones
    reach 0.6), and ten times less than at rho = 1e-2."""
    target = Target(np.array([A]), np.array([np.nan]), np.array([np.nan]), np.array([np.nan]))
    rigid = MuscleParameters(np.array([20.0]), np.array([0.08]), np.array([0.06]), 0.0)
    motion = needed_motion(ONE_JOINT, target, F, VACUUM, dt=1e-3, duration=3.0, transient=1.0)

    def needed(params):
        answer = invert(ONE_JOINT, params, target, F, VACUUM, forward=False, motion=motion)
        return answer.activation_needed

    base = needed(rigid)
    assert 0.05 < base.max() < 1
    gaps = [
        np.max(np.abs(needed(replace(rigid, tendon_ratio=np.array([[rho]]))) - base))
        for rho in (1e-3, 1e-2)
    ]
    assert gaps[0] < 3e-3
    assert 8 < gaps[1] / gaps[0] < 12


def test_the_engine_with_tendons_driven_by_the_answer_swims_the_target():
    """The forward check with series tendons (ratio 0.1 on every joint of the shipped
    set): the engine's muscle-tendon units driven by the inferred stimulation swim the
    target with an error below 0.1 (0.080 measured; 0.051 with rigid muscles, the
    tendons' fibres being clipped over more of the cycle)."""
    robot = salamander()
    fitted, _ = load_parameters("fitted", robot)
    params = replace(fitted, tendon_ratio=np.full((1, robot.n_joints), 0.1))
    answer = invert(robot, params, thesis_target(), label="tendons")
    assert answer.forward.ok and answer.forward.error < 0.1
    assert np.all(answer.fibre_length < answer.muscles.length)  # the tendons stretch


def test_study_inverse_writes_the_answer_python_gives(tmp_path):
    """`salamuscle study inverse` and `invert` give one answer: study.json's baseline is
    the Python API's, and the page is written beside it."""
    import json

    from clirun import cli

    done = cli("study", "inverse", "--no-sweep", "--out", tmp_path / "inv")
    assert done.returncode == 0, done.stderr
    assert "The stimulation the body needs (fitted)" in done.stdout
    study = json.loads((tmp_path / "inv" / "study.json").read_text())
    robot = salamander()
    fitted, _ = load_parameters("fitted", robot)
    answer = invert(robot, fitted, thesis_target(), label="fitted")
    baseline = study["answers"][0]
    assert baseline["forward"]["error"] == pytest.approx(answer.forward.error, rel=1e-12)
    assert baseline["onset_after_longest_cycles"] == pytest.approx(
        answer.timing.onset_phase.tolist(), rel=1e-12
    )
    assert (tmp_path / "inv" / "report.html").read_text().count("<img") == 3
    # The answer's onsets, as a fit's timing reference.
    needed = read_reference(tmp_path / "inv" / "needed_timing.csv")
    assert needed.onset_after_longest_cycles == pytest.approx(answer.timing.onset_phase, abs=1e-5)
    again = cli("study", "inverse", "--no-sweep", "--out", tmp_path / "inv")
    assert again.returncode == 2 and "--overwrite" in again.stderr
