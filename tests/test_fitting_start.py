"""Where a search starts: a set encoded into a space's unit box (the inverse of decoding),
a named set carried along the body to another robot, and a fit started there whose first
swarm, at a vanishing step size, swims that set's own error."""

import numpy as np
import pytest
from clirun import cli

from salamuscle.base.errors import InputError
from salamuscle.fitting.run import FitConfig
from salamuscle.fitting.spaces import carried_parameters, thesis_space
from salamuscle.model import morphology
from salamuscle.model.parameters import MuscleParameters

SALAMANDER = morphology.salamander()
R30 = morphology.preset("realistic-30")


@pytest.mark.parametrize("name", ["full", "full-restrain+tissue", "full+tendon+fibres"])
def test_encoding_a_decoded_point_gives_the_point_back(name):
    space = thesis_space(name, SALAMANDER)
    unit = np.random.default_rng(1).uniform(0.01, 0.99, size=(5, space.dimension))
    if "tendon" in name:  # the range's stiffest sliver decodes as the rigid tendon
        first = space.names.index("tendon_ratio[1]")
        unit[:, first : first + 8] = np.maximum(unit[:, first : first + 8], 0.01)
    np.testing.assert_allclose(space.encode(space.decode(unit)), unit, atol=1e-12)


def test_a_cpg_space_encodes_its_cpg_at_the_centre(tmp_path):
    space = thesis_space("full+cpg", SALAMANDER)
    unit = np.random.default_rng(2).uniform(size=(3, space.dimension))
    back = space.encode(space.decode(unit))
    cpg = [i for i, n in enumerate(space.names) if n.startswith("cpg_")]
    np.testing.assert_array_equal(back[:, cpg], 0.5)
    muscles = [i for i in range(space.dimension) if i not in cpg]
    np.testing.assert_allclose(back[:, muscles], unit[:, muscles], atol=1e-12)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"f_max": 250.0}, r"f_max\[1\] = 250 lies outside"),
        ({"l_opt": 0.01}, r"l_opt\[1\] = 0.01 lies outside"),
    ],
)
def test_a_set_outside_the_space_is_refused_naming_the_value(change, words):
    space = thesis_space("full", SALAMANDER)
    params = MuscleParameters.uniform(8)
    key, value = next(iter(change.items()))
    values = getattr(params, key).copy()
    values[0, 0] = value
    bad = MuscleParameters(
        **{k: getattr(params, k) for k in ("f_max", "l_opt", "r", "time_lag")} | {key: values}
    )
    with pytest.raises(InputError, match=words):
        space.encode(bad)


def test_a_profile_space_refuses_to_encode_a_set():
    with pytest.raises(InputError, match="profile space"):
        thesis_space("profile", SALAMANDER).encode(MuscleParameters.uniform(8))


def test_carrying_a_set_keeps_values_linear_along_the_body_and_scales_l_opt():
    """A set linear in the joint's position (BL) carries to the linear function at the new
    positions (np.interp is exact there); l_opt keeps its share of the segment; carried to
    its own robot a set is unchanged."""
    x = SALAMANDER.joint_positions_bl
    linear = MuscleParameters(
        (50 + 100 * x)[None], (0.1 + 0.02 * x)[None], (0.02 + 0.05 * x)[None], np.array([0.3])
    )
    same = carried_parameters(linear, SALAMANDER, SALAMANDER)
    np.testing.assert_allclose(same.f_max, linear.f_max, rtol=1e-15)
    np.testing.assert_allclose(same.l_opt, linear.l_opt, rtol=1e-15)
    carried = carried_parameters(linear, SALAMANDER, R30)
    x30 = np.clip(R30.joint_positions_bl, x[0], x[-1])  # held beyond the end joints
    np.testing.assert_allclose(carried.f_max[0], 50 + 100 * x30, rtol=1e-12)
    share = carried.l_opt[0] / R30.segment_lengths[:29]
    np.testing.assert_allclose(share, (0.1 + 0.02 * x30) / 0.095, rtol=1e-12)
    np.testing.assert_allclose(carried.r[0], 0.02 + 0.05 * x30, rtol=1e-12)  # same BL
    assert carried.time_lag[0] == 0.3


def test_a_fit_started_at_the_fitted_set_first_swims_its_error(tmp_path):
    """At a vanishing step size CMA-ES's first swarm is the start itself: the fit's first
    best error is the shipped set's own (the swim's, the same step), to 1e-6."""
    import json

    store = tmp_path / "runs.sqlite"
    done = cli(
        "fit", "--start", "fitted", "--sigma0", "1e-12", "--population", "4",
        "--iterations", "1", "--dt", "0.002", "--integrator", "bdf2",
        "--store", store, "--name", "warm",
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    swum = cli("swim", "--params", "fitted", "--no-animation", "--out", tmp_path / "swim")
    assert swum.returncode == 0, swum.stdout + swum.stderr
    expected = json.loads((tmp_path / "swim" / "metrics.json").read_text())["error"]
    from salamuscle.fitting.store import RunStore

    assert RunStore(store).run("warm").best_evaluation["error"] == pytest.approx(expected, rel=1e-6)


def test_a_named_set_of_another_robot_starts_a_search_carried(tmp_path):
    config = FitConfig(robot="realistic-30", start="fitted", dt=0.00025)
    space, objective = config.build()
    start = config.start_point(space, objective.robot)
    params = space.decode(start[None])
    source = morphology.salamander()
    from salamuscle.io.parameter_file import load_parameters

    expected = carried_parameters(load_parameters("fitted", source)[0], source, R30)
    np.testing.assert_allclose(params.f_max, expected.f_max, rtol=1e-12)
    np.testing.assert_allclose(params.l_opt, expected.l_opt, rtol=1e-12)


def test_a_start_fitted_with_another_emg_wave_is_named(tmp_path):
    """The start set's file says which EMG wave it was fitted with; a fit with another one
    says so, and one with the same says nothing."""
    from importlib import resources

    shipped = resources.files("salamuscle.reference") / "data" / "fitted_salamander_1hz.toml"
    text = shipped.read_text().replace("emg_wave_speed = 1 ", "emg_wave_speed = 0.8 ")
    assert "emg_wave_speed = 0.8 " in text
    start = tmp_path / "slow_wave.toml"
    start.write_text(text)
    runs = {}
    for speed in ("1", "0.8"):
        runs[speed] = cli(
            "fit", "--start", start, "--emg-wave-speed", speed, "--population", "4",
            "--iterations", "1", "--duration", "2", "--transient", "1",
            "--store", tmp_path / "r.sqlite", "--name", f"emg{speed}",
        )  # fmt: skip
        assert runs[speed].returncode == 0, runs[speed].stdout + runs[speed].stderr
    said = " ".join((runs["1"].stdout + runs["1"].stderr).split())
    assert "was fitted with the EMG wave at 0.8 BL per cycle" in said
    assert "--emg-wave-speed 0.8 keeps the set's" in said
    assert "fitted with the EMG wave" not in runs["0.8"].stdout + runs["0.8"].stderr


def test_bad_starts_are_refused_in_one_sentence(tmp_path):
    with pytest.raises(InputError, match="CMA-ES's initial mean"):
        FitConfig(optimizer="pso", start="fitted")
    config = FitConfig(space="profile", start="fitted")
    space, objective = config.build()
    with pytest.raises(InputError, match="profile space"):
        config.start_point(space, objective.robot)
    run = cli("fit", "--start", "nowhere.toml", "--store", tmp_path / "r.sqlite")
    assert run.returncode == 2 and "nowhere.toml" in run.stdout + run.stderr
    assert not (tmp_path / "r.sqlite").exists()  # refused before the store is touched
    pso = cli("fit", "--optimizer", "pso", "--sigma0", "0.1", "--store", tmp_path / "r.sqlite")
    assert pso.returncode == 2 and "--sigma0 is a CMA-ES setting" in pso.stdout + pso.stderr
