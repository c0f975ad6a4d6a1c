"""Muscle parameter files: round trip and every refusal the swim command relies on."""

import numpy as np
import pytest

from salamuscle.base.errors import InputError
from salamuscle.io.parameter_file import read_parameters, write_parameters
from salamuscle.model.parameters import MuscleParameters


def test_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(0)
    params = MuscleParameters(
        rng.uniform(0, 200, (2, 8)),
        rng.uniform(0.07, 0.15, (2, 8)),
        rng.uniform(0, 0.1, (2, 8)),
        rng.uniform(0, 1, 2),
    )
    path = write_parameters(params, tmp_path / "p.toml", set_index=1, comment="best of run x")
    back = read_parameters(path, 8)
    np.testing.assert_array_equal(back.f_max[0], params.f_max[1])
    np.testing.assert_array_equal(back.l_opt[0], params.l_opt[1])
    np.testing.assert_array_equal(back.r[0], params.r[1])
    assert back.time_lag[0] == params.time_lag[1]
    assert path.read_text().startswith("# best of run x")
    assert "tissue" not in path.read_text()  # files without tissue stay as they were
    assert not back.has_tissue


def test_tissue_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(1)
    params = MuscleParameters(
        *(np.full((1, 8), v) for v in (30.0, 0.09, 0.095)),
        np.zeros(1),
        rng.uniform(0, 5, (1, 8)),
        rng.uniform(0, 0.5, (1, 8)),
    )
    back = read_parameters(write_parameters(params, tmp_path / "p.toml"), 8)
    np.testing.assert_array_equal(back.tissue_stiffness, params.tissue_stiffness)
    np.testing.assert_array_equal(back.tissue_damping, params.tissue_damping)


def test_tendon_and_fibre_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(2)
    params = MuscleParameters(
        *(np.full((1, 8), v) for v in (30.0, 0.09, 0.095)),
        np.zeros(1),
        tendon_ratio=rng.uniform(0.001, 1, (1, 8)),
        fast_fraction=rng.uniform(0, 1, (1, 8)),
    )
    path = write_parameters(params, tmp_path / "p.toml")
    back = read_parameters(path, 8)
    np.testing.assert_array_equal(back.tendon_ratio, params.tendon_ratio)
    np.testing.assert_array_equal(back.fast_fraction, params.fast_fraction)
    plain = read_parameters(write_parameters(MuscleParameters.uniform(8), tmp_path / "q.toml"), 8)
    assert not plain.has_tendons and not plain.has_fibre_types
    assert "tendon" not in (tmp_path / "q.toml").read_text()


GOOD = "f_max = [30, 30]\nl_opt = [0.09, 0.09]\nr = [0.095, 0.095]\ntime_lag = 0.1\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (GOOD + "gain = 2\n", "unknown key 'gain'"),
        (GOOD.replace("time_lag = 0.1\n", ""), "missing key 'time_lag'"),
        (GOOD.replace("[30, 30]", "[30, 30, 30]"), "f_max needs 2 values"),
        (GOOD.replace("[30, 30]", "30"), "f_max must be a list"),
        (GOOD.replace("[30, 30]", '[30, "a"]'), "f_max must be a number"),
        (GOOD.replace("[0.09, 0.09]", "[0.09, -0.09]"), "l_opt"),
        (GOOD.replace("[30, 30]", "[30, nan]"), "f_max"),
        ("f_max = [", "not valid TOML"),
        (GOOD + "tissue_stiffness = [1, 2, 3]\n", "tissue_stiffness needs 2 values"),
        (GOOD + "tissue_stiffness = [1, 2000]\n", "p.toml: tissue_stiffness must lie in"),
        (GOOD + "tissue_damping = [-1, 0]\n", "p.toml: tissue_damping must lie in"),
        (GOOD + "tendon_ratio = [-1, 0]\n", "p.toml: tendon_ratio must lie in"),
        (GOOD + "tendon_ratio = [0.1, 0.0002]\n", "p.toml: tendon_ratio must be 0"),
        (GOOD + "fast_fraction = [0.5, 1.5]\n", "p.toml: fast_fraction must lie in"),
        (GOOD + "fast_fraction = [0.5]\n", "fast_fraction needs 2 values"),
    ],
)
def test_bad_files_are_refused_in_one_sentence(tmp_path, text, message):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        read_parameters(path, 2)


def test_a_missing_file(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        read_parameters(tmp_path / "none.toml", 2)
