"""Physics of the engine against independent truth: conservation laws in vacuum, the
analytic coasting of a body under quadratic drag, and swimming by a travelling wave."""

import numpy as np
import pytest

from salamuscle import morphology
from salamuscle.engine import energy_momentum
from salamuscle.simulate import (
    DEFAULT_DT,
    JointLimits,
    JointWave,
    MuscleParameters,
    pack_links,
    simulate,
)
from salamuscle.water import VACUUM, LinkWater, Water

ROBOT = morphology.preset("salamander", tail=False)
FREE = MuscleParameters.uniform(ROBOT.n_joints, f_max=0.0)
WIDE = JointLimits(angle=3.0)


def _free_flight(dt):
    rng = np.random.default_rng(0)
    traj = simulate(
        ROBOT,
        FREE,
        duration=10.0,
        dt=dt,
        water=VACUUM,
        initial_angles=rng.uniform(-0.3, 0.3, 8),
        initial_velocities=rng.normal(0, 0.5, 8),
        joint_limits=WIDE,
        initial_head_velocity=[0.1, -0.05, 0.2],
        energy_model=None,
        record_interval=0.02,
    )
    links = pack_links(ROBOT, VACUUM)
    states = [
        energy_momentum(
            links,
            np.concatenate([traj.head_pose[0, k], traj.joint_angles[0, k]]),
            np.concatenate([traj.head_velocity[0, k], traj.joint_velocities[0, k]]),
        )
        for k in range(traj.time.size)
    ]
    energy = np.array([s[0] for s in states])
    momentum = np.array([s[1] for s in states])
    angular = np.array([s[2] for s in states])
    return traj, energy, momentum, angular


@pytest.fixture(scope="module")
def flights():
    return {dt: _free_flight(dt) for dt in (2 * DEFAULT_DT, DEFAULT_DT)}


def test_energy_error_bounded_small_and_second_order(flights):
    errors = {}
    for dt, (_, energy, _, _) in flights.items():
        errors[dt] = np.max(np.abs(energy - energy[0])) / energy[0]
    assert errors[DEFAULT_DT] < 1e-3
    # Second order: halving the step divides the error by about 4.
    assert 3.0 < errors[2 * DEFAULT_DT] / errors[DEFAULT_DT] < 5.0


def test_momentum_conserved_and_centre_of_mass_moves_uniformly(flights):
    drift = {}
    for dt, (_, _, momentum, angular) in flights.items():
        linear = np.max(np.linalg.norm(momentum - momentum[0], axis=1))
        drift[dt] = (
            linear / np.linalg.norm(momentum[0]),
            np.max(np.abs(angular - angular[0])) / abs(angular[0]),
        )
    # Discretisation error only, shrinking at second order. The default BDF2 step keeps
    # linear momentum to 0.2 % and angular momentum to 1.2 % over this 10 s tumble (the
    # extrapolated integrator, three solves a step, to 0.06 % and 0.3 %; docs/engine.md).
    assert max(drift[DEFAULT_DT]) < 2e-2
    for k in range(2):
        assert drift[2 * DEFAULT_DT][k] / drift[DEFAULT_DT][k] > 3.0
    traj, _, momentum, _ = flights[DEFAULT_DT]
    masses = np.array([m.mass for m in ROBOT.modules])
    points = traj.points[0]
    com = ((points[:, :-1] + points[:, 1:]) / 2 * masses[:, None]).sum(axis=1) / masses.sum()
    predicted = com[0] + np.outer(traj.time, momentum[0] / masses.sum())
    travelled = np.linalg.norm(com[-1] - com[0])
    assert np.max(np.linalg.norm(com - predicted, axis=1)) < 1e-3 * travelled


def test_straight_body_coasts_as_quadratic_drag_predicts():
    water = Water()
    u0 = 0.5
    traj = simulate(
        ROBOT, FREE, duration=3.0, water=water, initial_head_velocity=[u0, 0, 0], energy_model=None
    )
    # Only tangential drag acts on a straight body gliding along its axis; no added mass
    # along the axis: M du/dt = -Lambda u^2, u = u0/(1 + Lambda u0 t/M).
    lam = sum(
        0.5 * 1000 * water.coefficients(m).tangential_drag * m.length * m.height
        for m in ROBOT.modules
    )
    mass = sum(m.mass for m in ROBOT.modules)
    expected = u0 / (1 + lam * u0 * traj.time / mass)
    np.testing.assert_allclose(traj.head_velocity[0, :, 0], expected, rtol=1e-4)
    assert np.max(np.abs(traj.joint_angles)) < 1e-12


def _wave_displacement(frequency, lag, tail=True, water=None, cycles=6, dt=DEFAULT_DT):
    """Mean forward displacement per cycle (BL) after the first cycle, and the speed (BL/s)."""
    robot = morphology.preset("salamander", tail=tail)
    amplitude = np.linspace(0.1, 0.45, robot.n_joints)
    traj = simulate(
        robot,
        duration=cycles / frequency,
        dt=dt,
        mode="prescribed",
        water=water,
        wave=JointWave.travelling(amplitude, lag, frequency),
        energy_model=None,
        record_interval=1 / frequency,
    )
    head = traj.head_pose[0, 1:, :2]
    heading = np.mean(traj.head_pose[0, 1:, 2])
    forward = np.array([np.cos(heading), np.sin(heading)])
    per_cycle = (head[-1] - head[0]) @ forward / (cycles - 1) / robot.reference_length
    return per_cycle, per_cycle * frequency


def test_travelling_wave_swims_forward_and_faster_at_higher_frequency():
    _, slow = _wave_displacement(1.0, 0.7)
    _, fast = _wave_displacement(1.5, 0.7)
    _, backward = _wave_displacement(1.0, -0.7, tail=False)
    assert slow > 0.1  # BL/s
    assert fast > 1.3 * slow
    assert backward < 0  # a wave running from tail to head pushes the body backwards


def test_standing_wave_does_not_swim_in_an_ideal_fluid():
    # In potential flow a reciprocal shape change cannot displace a body (the displacement
    # is a geometric phase that a path retracing itself cancels), a non-reciprocal one can.
    ideal = Water(head=LinkWater(0, 0), body=LinkWater(0, 0), tail=LinkWater(0, 0))
    standing, _ = _wave_displacement(1.0, 0.0, tail=False, water=ideal)
    finer, _ = _wave_displacement(1.0, 0.0, tail=False, water=ideal, dt=DEFAULT_DT / 2)
    travelling, _ = _wave_displacement(1.0, 0.7, tail=False, water=ideal)
    assert abs(travelling) > 0.02
    # What is left is the integrator's error: small, and falling at second order.
    assert abs(standing) < 0.05 * abs(travelling)
    assert abs(finer) < abs(standing) / 3.0


def _uniform_chain_displacement(lag, dt=DEFAULT_DT):
    """Net centroid displacement per cycle (BL) of a chain of nine identical links, in the
    default water, its joints following A_j sin(2 pi t - lag j), A symmetric end to end."""
    body = morphology.preset("lamprey").modules[1]
    head = morphology.Module("head", body.length, body.width, body.height, body.mass)
    robot = morphology.Robot("uniform", (head,) + (body,) * 8)
    water = Water(head=Water().body)
    amplitude = np.array([0.4, 0.3, 0.2, 0.1, 0.1, 0.2, 0.3, 0.4])
    cycles = 6
    traj = simulate(
        robot,
        duration=cycles,
        dt=dt,
        mode="prescribed",
        water=water,
        wave=JointWave.travelling(amplitude, lag, 1.0),
        energy_model=None,
        record_interval=1.0,
    )
    centroid = traj.points[0].mean(axis=1)  # same phase of the cycle at every record
    return np.linalg.norm(centroid[-1] - centroid[1]) / (cycles - 1) / robot.reference_length


def test_standing_wave_does_not_swim_where_symmetry_forbids_it():
    # With drag and inertia a reciprocal stroke can swim (as flapping does at high Reynolds
    # number), so the salamander's standing wave does. A chain that is the same read from
    # either end, moving in step with amplitudes symmetric end to end, is its own mirror
    # image read backwards at every instant: it cannot prefer a direction.
    standing = _uniform_chain_displacement(0.0)
    travelling = _uniform_chain_displacement(0.7)
    assert travelling > 0.05
    # The numerical solution breaks the symmetry (the head is the base of the recursion)
    # only by the integrator's error, which falls at second order.
    assert standing < 0.05 * travelling
    assert _uniform_chain_displacement(0.0, dt=DEFAULT_DT / 2) < standing / 3.0


def test_pd_controller_tracks_the_wave_and_swims():
    robot = morphology.preset("salamander")
    wave = JointWave.travelling(np.full(8, 0.3), 0.7, 1.0)
    traj = simulate(
        robot, duration=4.0, mode="pd", wave=wave, pd_gains=(50.0, 1.0), energy_model=None
    )
    keep = traj.time >= 2.0
    target = 0.3 * np.sin(2 * np.pi * traj.time[keep, None] - 0.7 * np.arange(8))
    error = np.abs(traj.actuated_angles[0, keep] - target)
    assert np.mean(error) < 0.05
    assert traj.head_pose[0, -1, 0] > 0.05


def test_prescribed_joints_follow_the_wave_exactly_and_report_their_torque():
    wave = JointWave.travelling(np.full(8, 0.2), 0.6, 1.0)
    traj = simulate(ROBOT, duration=2.0, mode="prescribed", wave=wave, energy_model=None)
    target = 0.2 * np.sin(2 * np.pi * traj.time[:, None] - 0.6 * np.arange(8))
    np.testing.assert_allclose(traj.actuated_angles[0], target, atol=1e-12)
    assert np.all(np.isfinite(traj.joint_torque)) and np.abs(traj.joint_torque).max() > 1e-3


def test_passive_bent_body_released_straightens():
    bend = np.concatenate([np.full(8, 0.3), np.zeros(10)])
    traj = simulate(
        morphology.preset("salamander"),
        mode="passive",
        duration=3.0,
        initial_angles=bend,
        energy_model=None,
    )
    assert traj.ok.all()
    assert np.all(traj.activation == 0.0)
    final = np.abs(traj.actuated_angles[0, -1])
    assert final.max() < 0.3 * 0.3
