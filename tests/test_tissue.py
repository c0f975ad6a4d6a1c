"""The joints' parallel tissue (thesis fig. 6.2): a linear torsional spring and damper per
joint and set, beside the muscles."""

import dataclasses
import math

import numpy as np
import pytest

from salamuscle import InputError
from salamuscle.model import morphology
from salamuscle.model.morphology import Module, Robot
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import VACUUM
from salamuscle.simulate import simulate

# Two equal boxes (0.1 x 0.04 m, 0.2 kg), joined: each one's inertia about its centre (kg m^2).
LINK = Module("body", 0.1, 0.04, 0.05, 0.2)
PAIR_INERTIA = 0.2 * (0.1**2 + 0.04**2) / 12


def _free_pair_swing(k: float, c: float, duration: float):
    """Time (s) and joint angle (rad) of two equal free links in vacuum on a tissue spring
    ``k`` and damper ``c``, released bent by 0.02 rad."""
    robot = Robot("pair", (dataclasses.replace(LINK, kind="head"), LINK))
    params = MuscleParameters.uniform(1, tissue_stiffness=k, tissue_damping=c)
    traj = simulate(
        robot,
        params,
        duration=duration,
        dt=1e-4,
        mode="torque",
        joint_torques=[0.0],
        water=VACUUM,
        initial_angles=[0.02],
        record_interval=1e-4,
    )
    return traj.time, traj.joint_angles[0, :, 0]


def test_two_equal_links_on_a_tissue_spring_oscillate_at_the_analytic_frequency():
    """Two equal free links bent symmetrically turn about their own centres (the centre of
    mass stays put): 2 I_c phi'' = -4 k phi with theta = 2 phi, so omega^2 = 2 k / I_c,
    I_c = m (L^2 + w^2)/12 for a box about its centre."""
    k = 0.3
    time, theta = _free_pair_swing(k, 0.0, 2.0)
    crossings = time[1:][(theta[1:] < 0) & (theta[:-1] >= 0)]
    period = np.diff(crossings).mean()
    assert period == pytest.approx(2 * math.pi / math.sqrt(2 * k / PAIR_INERTIA), rel=1e-3)
    assert np.abs(theta).max() == pytest.approx(0.02, rel=1e-3)  # undamped


def test_tissue_damper_decays_the_oscillation_at_the_analytic_rate():
    """With a damper c as well, the symmetric mode decays as exp(-c t / I_c)
    (2 I_c phi'' = -4 k phi - 4 c phi')."""
    c = 2e-4
    time, theta = _free_pair_swing(0.3, c, 1.0)
    peaks = (theta[1:-1] > theta[:-2]) & (theta[1:-1] > theta[2:])
    rate = -np.polyfit(time[1:-1][peaks], np.log(theta[1:-1][peaks]), 1)[0]
    assert rate == pytest.approx(c / PAIR_INERTIA, rel=2e-2)


def test_the_recorded_torque_is_the_muscles_plus_the_tissue():
    robot = morphology.preset("salamander")
    n = robot.n_joints
    rng = np.random.default_rng(3)
    k, c = rng.uniform(0.1, 2.0, (1, n)), rng.uniform(0.01, 0.2, (1, n))
    params = dataclasses.replace(
        MuscleParameters.uniform(n, f_max=60.0), tissue_stiffness=k, tissue_damping=c
    )
    traj = simulate(robot, params, duration=2.0)
    theta = traj.joint_angles[0, :, :n]
    muscles = (traj.muscle_force[0, :, :, 0] - traj.muscle_force[0, :, :, 1]) * 0.095 / 2
    tissue = -k * theta - c * traj.joint_velocities[0, :, :n]
    assert np.abs(tissue).max() > 0.05
    assert traj.joint_torque[0, :, :n] == pytest.approx(muscles + tissue, rel=1e-9, abs=1e-12)


def test_without_tissue_nothing_changes():
    robot = morphology.preset("salamander")
    base = MuscleParameters.uniform(robot.n_joints, n_sets=2)
    with_zero = MuscleParameters.uniform(robot.n_joints, n_sets=2, tissue_stiffness=0.0)
    a, b = simulate(robot, base, duration=1.0), simulate(robot, with_zero, duration=1.0)
    assert not base.has_tissue
    assert np.array_equal(a.joint_angles, b.joint_angles)
    stiff = dataclasses.replace(base, tissue_stiffness=np.full((2, robot.n_joints), 1.0))
    assert stiff.has_tissue and stiff.select(1).tissue_stiffness.shape == (1, robot.n_joints)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("tissue_stiffness", -0.1, "tissue_stiffness must lie in"),
        ("tissue_stiffness", 5000.0, "tissue_stiffness must lie in"),
        ("tissue_damping", 50.0, "tissue_damping must lie in"),
        ("tissue_damping", np.nan, "tissue_damping must be finite"),
        ("tissue_stiffness", np.ones((1, 3)), "shape"),
    ],
)
def test_bad_tissue_is_refused_in_one_sentence(field, value, message):
    with pytest.raises(InputError, match=message):
        dataclasses.replace(MuscleParameters.uniform(8), **{field: value})


def test_a_tissue_set_scores_the_same_fitted_exported_and_swum(tmp_path):
    """Fit, parameter file and swim carry the tissue alike: the objective's error of a set
    from the full+tissue space equals the swim's error of the same set read back from the
    file it is exported to, and leaving the tissue out changes it."""
    from salamuscle.fitting.objective import Objective
    from salamuscle.fitting.spaces import thesis_space
    from salamuscle.io.parameter_file import read_parameters, write_parameters
    from salamuscle.model.target import thesis_target
    from salamuscle.swim import prepare_swim, simulate_swim

    robot = morphology.preset("salamander")
    space = thesis_space("full+tissue", robot)
    unit = np.random.default_rng(5).uniform(0.3, 0.7, (1, space.dimension))
    objective = Objective(
        robot, space, thesis_target(), duration=3.0, transient=1.0, dt=2e-3, integrator="bdf2"
    )
    fitted = objective.evaluate(unit).error[0]
    params = read_parameters(write_parameters(space.decode(unit), tmp_path / "p.toml"), 8)
    assert params.has_tissue
    setup = prepare_swim(robot, params, 1.0, 3.0, 2e-3, transient=1.0)
    assert simulate_swim(setup)[1].error == pytest.approx(fitted, rel=1e-12)
    bare = dataclasses.replace(params, tissue_stiffness=None, tissue_damping=None)
    setup = prepare_swim(robot, bare, 1.0, 3.0, 2e-3, transient=1.0)
    assert abs(simulate_swim(setup)[1].error - fitted) > 1e-3


def test_300_random_sets_of_the_widest_tissue_space_stay_finite():
    from salamuscle.fitting.spaces import thesis_space

    robot = morphology.preset("salamander")
    space = thesis_space("full+tissue", robot)
    unit = np.random.default_rng(11).uniform(size=(300, space.dimension))
    unit[:8] = np.round(unit[:8])  # corners of the box too
    traj = simulate(robot, space.decode(unit), duration=3.0, record_muscles=False)
    assert traj.ok.all()
    assert np.isfinite(traj.joint_angles).all()
