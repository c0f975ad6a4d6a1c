"""The head's muscle law held over a control period (salamuscle.robot.drive): the implicit
law against the closed-form recurrence of a damped inertia, its damping and stiffness
against finite differences of the muscles' torque, its stability against the period on
the emulated robot, and the sentence an emulated body that went unstable gets."""

import numpy as np
import pytest

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.io.parameter_file import load_parameters
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.joint import length_rate, muscle_lengths
from salamuscle.model.morphology import salamander
from salamuscle.model.muscle import muscle_force
from salamuscle.model.target import thesis_target
from salamuscle.robot.controller import LoopSettings
from salamuscle.robot.drive import Drive, implicit_torque, joint_inertia
from salamuscle.robot.safety import SafetySettings
from salamuscle.robot.session import emulate

ROBOT = salamander()


def test_the_implicit_law_is_the_backward_euler_damper():
    """A damper tau = -c w on an inertia I, its torque held over T: the explicit law gives
    w_next = (1 - cT/I) w, which grows for cT/I > 2; the implicit one w_next = w/(1 + cT/I),
    which decays at any cT/I."""
    inertia, period = 2e-3, 8e-3
    for ratio in (0.5, 1.9, 2.5, 4.0, 50.0):
        c = ratio * inertia / period
        w_explicit = w_implicit = 1.0
        for _ in range(20):
            w_explicit += period / inertia * (-c * w_explicit)
            tau = implicit_torque(
                np.array([-c * w_implicit]), np.array([c]), np.zeros(1), np.array([w_implicit]),
                period, np.array([inertia]),
            )  # fmt: skip
            w_implicit += period / inertia * tau[0]
        assert abs(w_implicit) == pytest.approx((1 + ratio) ** -20, rel=1e-12)
        assert (abs(w_explicit) > 1) == (ratio > 2)
    # A spring: the step's torque leaves the angle where the implicit Euler step would.
    k, theta, w = 3.0, 0.1, 0.0
    tau = implicit_torque(np.array([-k * theta]), np.zeros(1), np.array([k]), np.array([w]),
                          period, np.array([inertia]))[0]  # fmt: skip
    w_next = w + period / inertia * tau
    assert tau == pytest.approx(-k * (theta + period * w_next), rel=1e-12)


def test_the_damping_and_stiffness_are_the_torque_s_derivatives():
    """The drive's c = -dtau/dtheta' and k = -dtau/dtheta of its explicit torque, on the
    fitted muscles half active. k against central differences of the torque; like the
    engine's, it leaves out what the angle does to the muscles' velocity
    (v = r/2 sec^2(theta/2) theta'), so it is checked where the joints are still. c from
    the public muscle force: a shortening muscle's slope is its derivative in v (central
    differences), a lengthening one's the chord to v = 0 (docs/engine.md, "The chord to
    the kink"); tau = r/2 (F_left - F_right) and v_left = -v_right = dl_right/dtheta theta'."""
    fitted, _ = load_parameters("fitted", ROBOT)
    drive = Drive(ROBOT, "passive", fitted, law="explicit")
    n = ROBOT.n_joints
    theta = np.linspace(-0.2, 0.25, n)
    rate = np.linspace(0.6, -0.4, n)

    def torque(th, w):
        drive.activation = np.full((n, 2), 0.5)
        return drive.step(0.0, 1e-9, th, w).torque

    from salamuscle.robot.drive import muscle_cycle

    p = fitted

    def slopes(w):
        drive.activation = np.full((n, 2), 0.5)
        *_, damping, stiffness = muscle_cycle(
            drive.activation, np.zeros((n, 2)), np.full((n, 2), np.nan), np.zeros(n), False,
            np.zeros(n), np.zeros((n, 2)), 1e-9,
            False, theta, w, ROBOT.segment_lengths,
            p.f_max[0], p.l_opt[0], p.r[0], p.tissue_stiffness[0], p.tissue_damping[0], drive.w,
            2.0,
        )  # fmt: skip
        return damping, stiffness

    h = 1e-6
    still = np.zeros(n)
    damping, _ = slopes(rate)
    _, stiffness = slopes(still)
    left, right = muscle_lengths(theta, ROBOT.segment_lengths, p.r[0])
    arm_rate = length_rate(theta, p.r[0])
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        k = -(torque(theta + e, still)[j] - torque(theta - e, still)[j]) / (2 * h)
        assert stiffness[j] == pytest.approx(k, rel=1e-5, abs=1e-6)

        def force(length, v, j=j):
            return muscle_force(0.5, length, v, p.f_max[0, j], p.l_opt[0, j], drive.w)

        total = 0.0
        for length, v in ((left[j], arm_rate[j] * rate[j]), (right[j], -arm_rate[j] * rate[j])):
            if v > 0.0:
                total += (force(length, v + h) - force(length, v - h)) / (2 * h)
            else:
                total += (force(length, v) - force(length, 0.0)) / v
        c = p.tissue_damping[0, j] - 0.5 * p.r[0, j] * arm_rate[j] * total
        assert damping[j] == pytest.approx(c, rel=1e-5)


def _emulated_error(law: str, period: float, torque_limit: float = 1.5) -> float:
    fitted, _ = load_parameters("fitted", ROBOT)
    drive = Drive(ROBOT, "muscle", fitted, ReconstructedEMG.for_robot(ROBOT, 1.0), law=law,
                  inertia=joint_inertia(ROBOT))  # fmt: skip
    loop = LoopSettings(period_s=period, duration_s=10.0,
                        safety=SafetySettings(torque_limit=torque_limit))  # fmt: skip
    run = emulate(ROBOT, drive, loop)
    return float(analysis.trajectory_error(run.trajectory, thesis_target(), 5.0, 1.0)[0])


def test_the_implicit_law_holds_the_emulated_body_where_the_explicit_one_does_not():
    """The fitted set on the emulated robot (default latencies, the modules' armature) at a
    20 ms period: the explicit law's body oscillates out of its gait (error 3.5 measured),
    the implicit one swims (0.48); at the default 8 ms the implicit law's error is 0.30
    against the explicit's 0.55."""
    assert _emulated_error("explicit", 0.02) > 1.5
    assert _emulated_error("implicit", 0.02) < 0.6
    assert _emulated_error("implicit", 0.008) < 0.8 * _emulated_error("explicit", 0.008)


def test_an_emulated_body_that_goes_unstable_says_when_and_why():
    fitted, _ = load_parameters("fitted", ROBOT)
    drive = Drive(ROBOT, "muscle", fitted, ReconstructedEMG.for_robot(ROBOT, 1.0), law="explicit")
    loop = LoopSettings(duration_s=6.0, safety=SafetySettings(torque_limit=20.0))
    with pytest.raises(InputError, match=r"went unstable by t = \d\.\d{3} s") as caught:
        emulate(ROBOT, drive, loop)
    message = str(caught.value)
    assert "c T / I = " in message and "at joint " in message and "T = 8 ms" in message
    assert "--head-law implicit" in message


def test_the_head_runs_two_fibre_types():
    """The head's law takes a fast-fibre share, as the engine does: its torque is
    r/2 (F_left - F_right) with F = (1 - phi) F_max a_slow f_l f_v(v_max) + phi F_max
    a_fast f_l f_v(2.5 v_max) + F_pe (MODEL.md, docs/model.md), the two activations the
    head's own; the emulated robot swims on it."""
    from dataclasses import replace

    from salamuscle.model.muscle import force_length, force_velocity, passive_force

    fitted, _ = load_parameters("fitted", ROBOT)
    n, phi = ROBOT.n_joints, 0.3
    theta, rate = np.linspace(-0.2, 0.25, n), np.linspace(0.6, -0.4, n)
    params = replace(fitted, fast_fraction=np.full((1, n), phi))
    typed = Drive(ROBOT, "muscle", params, ReconstructedEMG.for_robot(ROBOT, 1.0), law="explicit")
    out = typed.step(0.004, 0.004, theta, rate)
    assert (typed.activation_fast > 0).any()
    f_max, l_opt, r = (x[0][:, None] for x in (params.f_max, params.l_opt, params.r))
    length, velocity = out.length, out.velocity
    shape = f_max * force_length(length, l_opt, typed.w)
    force = (
        (1 - phi) * typed.activation * shape * force_velocity(velocity, 2.0 * l_opt)
        + phi * typed.activation_fast * shape * force_velocity(velocity, 5.0 * l_opt)
        + passive_force(length, f_max, l_opt, typed.w)
    )
    assert out.torque == pytest.approx(0.5 * r[:, 0] * (force[:, 0] - force[:, 1]), rel=1e-12)
    run = emulate(ROBOT, Drive(ROBOT, "muscle", params, ReconstructedEMG.for_robot(ROBOT, 1.0)),
                  LoopSettings(duration_s=6.0))  # fmt: skip
    error = float(analysis.trajectory_error(run.trajectory, thesis_target(), 5.0, 1.0)[0])
    assert np.isfinite(error) and error < 1.0


def test_the_head_runs_muscle_tendon_units():
    """With series tendons the head keeps each fibre's length as a state: at rest it sits
    where the tendon and the parallel element balance (the closed form of
    salamuscle.model.tendon); a short tendon tends to the rigid muscle as the period
    shrinks; the emulated robot swims on units of ratio 0.1."""
    from dataclasses import replace

    from salamuscle.model.tendon import passive_fibre_length

    fitted, _ = load_parameters("fitted", ROBOT)
    n = ROBOT.n_joints
    theta, still = np.linspace(-0.2, 0.25, n), np.zeros(n)
    units = replace(fitted, tendon_ratio=np.full((1, n), 0.3))
    idle = Drive(ROBOT, "passive", units, law="explicit")
    for k in range(200):
        out = idle.step(0.01 * k, 0.01, theta, still)
    for j in range(n):
        for s in range(2):
            unit = out.length[j, s]  # the fibre's; the unit's is the geometry's
            l_mtu = ROBOT.segment_lengths[j] + (1 if s else -1) * fitted.r[0, j] * np.tan(
                theta[j] / 2
            )
            expected = passive_fibre_length(l_mtu, fitted.l_opt[0, j], 0.3, idle.w)
            assert unit == pytest.approx(expected, rel=1e-6)
    emg = ReconstructedEMG.for_robot(ROBOT, 1.0)
    phase = np.arange(n)

    def gap(period: float) -> float:
        # The joints move as a wave, angles and rates consistent; the largest torque gap
        # relative to the largest torque, once the fibres have left their start.
        rigid = Drive(ROBOT, "muscle", fitted, emg, law="explicit")
        short = Drive(ROBOT, "muscle", replace(fitted, tendon_ratio=np.full((1, n), 1e-3)),
                      emg, law="explicit")  # fmt: skip
        worst = 0.0
        for k in range(round(0.4 / period)):
            t = period * k
            angle = 0.2 * np.sin(2 * np.pi * t - phase)
            speed = 0.4 * np.pi * np.cos(2 * np.pi * t - phase)
            a = rigid.step(t, period, angle, speed).torque
            b = short.step(t, period, angle, speed).torque
            if t > 0.04:
                worst = max(worst, np.max(np.abs(b - a)) / np.max(np.abs(a)))
        return worst

    # The head steps the fibre by backward Euler over its period, so its velocity lags the
    # unit's by half a period: a short tendon tends to the rigid muscle as the period
    # shrinks (measured: 15 % at 2 ms, mostly near the force-velocity kink; 4 % at 0.25 ms).
    coarse, fine = gap(2e-3), gap(2.5e-4)
    assert fine < 0.5 * coarse and fine < 0.06
    tendons = replace(fitted, tendon_ratio=np.full((1, n), 0.1))
    run = emulate(ROBOT, Drive(ROBOT, "muscle", tendons, emg), LoopSettings(duration_s=6.0))
    error = float(analysis.trajectory_error(run.trajectory, thesis_target(), 5.0, 1.0)[0])
    assert np.isfinite(error) and error < 1.0
