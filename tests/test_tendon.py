"""Muscle-tendon units (`salamuscle.model.tendon`): Geyer's series-elastic tendon in series with
the Hill fibre, against closed forms written here from the papers, the rigid limit, and
the balance the engine must keep at every recorded instant."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from salamuscle import InputError
from salamuscle.model import morphology, tendon
from salamuscle.model.muscle import V_MAX_PER_L_OPT
from salamuscle.model.parameters import MuscleParameters
from salamuscle.simulate import simulate

F_MAX, L_OPT, W = 50.0, 0.1, 0.56
EPS_REF = 0.04  # Geyer, Seyfarth and Blickhan 2003: the tendon's strain at F_max


def geyer_tendon(l_se: float, l_s: float) -> float:
    strain = (l_se - l_s) / l_s
    return F_MAX * (strain / EPS_REF) ** 2 if strain > 0 else 0.0


def geyer_isometric_fibre(a: float, l: float, l_o: float) -> float:
    """a F_max f_l + F_pe at rest (f_v(0) = 1), Geyer's f_l = exp(ln(0.05) |x|^3)."""
    x = (l - l_o) / (l_o * W)
    passive = F_MAX * x * x if l > l_o else 0.0
    return a * F_MAX * math.exp(math.log(0.05) * abs(x) ** 3) + passive


def isometric_balance(a: float, l_mtu: float, l_o: float, l_s: float) -> float:
    """The fibre length where tendon and resting fibre pull alike (bracketed root), or
    the no-buckling bound l_mtu - l_s where nothing pulls."""

    def residual(x):
        return geyer_tendon(l_mtu - x, l_s) - geyer_isometric_fibre(a, x, l_o)

    low, high = l_mtu - l_s * (1 + 2 * EPS_REF), l_mtu - l_s
    if residual(high) >= 0:
        return high
    return brentq(residual, low, high, xtol=1e-15)


def hold(a: float, l_mtu, ratio: float, dt: float = 2e-3, start: float | None = None):
    """The fibre (m) of a unit held at each length of ``l_mtu`` (m) for one step of ``dt``
    each, stepped as the engine steps it (backward Euler: the new fibre balanced against
    the tendon, its velocity from the length it started at)."""
    fibre_opt, slack = tendon._unit_lengths(L_OPT, ratio)
    lengths = np.atleast_1d(l_mtu)
    x = tendon.passive_fibre_length(lengths[0], L_OPT, ratio, W) if start is None else start
    path = []
    for length in lengths:
        x = tendon.balanced_fibre_kernel(
            False, a, 0.0, 0.0, length, x, x, dt, F_MAX, fibre_opt, slack, W, V_MAX_PER_L_OPT
        )
        path.append(x)
    return np.array(path), fibre_opt, slack


def test_the_tendon_is_geyers_quadratic_and_stores_its_integral():
    l_s = 0.02
    assert tendon.tendon_force(l_s * (1 + EPS_REF), F_MAX, l_s) == pytest.approx(F_MAX)
    assert tendon.tendon_force(l_s * (1 + EPS_REF / 2), F_MAX, l_s) == pytest.approx(F_MAX / 4)
    assert tendon.tendon_force(0.99 * l_s, F_MAX, l_s) == 0.0
    for stretch in (0.01, 0.04, 0.07):
        length = l_s * (1 + stretch)
        stored = quad(lambda x: geyer_tendon(x, l_s), l_s, length)[0]
        assert tendon.tendon_energy(length, F_MAX, l_s) == pytest.approx(stored, rel=1e-9)
    assert tendon.tendon_energy(0.9 * l_s, F_MAX, l_s) == 0.0
    assert tendon.tendon_energy(0.05, F_MAX, 0.0) == 0.0  # a rigid tendon stores nothing


@pytest.mark.parametrize("ratio", [0.1, 0.5, 2.0])
@pytest.mark.parametrize("stretch", [0.95, 1.1, 1.3])
def test_a_passive_unit_rests_where_tendon_and_parallel_element_balance(ratio, stretch):
    fibre_opt, slack = tendon._unit_lengths(L_OPT, ratio)
    l_mtu = stretch * L_OPT
    expected = isometric_balance(0.0, l_mtu, fibre_opt, slack)
    assert tendon.passive_fibre_length(l_mtu, L_OPT, ratio, W) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("activation", [0.3, 1.0])
@pytest.mark.parametrize("stretch", [0.9, 1.0, 1.15])
def test_an_active_isometric_unit_settles_on_the_closed_form(activation, stretch):
    """Held at one length and fully or partly active, the fibre shortens, stretching the
    tendon, until F_se(l_mtu - l_ce) = a F_max f_l(l_ce) + F_pe(l_ce)."""
    ratio = 0.5
    l_mtu = stretch * L_OPT
    path, fibre_opt, slack = hold(activation, np.full(1500, l_mtu), ratio)
    expected = isometric_balance(activation, l_mtu, fibre_opt, slack)
    assert path[-1] == pytest.approx(expected, abs=1e-9)
    force = geyer_tendon(l_mtu - path[-1], slack)
    assert force == pytest.approx(geyer_isometric_fibre(activation, path[-1], fibre_opt), rel=1e-6)
    assert path[0] > path[-1] + 1e-4  # it got there by shortening over time, not at once


def test_a_quick_stretch_is_taken_by_the_tendon_first():
    """An active isometric unit stretched by 0.1 mm within 2 ms: the fibre, which resists
    lengthening through its force-velocity curve (slope 19.4 F_max / v_max at rest), takes
    about 1 % of it and the tendon the rest, so the force jumps by the tendon's law; held
    there, the fibre gives and the force relaxes to the new length's closed form. (A
    stretch of 2 mm would be the fibre's: its eccentric force saturates near 1.5 F_max.)"""
    ratio = 1.0
    l0, stretch = 1.0 * L_OPT, 1e-4
    settled, fibre_opt, slack = hold(1.0, np.full(1500, l0), ratio)
    x0 = settled[-1]
    jump, _, _ = hold(1.0, [l0 + stretch], ratio, start=x0)
    fibre_share = (jump[0] - x0) / stretch
    assert 0.0 < fibre_share < 0.03
    before = geyer_tendon(l0 - x0, slack)
    after = geyer_tendon(l0 + stretch - jump[0], slack)
    all_in_tendon = geyer_tendon(l0 + stretch - x0, slack)
    assert after - before > 0.95 * (all_in_tendon - before)
    relaxed, _, _ = hold(1.0, np.full(3000, l0 + stretch), ratio, start=jump[0])
    expected = isometric_balance(1.0, l0 + stretch, fibre_opt, slack)
    assert relaxed[-1] == pytest.approx(expected, abs=1e-8)
    assert geyer_tendon(l0 + stretch - relaxed[-1], slack) < after


def _shipped_with_ratios(ratios):
    from salamuscle.io.parameter_file import default_set

    robot = morphology.preset("salamander")
    fit = default_set(robot, 1.0).parameters(robot)
    n = len(ratios)
    return robot, MuscleParameters(
        np.repeat(fit.f_max, n, 0),
        np.repeat(fit.l_opt, n, 0),
        np.repeat(fit.r, n, 0),
        np.repeat(fit.time_lag, n, 0),
        tendon_ratio=np.repeat(np.asarray(ratios, dtype=float)[:, None], robot.n_joints, 1),
    )


def test_short_tendons_tend_to_the_rigid_muscle_and_zero_is_it():
    """In one batch: a set with ratio 0 among sets with tendons is the rigid muscle's run
    (to round-off), and the shipped fit's joint angles approach it as the tendon shortens.
    The approach is measured at 1 ms: at 2 ms the two formulations' own step errors differ
    by 0.003 rad (ratio 0.001: 0.0039 rad from the rigid run at 2 ms, 0.0015 at 1 ms,
    0.0010 at 0.5 ms), as large as the gaps themselves."""
    ratios = [0.0, 0.001, 0.01, 0.1]
    robot, params = _shipped_with_ratios(ratios)
    traj = simulate(robot, params, duration=4.0)
    rigid = simulate(robot, params.select(0), duration=4.0)
    assert traj.joint_angles[0] == pytest.approx(rigid.joint_angles[0], abs=1e-9)
    traj = simulate(robot, params, duration=4.0, dt=1e-3, record_muscles=False)
    late = traj.time >= 2.0
    theta = traj.joint_angles[:, late, : robot.n_joints]
    gaps = [np.abs(theta[p] - theta[0]).max() for p in range(1, len(ratios))]
    assert gaps[0] < 0.003
    assert gaps[0] < gaps[1] < gaps[2]
    assert gaps[2] > 0.01  # a tendon of a tenth of the fibre is not rigid


def test_the_engine_keeps_tendon_and_fibre_in_balance():
    """At every recorded instant of a swim with tendons, the recorded force is the
    tendon's at the unit's length less the fibre's (l = d -+ r tan(theta/2)), and the
    fibre, at its recorded activation, length and velocity, pulls the same."""
    from salamuscle.model.muscle import muscle_force

    robot, params = _shipped_with_ratios([0.3])
    traj = simulate(robot, params, duration=3.0, record_interval=0.01)
    assert traj.ok.all()
    d = robot.segment_lengths
    t_half = np.tan(0.5 * traj.actuated_angles[0])
    r = params.r[0]
    unit = np.stack([d - r * t_half, d + r * t_half], axis=-1)
    fibre = traj.muscle_length[0]
    slack = (params.l_opt - params.fibre_optimum)[0][:, None]
    strain = np.clip((unit - fibre - slack) / slack, 0.0, None)
    tendon_force = params.f_max[0][:, None] * (strain / EPS_REF) ** 2
    force = traj.muscle_force[0]
    assert force == pytest.approx(tendon_force, rel=1e-6, abs=1e-6)
    assert force.max() > 10.0
    pulls = muscle_force(
        traj.activation[0],
        fibre,
        traj.muscle_velocity[0],
        params.f_max[0][:, None],
        params.fibre_optimum[0][:, None],
        traj.inputs.w,
    )
    # The balance holds at the end of each step with the activation that step used; the
    # recorded one is that at the step's start, a step earlier.
    assert np.abs(force - pulls).max() < 0.05 * force.max()
    assert np.allclose(traj.unit_length[0], unit)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (-0.1, "tendon_ratio must lie in"),
        (50.0, "tendon_ratio must lie in"),
        (1e-4, "tendon_ratio must be 0 .* or at least 0.001"),
        (np.nan, "tendon_ratio must be finite"),
    ],
)
def test_a_bad_tendon_ratio_is_refused_in_one_sentence(value, message):
    with pytest.raises(InputError, match=message):
        dataclasses.replace(MuscleParameters.uniform(8), tendon_ratio=value)


def test_tendon_spaces_open_one_ratio_per_joint_or_one_for_the_body():
    from salamuscle.fitting.spaces import thesis_space

    robot = morphology.preset("salamander")
    full = thesis_space("full+tendon", robot)
    assert full.dimension == 4 * 8 + 1
    assert full.names[24:32] == [f"tendon_ratio[{j}]" for j in range(1, 9)]
    profile = thesis_space("profile+tissue+tendon", robot)
    assert profile.names[-4:] == [
        "tissue_stiffness_profile",
        "tissue_damping_profile",
        "tendon_ratio",
        "time_lag",
    ]
    unit = np.full((2, profile.dimension), 0.5)
    unit[1, -2] = 0.0005  # the range's stiffest sliver is the rigid tendon
    ratio = profile.decode(unit).tendon_ratio
    assert ratio[0] == pytest.approx(np.full(8, 0.5))
    assert not ratio[1].any()
    with pytest.raises(InputError, match="twice"):
        thesis_space("full+tendon+tendon", robot)


def test_the_robot_head_applies_the_tissue():
    from salamuscle.robot.drive import Drive

    robot = morphology.preset("salamander")
    theta, rate = np.linspace(-0.2, 0.2, 8), np.linspace(0.5, -0.5, 8)
    # The law's torque at the measured state (the implicit law then holds it, test_head_law).
    bare = Drive(robot, "passive", law="explicit").step(0.0, 0.01, theta, rate).torque
    tissue = MuscleParameters.uniform(8, tissue_stiffness=0.7, tissue_damping=0.05)
    with_tissue = (
        Drive(robot, "passive", tissue, law="explicit").step(0.0, 0.01, theta, rate).torque
    )
    assert with_tissue == pytest.approx(bare - 0.7 * theta - 0.05 * rate, abs=1e-12)


def test_a_tendon_fit_refuses_the_extrapolated_integrator_before_it_starts():
    from salamuscle.fitting.objective import Objective
    from salamuscle.fitting.spaces import thesis_space
    from salamuscle.model.target import thesis_target

    robot = morphology.preset("salamander")
    with pytest.raises(InputError, match="opens tendons"):
        Objective(robot, thesis_space("full+tendon", robot), thesis_target(),
                  integrator="extrapolated")  # fmt: skip


def test_only_the_contractile_elements_cost_metabolic_energy():
    """With tendons the energy model is charged for the fibres' own lengths, speeds and
    active force (Umberger 2010, recomputed here from the recorded fibre), not for the
    unit's: the tendon's stretch and recoil cost nothing."""
    from salamuscle.model.energy import metabolic_rate
    from salamuscle.model.muscle import contractile_force

    robot, params = _shipped_with_ratios([0.5])
    traj = simulate(robot, params, duration=3.0, record_interval=0.01)
    late = traj.time >= 1.0
    fibre_l, fibre_v = traj.muscle_length[0, late], traj.muscle_velocity[0, late]
    f_max, l_o = params.f_max[0][:, None], params.fibre_optimum[0][:, None]
    activation, stimulation = traj.activation[0, late], traj.stimulation[0, late]

    def charged(length, velocity):
        f_ce = contractile_force(activation, length, velocity, f_max, l_o, traj.inputs.w)
        return metabolic_rate(
            "umberger2010", stimulation, activation, length, velocity, f_ce,
            traj.muscle_force[0, late], f_max, l_o, traj.inputs.w,
        )["total"]  # fmt: skip

    recorded = traj.energy_rate[0, late]
    assert recorded == pytest.approx(charged(fibre_l, fibre_v), rel=1e-9, abs=1e-9)
    unit_v = -np.gradient(traj.unit_length[0, late], traj.time[late], axis=0)  # shortening > 0
    assert (
        np.abs(recorded - charged(traj.unit_length[0, late], unit_v)).max()
        > 0.05 * np.abs(recorded).max()
    )
