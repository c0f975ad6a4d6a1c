"""Robot presets against MODEL.md section 1."""

import pytest

from salamuscle import InputError
from salamuscle.model import morphology


def test_salamander_with_tail():
    robot = morphology.preset("salamander")
    assert robot.n_joints == 8
    assert robot.length == pytest.approx(1.105)
    assert robot.joint_positions_bl == pytest.approx([0.086 * i for i in range(1, 9)], abs=1e-3)
    assert [m.kind for m in robot.modules] == [
        "head",
        "limb",
        "body",
        "body",
        "body",
        "limb",
        "body",
        "body",
        "body",
    ]
    assert robot.tail.stiffness[0] == 22.50
    assert len(robot.tail.segments) == 10
    # Plate 0.25 x 0.059 x 0.001 m at 1200 kg/m^3.
    assert sum(s.mass for s in robot.tail.segments) == pytest.approx(0.0177)
    assert robot.mass == pytest.approx(7 * 0.18 + 2 * 0.28 + 0.0177)


def test_no_tail_keeps_bl_positions():
    with_tail = morphology.preset("salamander")
    without = morphology.preset("salamander", tail=False)
    assert without.tail is None
    assert without.joint_positions_bl == pytest.approx(with_tail.joint_positions_bl)


def test_shaped_mass_in_proportion_to_width():
    shaped = morphology.preset("salamander-shaped")
    head = shaped.modules[0]
    assert head.width == pytest.approx(0.079)
    assert head.mass == pytest.approx(0.18 * 7.9 / 4.5)
    assert shaped.modules[1].mass == pytest.approx(0.28 * 11.8 / 6.5)


def test_other_presets():
    assert morphology.preset("lamprey").n_joints == 8
    assert morphology.preset("fish").n_joints == 2
    r30 = morphology.preset("realistic-30")
    assert r30.n_joints == 29
    assert r30.length == pytest.approx(1.105)
    assert r30.mass == pytest.approx(morphology.preset("salamander").mass)


def test_inconsistent_robots_are_refused():
    with pytest.raises(InputError, match="length"):
        morphology.Module("body", 0.0, 0.045, 0.056, 0.18)
    with pytest.raises(InputError, match="mass"):
        morphology.Module("body", 0.095, 0.045, 0.056, -0.1)
    plate = morphology.Module("tail", 0.025, 0.001, 0.059, 0.002)
    with pytest.raises(InputError, match="one spring per sub-segment"):
        morphology.Tail((plate,) * 10, (1.0,) * 9)
    with pytest.raises(InputError, match="unknown robot preset"):
        morphology.preset("newt")


ROBOT_TOML = """
name = "eel"
[[modules]]
kind = "head"
length = 0.1
width = 0.04
height = 0.05
mass = 0.2
[[modules]]
kind = "body"
length = 0.1
width = 0.04
height = 0.05
mass = 0.2
[tail]
segments = 2
length = 0.1
height = 0.05
thickness = 0.002
density = 1000
stiffness = [3.0, 1.0]
"""


def test_robot_from_toml(tmp_path):
    path = tmp_path / "eel.toml"
    path.write_text(ROBOT_TOML)
    robot = morphology.robot_from_toml(path)
    assert robot.name == "eel" and robot.n_joints == 1
    assert robot.length == pytest.approx(0.3)
    assert robot.tail.stiffness == (3.0, 1.0)
    assert robot.tail.segments[0].mass == pytest.approx(0.05 * 0.05 * 0.002 * 1000)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("length = 0.1\nwidth = 0.04", "length = 0.0\nwidth = 0.04"), "length must be > 0"),
        (("mass = 0.2\n[[modules]]", "mass = -0.2\n[[modules]]"), "mass must be > 0"),
        (("[3.0, 1.0]", "[3.0]"), "one spring per sub-segment"),
        (('name = "eel"', 'name = "eel"\ncolour = "red"'), "unknown key 'colour'"),
        (('kind = "body"', 'kind = "body"\nlegs = 2'), "unknown key 'legs'"),
        (("density = 1000", ""), "missing key 'density'"),
        (("mass = 0.2\n[[modules]]", 'mass = "heavy"\n[[modules]]'), "mass must be a number"),
        (('name = "eel"', 'name = "eel"\nstep = 0.0'), "step must be > 0 s"),
    ],
)
def test_inconsistent_toml_robots_are_refused(tmp_path, edit, message):
    path = tmp_path / "bad.toml"
    path.write_text(ROBOT_TOML.replace(*edit, 1))
    with pytest.raises(InputError, match=message):
        morphology.robot_from_toml(path)


def test_a_body_carries_its_own_step(tmp_path):
    # Only the bodies the convergence study found too fine for 2 ms carry a step, and it
    # survives taking the tail off (docs/engine.md, "Steps per preset").
    assert morphology.preset("salamander").step is None
    assert morphology.preset("realistic-30").step == morphology.REALISTIC_30_STEP
    assert morphology.preset("realistic-30", tail=False).step == morphology.REALISTIC_30_STEP
    assert morphology.preset("fish").step == morphology.FISH_STEP
    path = tmp_path / "eel.toml"
    path.write_text(ROBOT_TOML.replace('name = "eel"', 'name = "eel"\nstep = 0.0005', 1))
    assert morphology.robot_from_toml(path).step == 0.0005


def test_unreadable_toml(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = ")
    with pytest.raises(InputError, match="not valid TOML"):
        morphology.robot_from_toml(path)
