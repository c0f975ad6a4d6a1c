"""The stepping entry to the engine: torques in, state out."""

import numpy as np
import pytest

from salamuscle import engine
from salamuscle.base.errors import InputError
from salamuscle.model import morphology
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import VACUUM
from salamuscle.model.wave import JointWave
from salamuscle.plant import Plant
from salamuscle.simulate import pack_links, simulate

ROBOT = morphology.preset("salamander")


def test_one_call_is_the_torque_mode_of_simulate():
    torques = np.array([[0.02, -0.01, 0.0, 0.03, 0.0, -0.02, 0.01, 0.0], [0.0] * 8])
    plant = Plant(ROBOT, 2, dt=1e-3)
    state = plant.step(torques, 300)
    traj = simulate(
        ROBOT,
        MuscleParameters.uniform(8, n_sets=2),
        duration=0.3,
        dt=1e-3,
        mode="torque",
        joint_torques=torques,
        record_muscles=False,
    )
    np.testing.assert_array_equal(state.joint_angles, traj.joint_angles[:, -1])
    np.testing.assert_array_equal(state.points, traj.points[:, -1])
    assert state.time == pytest.approx(0.3)
    np.testing.assert_array_equal(state.joint_angles[1], 0.0)  # no torque, no motion


def test_a_controller_outside_tracks_like_the_engines_own_pd():
    """A PD law computed between steps, torques held over each 0.2 ms step, follows the
    wave as the engine's PD mode does (which treats its gains implicitly)."""
    wave = JointWave(np.full(8, 0.3), 0.8 * np.arange(8), 1.0)
    kp, kd = 5.0, 0.05
    dt = 2e-4
    plant = Plant(ROBOT, dt=dt)
    angles = []
    for k in range(int(1.0 / dt)):
        s = plant.state
        target, rate = wave.angles_and_rates(k * dt)
        tau = kp * (target[0] - s.joint_angles[0, :8]) + kd * (rate[0] - s.joint_velocities[0, :8])
        angles.append(plant.step(tau).joint_angles[0, :8])
    pd = simulate(
        ROBOT, duration=1.0, dt=dt, mode="pd", wave=wave, pd_gains=(kp, kd), record_interval=dt
    )
    np.testing.assert_allclose(np.array(angles)[-200:], pd.actuated_angles[0, -200:], atol=0.02)


def test_torques_between_joints_leave_the_body_without_momentum_in_vacuum():
    """Joint torques are internal: a body at rest keeps zero linear and angular momentum,
    up to the integrator's error, which falls as dt^2 (BDF2) over one call."""
    links = pack_links(ROBOT, VACUUM)
    torques = np.random.default_rng(3).uniform(-0.05, 0.05, 8)

    def momentum(dt):
        state = Plant(ROBOT, water=VACUUM, dt=dt).step(torques, round(0.1 / dt))
        q = np.concatenate([state.head_pose[0], state.joint_angles[0]])
        qd = np.concatenate([state.head_velocity[0], state.joint_velocities[0]])
        assert np.abs(state.joint_velocities).max() > 5.0  # the body moves a lot
        _, linear, angular = engine.energy_momentum(links, q, qd)
        return np.hypot(*linear), abs(angular)

    coarse, fine = momentum(5e-4), momentum(1e-4)
    assert fine[0] < 3e-6 and fine[1] < 2e-7  # kg*m/s and kg*m^2/s; links carry ~0.2
    assert coarse[0] / fine[0] > 12 and coarse[1] / fine[1] > 12  # second order: 25


@pytest.mark.parametrize(
    ("torques", "steps", "message"),
    [
        (np.zeros(7), 1, "need 8 values per robot"),
        (np.zeros(8), 0, "steps must be a whole number"),
        (np.full(8, np.nan), 1, "joint torques must be finite"),
    ],
)
def test_bad_steps_are_refused(torques, steps, message):
    with pytest.raises(InputError, match=message):
        Plant(ROBOT).step(torques, steps)
