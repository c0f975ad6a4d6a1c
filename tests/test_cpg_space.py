"""A parameter space file that opens the CPG beyond `+cpg`: per-joint feedback gains and the
chain's coupling weights, their dimensions and tables, the CPGs the fit swims, the fit's
export swum at its own error, and bad ranges refused in one sentence."""

import numpy as np
import pytest
from clirun import fit_export_swim

from salamuscle.base.errors import InputError
from salamuscle.fitting.objective import Objective
from salamuscle.fitting.spaces import load_space
from salamuscle.model import morphology
from salamuscle.model.target import thesis_target

ROBOT = morphology.salamander()

SPACE = """
kind = "profile"
f_max = [10.0, 60.0]
l_opt = [0.08, 0.12]
r = [0.01, 0.05]

[cpg]
feedback_phase = [[-5.0, 5.0], [-5.0, 5.0], [-4.0, 4.0], [-4.0, 4.0],
                  [-3.0, 3.0], [-3.0, 3.0], [-2.0, 2.0], [-2.0, 2.0]]
body_coupling = [2.0, 30.0]
contralateral_coupling = [5.0, 20.0]
"""


def write_space(tmp_path, text: str = SPACE):
    path = tmp_path / "space.toml"
    path.write_text(text)
    return path


def test_a_space_file_opens_per_joint_gains_and_the_couplings(tmp_path):
    space = load_space(str(write_space(tmp_path)), ROBOT)
    cpg_names = [n for n in space.names if n.startswith("cpg_")]
    assert cpg_names == [
        *(f"cpg_feedback_phase[{j}]" for j in range(1, 9)),
        "cpg_body_coupling",
        "cpg_contralateral_coupling",
    ]
    assert space.dimension == 8 + 2 + 10 + 1  # l_opt, the profiles, the CPG, the lag
    unit = np.full((2, space.dimension), 0.5)
    unit[0, -11:-1] = 0.0  # the CPG's low corner
    unit[1, -11:-1] = 1.0  # and its high one
    low, high = space.cpg_tables(unit)
    assert low["feedback_phase"] == [-5.0, -5.0, -4.0, -4.0, -3.0, -3.0, -2.0, -2.0]
    assert high["feedback_phase"] == [5.0, 5.0, 4.0, 4.0, 3.0, 3.0, 2.0, 2.0]
    assert (low["body_coupling"], high["contralateral_coupling"]) == (2.0, 20.0)
    # the CPGs the fit swims carry them: joint by joint, and on the chain's edges
    objective = Objective(ROBOT, space, thesis_target(), duration=4.0, transient=2.0)
    cpg = objective.cpgs([high])[0]
    np.testing.assert_allclose(cpg.feedback_phase, high["feedback_phase"])
    body = cpg.weights[0, 2]  # joint 1's left pulled by joint 2's left
    across = cpg.weights[0, 1]  # by joint 1's right
    assert (body, across) == (30.0, 20.0)


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ("body_coupling = [[1, 2]] ", "body_coupling must be"),
        ("body_coupling = [-1.0, 3.0]", "at or above 0"),
        ("drive = [1.0, 3.0]", "drive"),
        ("feedback_lead = [0.3, 0.1]", "low <= high"),
    ],
)
def test_a_bad_cpg_range_is_refused_in_one_sentence(tmp_path, table, words):
    text = SPACE.split("[cpg]")[0] + "[cpg]\n" + table + "\n"
    with pytest.raises(InputError, match=words):
        load_space(str(write_space(tmp_path, text)), ROBOT)


def test_a_fit_on_the_open_cpg_exports_it_and_swims_its_own_error(tmp_path):
    from salamuscle.io.parameter_file import fitted_cpg

    done = fit_export_swim(tmp_path, write_space(tmp_path), "open")
    table = fitted_cpg(done.exported)
    assert set(table) == {"feedback_phase", "body_coupling", "contralateral_coupling"}
    assert len(table["feedback_phase"]) == 8
    cpg = done.metrics["run"]["cpg"]
    assert cpg["feedback_phase_rad_s"] == pytest.approx(table["feedback_phase"])
    assert done.metrics["error"] == pytest.approx(done.fitted_error, rel=1e-9)
