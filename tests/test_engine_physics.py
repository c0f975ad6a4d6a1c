"""Physics of the engine against independent truth: conservation laws in vacuum and in an
ideal fluid with added mass, the analytic coasting of a body under quadratic drag,
swimming by a travelling wave, and a standing wave that stops swimming as the inertia goes."""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from salamuscle.engine import energy_momentum
from salamuscle.model import morphology
from salamuscle.model.parameters import JointLimits, MuscleParameters
from salamuscle.model.water import VACUUM, LinkWater, Water
from salamuscle.simulate import DEFAULT_DT, JointWave, pack_links, simulate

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


def test_each_set_starts_without_momentum_in_still_water():
    # Without a head velocity each set's head starts so that its whole body, added mass
    # included, has no momentum: one solve per distinct initial state, mapped back to
    # every set that shares it (here sets 0, 2 and 4 share one state, 1 and 3 another).
    rng = np.random.default_rng(5)
    angles = rng.uniform(-0.4, 0.4, (3, 8))[[0, 1, 0, 1, 2]]
    rates = rng.normal(0.0, 1.0, (3, 8))[[0, 1, 0, 1, 2]]
    water = Water()
    traj = simulate(
        ROBOT,
        MuscleParameters.uniform(ROBOT.n_joints, n_sets=5, f_max=0.0),
        duration=0.01,
        water=water,
        initial_angles=angles,
        initial_velocities=rates,
        energy_model=None,
    )
    links = pack_links(ROBOT, water)
    for p in range(5):
        q = np.concatenate([traj.head_pose[p, 0], traj.joint_angles[p, 0]])
        qd = np.concatenate([traj.head_velocity[p, 0], traj.joint_velocities[p, 0]])
        _, linear, angular = energy_momentum(links, q, qd)
        # The momentum the joints' motion alone would carry sets the scale.
        _, own, own_angular = energy_momentum(links, q, np.concatenate([np.zeros(3), rates[p]]))
        assert np.linalg.norm(linear) < 1e-12 * np.linalg.norm(own)
        assert abs(angular) < 1e-12 * abs(own_angular)
    head = traj.head_velocity[:, 0]
    np.testing.assert_array_equal(head[0], head[2])
    assert not np.allclose(head[0], head[1]) and not np.allclose(head[0], head[4])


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


# An ideal fluid: added mass (across each link only) but no drag and no reactive force.
IDEAL = Water().with_options(
    **{
        f"{k}_{f}": 0.0
        for k in ("head", "body", "tail")
        for f in ("normal_drag", "tangential_drag")
    }
)


def _coasting_start(rng, robot):
    """Joint angles (rad) and rates (rad/s): random on the actuated joints, the tail straight
    and at rest."""
    angles = rng.uniform(-0.4, 0.4, 18)
    rates = rng.normal(0, 1.0, 18)
    angles[robot.n_joints :] = rates[robot.n_joints :] = 0.0
    return angles, rates


def _ideal_fluid_flight(dt):
    """Energy (kinetic with added mass + the tail's springs), impulse and angular impulse
    over 1 s of the tailed salamander coasting with free joints (zero motor torque)."""
    robot = morphology.preset("salamander")
    rng = np.random.default_rng(0)
    # The tail starts straight and at rest: its stiffest mode (~2000 rad/s with the water's
    # added mass) is then hardly excited, and the steps resolve the motion that is.
    angles, rates = _coasting_start(rng, robot)
    traj = simulate(
        robot,
        duration=1.0,
        dt=dt,
        mode="torque",
        joint_torques=np.zeros(robot.n_joints),
        water=IDEAL,
        initial_angles=angles,
        initial_velocities=rates,
        initial_head_velocity=[0.1, -0.05, 0.2],
        joint_limits=WIDE,
        energy_model=None,
        record_interval=0.01,
    )
    assert traj.ok.all() and np.all(traj.stop_time == 0.0)  # the stops never acted
    links = pack_links(robot, IDEAL)
    stiffness = np.concatenate([np.zeros(robot.n_joints), robot.tail.stiffness])
    q = np.concatenate([traj.head_pose[0], traj.joint_angles[0]], axis=1)
    qd = np.concatenate([traj.head_velocity[0], traj.joint_velocities[0]], axis=1)
    states = [energy_momentum(links, q[k], qd[k]) for k in range(traj.time.size)]
    spring = 0.5 * (stiffness * traj.joint_angles[0] ** 2).sum(axis=1)
    energy = np.array([s[0] for s in states]) + spring
    return energy, spring, np.array([s[1] for s in states]), np.array([s[2] for s in states])


def test_ideal_fluid_conserves_energy_and_impulse_with_added_mass():
    # With no drag the water only adds mass (Kirchhoff's equations): the energy of body and
    # water and their impulse are first integrals, kept up to the integrator's error, which
    # falls at its second order. Over this 1 s the kinetic energy is ~80 % the water's, the
    # tail's springs store up to 1.3 % of the energy, and the joints bend up to 2 rad.
    runs = {dt: _ideal_fluid_flight(dt) for dt in (5e-4, 2.5e-4)}
    drift = {}
    for dt, (energy, _, momentum, angular) in runs.items():
        drift[dt] = (
            np.max(np.abs(energy - energy[0])) / energy[0],
            np.max(np.linalg.norm(momentum - momentum[0], axis=1)) / np.linalg.norm(momentum[0]),
            np.max(np.abs(angular - angular[0])) / abs(angular[0]),
        )
    assert max(drift[2.5e-4]) < 5e-4
    for k in range(3):
        assert 3.0 < drift[5e-4][k] / drift[2.5e-4][k] < 5.0
    energy, spring, _, _ = runs[2.5e-4]
    assert spring.max() > 20 * 5e-4 * energy[0]  # the springs hold 25 times the tolerance
    robot = morphology.preset("salamander")
    dry = pack_links(robot, VACUUM)
    rng = np.random.default_rng(0)
    angles, rates = _coasting_start(rng, robot)
    q0, qd0 = np.concatenate([np.zeros(3), angles]), np.concatenate([[0.1, -0.05, 0.2], rates])
    wet = energy_momentum(pack_links(robot, IDEAL), q0, qd0)[0]
    assert energy_momentum(dry, q0, qd0)[0] < 0.3 * wet  # added mass: most of the inertia


def _standing_wave_speed(scale, dt, cycles=4):
    """Mean speed (BL/s) of the tailless salamander's centroid over cycles 1-4 of a 1 Hz
    standing wave, its body masses, inertias and added masses multiplied by ``scale``."""
    base = morphology.preset("salamander", tail=False)
    robot = replace(base, modules=tuple(replace(m, mass=scale * m.mass) for m in base.modules))
    water = Water().with_options(head_added_mass=scale, body_added_mass=scale)
    traj = simulate(
        robot,
        duration=float(cycles),
        dt=dt,
        mode="prescribed",
        water=water,
        wave=JointWave(np.linspace(0.1, 0.45, robot.n_joints), np.zeros(robot.n_joints)),
        energy_model=None,
        record_interval=1.0,
    )
    assert traj.ok.all()
    centroid = traj.points[0].mean(axis=1)  # the same phase of the cycle at every record
    return np.linalg.norm(centroid[-1] - centroid[1]) / (cycles - 1) / robot.reference_length


def test_standing_wave_speed_vanishes_with_the_body_inertia_in_drag():
    # Quadratic drag is odd in velocity and a standing wave retraces its shapes: without
    # inertia the head's velocity is the same odd function of the joint rates at each shape,
    # so a stroke and its return cancel and the body does not move. With inertia eps times
    # the real one the speed falls with eps, as eps ln(1/eps): at the stroke's ends every
    # velocity, and with it the drag's damping, vanishes, over times ~sqrt(eps) in which
    # inertia is not negligible (docs/water-checks.md). The passive tail is left off: its
    # lagging bend would make the stroke non-reciprocal. Small eps is stiff (the drag is
    # explicit, its time scale ~0.1 eps s): the steps shrink with it.
    full = _standing_wave_speed(1.0, DEFAULT_DT)
    steps = {0.1: 1e-3, 0.03: 1e-3, 0.01: 5e-4, 0.003: 2e-4}
    speed = {eps: _standing_wave_speed(eps, dt) for eps, dt in steps.items()}
    assert full > 0.05  # BL/s: with its inertia, the salamander's standing wave swims
    values = [full, *speed.values()]
    assert all(a > b for a, b in itertools.pairwise(values))
    assert speed[0.003] < 0.06 * full
    scaled = np.array([u / (eps * np.log(1 / eps)) for eps, u in speed.items()])
    assert scaled.max() < 1.3 * scaled.min()
    # What is measured is the model's, not the integrator's: a halved step changes it little.
    assert abs(_standing_wave_speed(0.01, 2.5e-4) - speed[0.01]) < 0.01 * speed[0.01]
