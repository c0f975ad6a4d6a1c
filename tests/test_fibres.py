"""Slow and fast fibres (`salamuscle.model.fibres`, thesis 6.3.1): two contractile populations
per muscle, recruited slow first, against closed forms of Zajac's activation and Geyer's
force-velocity curve written here."""

import dataclasses
import math

import numpy as np
import pytest

from salamuscle import InputError
from salamuscle.model import morphology
from salamuscle.model.emg import Stimulation
from salamuscle.model.fibres import FAST_SPEED_RATIO, fibre_state_kernel, recruitment
from salamuscle.model.muscle import B_ACTIVATION, T_ACTIVATION, V_MAX_PER_L_OPT
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.water import VACUUM
from salamuscle.simulate import simulate


def geyer_fv(v: float, v_max: float) -> float:
    if v > 0:
        return max((v_max - v) / (v_max + 5.0 * v), 0.0)
    return 1.5 + 0.5 * (v_max + v) / (7.56 * 5.0 * v - v_max)


def test_recruitment_takes_the_slow_fibres_first():
    """The size principle: at every stimulation below full, more of the slow fibres are
    recruited than of the fast; none at 0, all at 1."""
    assert recruitment(0.0) == (0.0, 0.0)
    assert recruitment(1.0) == pytest.approx((1.0, 1.0))
    for u in np.linspace(0.05, 0.95, 19):
        slow, fast = recruitment(u)
        assert slow > u > fast > 0.0
    assert recruitment(0.5) == pytest.approx((math.sqrt(0.5), 1 - math.sqrt(0.5)))


@pytest.mark.parametrize("v_over_vmax", [-0.8, -0.1, 0.0, 0.1, 0.4, 0.9, 1.5])
def test_two_populations_pull_as_their_shares_at_their_own_speeds(v_over_vmax):
    f_max, l_opt, w, fast = 40.0, 0.09, 0.56, 0.3
    l, a_slow, a_fast = 0.1, 0.8, 0.5
    v_max = V_MAX_PER_L_OPT * l_opt
    v = v_over_vmax * v_max
    x = (l - l_opt) / (l_opt * w)
    fl = math.exp(math.log(0.05) * abs(x) ** 3)
    active = (
        f_max
        * fl
        * (
            (1 - fast) * a_slow * geyer_fv(v, v_max)
            + fast * a_fast * geyer_fv(v, FAST_SPEED_RATIO * v_max)
        )
    )
    f_ce, f_pe, _, _ = fibre_state_kernel(
        True, a_slow, a_fast, fast, l, v, f_max, l_opt, w, V_MAX_PER_L_OPT
    )
    assert f_ce == pytest.approx(active, rel=1e-12)
    assert f_pe == pytest.approx(f_max * x * x, rel=1e-12)
    one = fibre_state_kernel(False, a_slow, a_fast, fast, l, v, f_max, l_opt, w, V_MAX_PER_L_OPT)
    assert one[0] == pytest.approx(f_max * fl * a_slow * geyer_fv(v, v_max), rel=1e-12)


@pytest.mark.parametrize("fast", [None, 0.0, 0.4, 1.0])
@pytest.mark.parametrize("u", [0.5, 1.0])
def test_the_engine_activates_each_population_with_its_own_time_constant(fast, u):
    """A stimulation held at u from t = 0: each population follows Zajac's closed form
    a(t) = a_inf (1 - exp(-(B + (1 - B) u_i) t / T_i)) at its recruited u_i, the slow with
    T_act and the fast with half of it; the recorded activation is their F_max-weighted
    mean. Without a fast fraction the muscle is the thesis' one population, driven by u
    itself."""
    robot = morphology.preset("salamander", tail=False)
    n = robot.n_joints
    time = np.arange(0.0, 0.101, 0.001)
    stimulation = Stimulation(time, np.full((time.size, n, 2), u))
    params = dataclasses.replace(MuscleParameters.uniform(n), fast_fraction=fast)
    traj = simulate(robot, params, stimulation, 0.08, 1e-3, water=VACUUM, record_interval=1e-3)

    def zajac(u_i, t_act, t):
        rate = (B_ACTIVATION + (1 - B_ACTIVATION) * u_i) / t_act
        return u_i / (B_ACTIVATION + (1 - B_ACTIVATION) * u_i) * (1 - np.exp(-rate * t))

    u_slow, u_fast = recruitment(u)
    t = traj.time
    if fast is None:
        expected = zajac(u, T_ACTIVATION, t)
    else:
        expected = (1 - fast) * zajac(u_slow, T_ACTIVATION, t) + fast * zajac(
            u_fast, T_ACTIVATION / 2, t
        )
    recorded = traj.activation[0, :, 3, 0]
    # The engine records the activation a force evaluation used: that of the step's end.
    assert recorded[1:] == pytest.approx(expected[1:], abs=1e-9)


def test_all_slow_fibres_are_not_the_one_population():
    """phi = 0 is a muscle of slow fibres recruited by sin(pi u / 2): a model of its own,
    which the default (no fast fraction) is not."""
    robot = morphology.preset("salamander")
    one = MuscleParameters.uniform(robot.n_joints)
    assert not one.has_fibre_types and one.select(0).fast_fraction is None
    two = dataclasses.replace(one, fast_fraction=0.0)
    assert two.has_fibre_types
    a, b = simulate(robot, one, duration=2.0), simulate(robot, two, duration=2.0)
    assert np.abs(a.joint_angles - b.joint_angles).max() > 1e-3


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (-0.1, "fast_fraction must lie in"),
        (1.5, "fast_fraction must lie in"),
        (np.nan, "fast_fraction must be finite"),
        (np.ones((1, 3)), "shape"),
    ],
)
def test_a_fibre_split_outside_0_1_is_refused_in_one_sentence(value, message):
    with pytest.raises(InputError, match=message):
        dataclasses.replace(MuscleParameters.uniform(8), fast_fraction=value)


def test_300_random_sets_of_the_widest_space_stay_finite():
    """Tissue, tendons and fibre types all open, corners of the box included."""
    from salamuscle.fitting.spaces import thesis_space

    robot = morphology.preset("salamander")
    space = thesis_space("full+tissue+tendon+fibres", robot)
    assert space.names[-9:-1] == [f"fast_fraction[{j}]" for j in range(1, 9)]
    unit = np.random.default_rng(23).uniform(size=(300, space.dimension))
    unit[:8] = np.round(unit[:8])
    params = space.decode(unit)
    assert params.has_fibre_types and params.has_tendons
    traj = simulate(robot, params, duration=3.0, record_muscles=False)
    assert traj.ok.all()
    assert np.isfinite(traj.joint_angles).all()


def test_an_extended_set_scores_the_same_fitted_exported_and_swum(tmp_path):
    """Fit, parameter file and swim carry tendons and fibre types alike: the objective's
    error of a set of profile+tissue+tendon+fibres equals the swim's error of the same set
    read back from the file it is exported to."""
    from salamuscle.fitting.objective import Objective
    from salamuscle.fitting.spaces import thesis_space
    from salamuscle.io.parameter_file import read_parameters, write_parameters
    from salamuscle.model.target import thesis_target
    from salamuscle.swim import prepare_swim, simulate_swim

    robot = morphology.preset("salamander")
    space = thesis_space("profile+tissue+tendon+fibres", robot)
    unit = np.random.default_rng(8).uniform(0.2, 0.6, (1, space.dimension))
    objective = Objective(
        robot, space, thesis_target(), duration=3.0, transient=1.0, dt=2e-3, integrator="bdf2"
    )
    fitted = objective.evaluate(unit).error[0]
    path = write_parameters(space.decode(unit), tmp_path / "p.toml")
    text = path.read_text()
    assert "tendon_ratio = " in text and "fast_fraction = " in text
    params = read_parameters(path, 8)
    setup = prepare_swim(robot, params, 1.0, 3.0, 2e-3, transient=1.0)
    assert simulate_swim(setup)[1].error == pytest.approx(fitted, rel=1e-12)
