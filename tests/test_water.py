"""Hydrodynamic coefficients per link, from their definitions."""

import math

import pytest

from salamuscle import InputError, morphology
from salamuscle.water import VACUUM, Water, link_hydrodynamics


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
