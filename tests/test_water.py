"""Hydrodynamic coefficients per link, from their definitions."""

import math

import pytest

from salamuscle import InputError
from salamuscle.model import morphology
from salamuscle.model.water import VACUUM, Water, link_hydrodynamics


def test_body_module_coefficients():
    robot = morphology.preset("salamander")
    hydro = link_hydrodynamics(robot, Water())
    # 1/2 rho C S with S = 0.095 x 0.056 m and C = 2.567: the ODE plugin's ~6.8 N s^2/m^2.
    assert hydro.normal_drag[2] == pytest.approx(0.5 * 1000 * 2.567 * 0.095 * 0.056)
    assert hydro.normal_drag[2] == pytest.approx(6.83, abs=0.01)
    added = 1000 * math.pi * 0.056**2 / 4 * 0.095
    assert hydro.added_mass_normal[2] == pytest.approx(added)
    assert hydro.added_inertia[2] == pytest.approx(added * 0.095**2 / 12)


def test_tail_plate_carries_tens_of_times_its_mass_of_water():
    robot = morphology.preset("salamander")
    hydro = link_hydrodynamics(robot, Water())
    plate = robot.tail.segments[0]
    ratio = hydro.added_mass_normal[-1] / plate.mass
    assert 30 < ratio < 60  # MODEL.md: ~46x


def test_vacuum_and_options():
    robot = morphology.preset("fish")
    assert not link_hydrodynamics(robot, VACUUM).normal_drag.any()
    water = Water().with_options(body_normal_drag=3.1, density=1025.0)
    assert water.body.normal_drag == 3.1 and water.head.normal_drag == 2.567
    assert water.density == 1025.0
    with pytest.raises(InputError, match="unknown water option"):
        Water().with_options(fin_drag=1.0)
    with pytest.raises(InputError, match="normal_drag"):
        Water().with_options(tail_normal_drag=-1.0)


def test_reactive_term_belongs_to_the_tail_tip_alone():
    robot = morphology.preset("salamander")
    tip = robot.tail.segments[-1]
    off = link_hydrodynamics(robot, Water())
    on = link_hydrodynamics(robot, Water(reactive=0.5))
    assert not off.reactive_mass.any()
    # Half of Lighthill's m = rho pi h^2/4 (kg/m) at the trailing edge, nothing elsewhere.
    assert on.reactive_mass[-1] == pytest.approx(0.5 * 1000 * math.pi * tip.height**2 / 4)
    assert not on.reactive_mass[:-1].any()
    assert not link_hydrodynamics(robot, Water(reactive=1.0, enabled=False)).reactive_mass.any()
    assert Water().with_options(reactive=1.0).reactive == 1.0


@pytest.mark.parametrize("value", [-0.1, 1.5, float("nan"), "lots"])
def test_reactive_share_out_of_range_is_refused(value):
    with pytest.raises(InputError, match="reactive"):
        Water(reactive=value)


def test_reactive_term_needs_a_tail_tip():
    robot = morphology.preset("salamander", tail=False)
    with pytest.raises(InputError, match="needs a tail tip"):
        link_hydrodynamics(robot, Water(reactive=1.0))
    link_hydrodynamics(robot, Water())  # without the term, a tail-less robot is fine


def test_reactive_thrust_speeds_up_a_wave_faster_than_the_body():
    """The tail-tip term's mean is Lighthill's thrust 1/2 m <w_t^2 - U^2 h_x^2>: positive
    when the body wave outruns the body, as the thesis' target wave does (U/V ~ 0.5)."""
    import numpy as np

    from salamuscle.model.target import thesis_target
    from salamuscle.simulate import simulate

    robot = morphology.preset("salamander")
    wave = thesis_target().joint_wave(1.0)
    speeds = []
    for share in (0.0, 1.0):
        traj = simulate(robot, mode="prescribed", wave=wave, water=Water(reactive=share))
        late = traj.time > 5.0
        speeds.append(np.polyfit(traj.time[late], traj.head_pose[0, late, 0], 1)[0])
    assert speeds[0] > 0.3
    assert speeds[1] > 1.1 * speeds[0]
