"""The public entry simulate(): what it records, its consistency with the muscle and joint
equations, robustness over the thesis' parameter box, memory, and bad input."""

import numpy as np
import pytest

from salamuscle import InputError
from salamuscle.model import joint, morphology, muscle
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import ReconstructedEMG, RecordedEMG
from salamuscle.model.parameters import MuscleParameters
from salamuscle.simulate import DEFAULT_DT, simulate

ROBOT = morphology.preset("salamander")


def full_box(n_sets, rng):
    shape = (n_sets, 8)
    return MuscleParameters(
        f_max=rng.uniform(0.0, 200.0, shape),
        l_opt=rng.uniform(0.095 * 0.724, 0.095 * 1.615, shape),
        r=rng.uniform(0.001, 0.0633 * 1.105 * 2, shape),
        time_lag=rng.uniform(0.0, 1.0, n_sets),
    )


@pytest.mark.slow
def test_hundreds_of_random_full_box_sets_stay_finite_for_10_s():
    traj = simulate(
        ROBOT,
        full_box(300, np.random.default_rng(11)),
        duration=10.0,
        record_muscles=False,
        energy_model=None,
    )
    assert traj.ok.all()
    assert np.isfinite(traj.joint_angles).all() and np.isfinite(traj.head_pose).all()
    assert np.abs(traj.joint_angles).max() < np.pi / 2 + 0.2  # the stops hold


def test_default_step_agrees_with_a_fine_step_of_another_integrator():
    # The default (BDF2) against Richardson-extrapolated Euler at an eighth of the step.
    params = full_box(16, np.random.default_rng(4))
    kwargs = {"duration": 6.0, "record_muscles": False, "energy_model": None}
    default = simulate(ROBOT, params, **kwargs)
    fine = simulate(ROBOT, params, dt=DEFAULT_DT / 8, integrator="extrapolated", **kwargs)
    keep = default.time >= 3.0
    assert np.array_equal(default.time, fine.time)

    def amplitude(traj):
        angles = traj.actuated_angles[:, keep]
        return (angles.max(axis=1) - angles.min(axis=1)) / 2

    error = np.abs(amplitude(default) - amplitude(fine)) / amplitude(fine)
    assert np.median(error) < 0.01
    travelled = np.linalg.norm(fine.head_pose[:, -1, :2] - fine.head_pose[:, 0, :2], axis=1)
    gap = np.linalg.norm(default.head_pose[:, -1, :2] - fine.head_pose[:, -1, :2], axis=1)
    assert np.median(gap / travelled) < 0.02


def test_recorded_muscle_quantities_follow_the_equations():
    params = MuscleParameters.uniform(8, f_max=40.0, l_opt=0.09, r=0.08, n_sets=2, time_lag=0.0)
    traj = simulate(ROBOT, params, duration=3.0, energy_model="umberger2010")
    w = joint.rescaled_w()
    theta = traj.actuated_angles[0]
    l_left, l_right = joint.muscle_lengths(theta, 0.095, 0.08)
    np.testing.assert_allclose(traj.muscle_length[0, :, :, 0], l_left, atol=1e-12)
    np.testing.assert_allclose(traj.muscle_length[0, :, :, 1], l_right, atol=1e-12)
    v_left, _ = joint.muscle_velocities(theta, traj.joint_velocities[0, :, :8], 0.08)
    np.testing.assert_allclose(traj.muscle_velocity[0, :, :, 0], v_left, atol=1e-12)
    force = muscle.muscle_force(
        traj.activation[0], traj.muscle_length[0], traj.muscle_velocity[0], 40.0, 0.09, w
    )
    np.testing.assert_allclose(traj.muscle_force[0], force, rtol=1e-9, atol=1e-9)
    torque = joint.joint_torque(force[..., 0], force[..., 1], 0.08)
    np.testing.assert_allclose(traj.joint_torque[0, :, :8], torque, rtol=1e-9, atol=1e-9)
    # Tail joints carry their springs: tau = -k theta.
    k = np.array(ROBOT.tail.stiffness)
    np.testing.assert_allclose(
        traj.joint_torque[0, :, 8:], -k * traj.joint_angles[0, :, 8:], atol=1e-9
    )
    assert (traj.energy_rate >= 0).all() and (traj.energy > 0).all()
    # Identical sets give identical trajectories: particles do not leak into each other.
    np.testing.assert_array_equal(traj.joint_angles[0], traj.joint_angles[1])


def test_activation_follows_the_reconstructed_emg():
    pattern = ReconstructedEMG.for_robot(ROBOT)
    traj = simulate(ROBOT, duration=2.0, dt=1e-3, record_interval=1e-3, energy_model=None)
    u = pattern.at(traj.time)
    a = traj.activation[0]
    # a rises where u > a and decays where u = 0 (Zajac, T_act = 10 ms).
    rising = u > a + 0.05
    assert np.all(np.diff(a, axis=0)[rising[:-1]] > 0)
    assert a.max() < 0.8 / 0.84 + 1e-9


def test_recorded_emg_drives_the_same_motion_as_the_pattern(tmp_path):
    pattern = ReconstructedEMG.for_robot(ROBOT)
    time = np.arange(0, 2.0005, 0.0005)
    u = pattern.at(time)
    header = "time," + ",".join(f"{s}_{j}" for j in range(1, 9) for s in ("left", "right"))
    table = np.column_stack([time, u.reshape(time.size, -1)])
    path = tmp_path / "emg.csv"
    np.savetxt(path, table, delimiter=",", header=header, comments="")
    recorded = simulate(
        ROBOT, stimulation=RecordedEMG.from_csv(path), duration=2.0, dt=5e-4, energy_model=None
    )
    bursts = simulate(ROBOT, stimulation=pattern, duration=2.0, dt=5e-4, energy_model=None)
    np.testing.assert_allclose(recorded.joint_angles, bursts.joint_angles, atol=2e-3)


def test_two_hundred_sets_for_ten_seconds_fit_in_2_gib():
    traj = simulate(ROBOT, full_box(200, np.random.default_rng(2)), duration=10.0)
    total = sum(v.nbytes for v in vars(traj).values() if isinstance(v, np.ndarray))
    assert total < 2 * 2**30
    assert traj.time.size == 1001  # every 10 ms by default


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"duration": -1.0}, "duration must be > 0"),
        ({"dt": 0.0}, "dt must be > 0"),
        ({"mode": "swim"}, "mode must be one of"),
        ({"mode": "pd"}, "needs a joint wave"),
        ({"params": MuscleParameters.uniform(5)}, "for 5 joints"),
        ({"energy_model": "margaria"}, "energy model"),
        ({"initial_angles": np.full(18, 2.0)}, "initial joint angles"),
        ({"integrator": "rk4"}, "integrator"),
        ({"velocity": "finite-difference"}, "integrator='euler'"),
    ],
)
def test_bad_input_is_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        simulate(ROBOT, **{"duration": 0.1, **kwargs})


def test_bad_muscle_parameters():
    with pytest.raises(InputError, match="f_max"):
        MuscleParameters.uniform(8, f_max=-1.0)
    with pytest.raises(InputError, match="l_opt"):
        MuscleParameters(np.ones((1, 8)), np.zeros((1, 8)), np.ones((1, 8)), np.zeros(1))
    with pytest.raises(InputError, match="one shape"):
        MuscleParameters(np.ones((1, 8)), np.ones((1, 7)), np.ones((1, 8)), np.zeros(1))


def test_thesis_finite_difference_velocity_and_euler_activation_run():
    traj = simulate(
        ROBOT,
        duration=2.0,
        dt=5e-4,
        integrator="euler",
        velocity="finite-difference",
        activation="euler",
        energy_model=None,
    )
    assert traj.ok.all()


def test_a_sampled_stimulation_must_cover_the_run():
    short = ReconstructedEMG.for_robot(ROBOT).sample(1.0, 0.01)
    assert simulate(ROBOT, stimulation=short, duration=1.0, energy_model=None).ok.all()
    with pytest.raises(InputError, match="covers 0 to 1 s"):
        simulate(ROBOT, stimulation=short, duration=2.0)


@pytest.mark.parametrize(
    ("integrator", "extra", "cpg"),
    [
        ("bdf2", {}, False),
        ("euler", {}, False),
        (
            "bdf2",
            {"tendon_ratio": np.full((4, 8), 0.5), "fast_fraction": np.full((4, 8), 0.4)},
            False,
        ),
        ("bdf2", {}, True),
    ],
)
def test_leaving_the_torques_unrecorded_changes_no_motion(integrator, extra, cpg):
    # Recording reads the state and never writes it: the kinematics and the energy of a run
    # whose records skip the force evaluations (BDF2's first step then has no stage at the
    # initial state) are those of the full record, bit for bit.
    base = full_box(4, np.random.default_rng(7))
    params = MuscleParameters(base.f_max, base.l_opt, base.r, base.time_lag, **extra)
    kwargs = {"duration": 1.5, "record_muscles": False, "integrator": integrator}
    if cpg:
        kwargs["stimulation"] = CPG.for_robot(ROBOT, 1.0)
    full = simulate(ROBOT, params, **kwargs)
    bare = simulate(ROBOT, params, record_torques=False, **kwargs)
    assert bare.joint_torque.shape == (4, 0, full.joint_angles.shape[2])
    assert full.joint_torque.shape[1] == full.time.size
    for name in ("head_pose", "head_velocity", "joint_angles", "joint_velocities", "points"):
        assert np.array_equal(getattr(full, name), getattr(bare, name)), name
    assert np.array_equal(full.energy, bare.energy)
    assert np.array_equal(full.step_oscillation, bare.step_oscillation)
    assert "torque_1_nm" not in bare.table(0) and "torque_1_nm" in full.table(0)


def test_a_one_block_call_runs_on_one_thread_and_gives_the_threads_back():
    # A batch of one block needs one thread (waking the others costs a short call as much
    # as its steps); the caller's setting is restored, and the result does not depend on it.
    import numba

    before = numba.get_num_threads()
    params = full_box(3, np.random.default_rng(5))
    kwargs = {"duration": 0.5, "record_muscles": False}
    alone = simulate(ROBOT, params, **kwargs)
    assert numba.get_num_threads() == before
    wide = simulate(ROBOT, params.select(np.arange(21) % 3), **kwargs)  # two blocks
    assert np.array_equal(alone.joint_angles, wide.joint_angles[:3])
