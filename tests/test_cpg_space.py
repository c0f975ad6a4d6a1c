"""A parameter space file that opens the CPG beyond `+cpg`: per-joint feedback gains, the
chain's coupling weights, the drive and its burst law, their dimensions and tables, the CPGs
the fit swims, the fit's export swum at its own error, bad ranges refused in one sentence;
and sets scored at several frequencies, each swim the one swum alone."""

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
        ("drive = [0.5, 3.0]", "inside the drive mapping's"),
        ("drive = [-1.0, 3.0]", "inside the drive mapping's"),
        ("frequency_slope = [0.1, 0.3]", "frequency_slope"),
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


# The same muscles, the CPG's drive and burst law open instead.
DRIVE_SPACE = (
    SPACE.split("[cpg]")[0]
    + """[cpg]
drive = [2.0, 8.0]
amplitude_slope = [0.0, 0.1]
amplitude_offset = [0.3, 0.9]
"""
)


def test_a_space_opens_the_drive_and_its_burst_law(tmp_path):
    from salamuscle.model.cpg import DriveMapping

    space = load_space(str(write_space(tmp_path, DRIVE_SPACE)), ROBOT)
    names = ["cpg_drive", "cpg_amplitude_slope", "cpg_amplitude_offset", "time_lag"]
    assert space.names[-4:] == names
    assert space.beat_range == pytest.approx((0.7, 1.9))  # 0.2 d + 0.3 Hz at d = 2 and 8
    unit = np.full((3, space.dimension), 0.5)
    unit[:, -4:] = [[0.0, 0.0, 1.0, 0.25], [1.0, 1.0, 0.0, 0.25], [0.5, 0.5, 0.5, 0.9]]
    tables = space.cpg_tables(unit)
    assert [t["drive"] for t in tables] == pytest.approx([2.0, 8.0, 5.0])
    assert tables[0]["mapping"] == pytest.approx({"amplitude_slope": 0.0, "amplitude_offset": 0.9})
    assert tables[1]["mapping"] == pytest.approx({"amplitude_slope": 0.1, "amplitude_offset": 0.3})
    objective = Objective(ROBOT, space, thesis_target(), duration=4.0, transient=2.0)
    cpgs = objective.cpgs(tables)
    for cpg, table, f in zip(cpgs, tables, (0.7, 1.9, 1.3), strict=True):
        law = table["mapping"]
        assert cpg.frequency == pytest.approx(f)
        # the burst law's amplitude at the set's drive, on both sides
        expected = law["amplitude_slope"] * table["drive"] + law["amplitude_offset"]
        np.testing.assert_allclose(cpg.intrinsic_amplitude, expected)
        assert cpg.mapping.frequency_slope == DriveMapping().frequency_slope
    # the lag is a share of each set's own period: any phase at any drive
    lag = space.decode(unit).time_lag
    np.testing.assert_allclose(lag * np.array([0.7, 1.9, 1.3]), [0.25, 0.25, 0.9])


def _fixed_muscles_space(tmp_path, cpg_table: str):
    """The shipped `fitted` muscles held fixed (low = high), the CPG's ``cpg_table`` open."""
    from salamuscle.io.parameter_file import load_parameters

    fitted = load_parameters("fitted", ROBOT)[0]

    def pairs(values):
        return "[" + ", ".join(f"[{float(v)!r}, {float(v)!r}]" for v in values) + "]"

    text = (
        f'kind = "per-joint"\nf_max = {pairs(fitted.f_max[0])}\n'
        f"l_opt = {pairs(fitted.l_opt[0])}\nr = {pairs(fitted.r[0])}\n\n[cpg]\n{cpg_table}\n"
    )
    return load_space(str(write_space(tmp_path, text)), ROBOT)


def test_with_the_drive_open_the_drive_that_made_the_target_scores_best(tmp_path):
    """Known answer: the kinematics swum at drive 5 (1.3 Hz) as the target; among drives
    2-8 the objective, each set scored at the frequency it beats at, ranks drive 5 first,
    near error 0, and the error grows with the distance from it on both sides."""
    from salamuscle import analysis

    space = _fixed_muscles_space(tmp_path, "drive = [2.0, 8.0]")
    settings = {"duration": 8.0, "transient": 4.0, "dt": 0.002, "integrator": "bdf2"}
    drives = np.array([2.0, 3.5, 4.5, 5.0, 5.5, 6.5, 8.0])
    unit = np.full((drives.size, space.dimension), 0.5)
    unit[:, space.names.index("cpg_drive")] = (drives - 2.0) / 6.0
    probe = Objective(ROBOT, space, thesis_target(), **settings)
    traj = probe.simulate(space.decode(unit), space.cpg_tables(unit))
    np.testing.assert_allclose(traj.oscillator_frequency, 0.2 * drives + 0.3, atol=0.02)
    made = 3
    target = analysis.target_from_trajectory(
        traj.select(made), float(traj.oscillator_frequency[made]), transient=4.0
    )
    error = Objective(ROBOT, space, target, **settings).score(traj).error
    assert int(np.argmin(error)) == made
    assert error[made] < 0.02
    assert np.all(np.diff(error[: made + 1]) < 0) and np.all(np.diff(error[made:]) > 0)


def test_scored_at_several_frequencies_each_swim_is_the_one_swum_alone(tmp_path):
    """One engine call of K x P sets against K calls of P: the same bits; the error the mean
    over the frequencies, the lag the same share of each period."""
    from dataclasses import replace

    space = load_space(
        str(write_space(tmp_path, DRIVE_SPACE.replace("drive = [2.0, 8.0]\n", ""))), ROBOT
    )
    settings = {"duration": 8.0, "transient": 4.0, "dt": 0.002, "integrator": "bdf2"}
    freqs = (0.75, 1.0, 1.5)
    objective = Objective(ROBOT, space, thesis_target(), frequencies=freqs, **settings)
    unit = np.random.default_rng(0).uniform(size=(4, space.dimension))
    evaluation = objective.evaluate(unit)
    assert evaluation.error_at.shape == (4, 3)
    np.testing.assert_allclose(evaluation.error, evaluation.error_at.mean(axis=1), rtol=1e-15)
    params, tables = space.decode(unit), space.cpg_tables(unit)
    alone = Objective(ROBOT, space, thesis_target(), **settings)
    for k, f in enumerate(freqs):
        at_f = replace(params, time_lag=params.time_lag * 1.0 / f)  # the space is at 1 Hz
        traj = alone.simulate(at_f, tables, np.full(4, f))
        np.testing.assert_allclose(traj.oscillator_frequency, f, atol=0.02)
        np.testing.assert_array_equal(alone.score(traj).error, evaluation.error_at[:, k])
    summary = evaluation.summary(2, freqs)
    assert summary["error_at_hz"] == {
        "0.75": evaluation.error_at[2, 0],
        "1": evaluation.error_at[2, 1],
        "1.5": evaluation.error_at[2, 2],
    }


@pytest.mark.parametrize(
    ("space_text", "frequencies", "words"),
    [
        (None, (0.75, 1.0), "needs a CPG space"),
        (DRIVE_SPACE, (0.75, 1.0), "opens the CPG's drive"),
        (SPACE, (1.0, 1.0), "must differ"),
        (SPACE, (1.0, 3.0), "CPG's frequency must lie in"),
        (SPACE, (1.0, -1.0), "scored frequency"),
    ],
)
def test_bad_scored_frequencies_are_refused_in_one_sentence(
    tmp_path, space_text, frequencies, words
):
    space = load_space(
        "full" if space_text is None else str(write_space(tmp_path, space_text)), ROBOT
    )
    with pytest.raises(InputError, match=words):
        Objective(ROBOT, space, thesis_target(), frequencies=frequencies)


def test_a_fit_at_several_frequencies_exports_its_burst_law_and_swims_its_error(tmp_path):
    """fit --frequencies, export, swim at the report's frequency: the swim's error is the
    one the fit stored for that frequency (one source of truth), and the burst law travels
    in the export's [cpg.mapping]."""
    from clirun import cli

    from salamuscle.io.parameter_file import fitted_cpg

    space = write_space(tmp_path, DRIVE_SPACE.replace("drive = [2.0, 8.0]\n", ""))
    done = fit_export_swim(tmp_path, space, "multi", "--frequencies", "1,1.4")
    stored = done.best_evaluation["error_at_hz"]
    assert set(stored) == {"1", "1.4"}
    assert done.fitted_error == pytest.approx((stored["1"] + stored["1.4"]) / 2, rel=1e-12)
    assert done.metrics["error"] == pytest.approx(stored["1"], rel=1e-9)
    assert set(fitted_cpg(done.exported)["mapping"]) == {"amplitude_slope", "amplitude_offset"}
    # the report swims the run's frequency and sets it against that frequency's error
    store = tmp_path / "runs.sqlite"
    shown = cli("runs", "show", "multi", "--store", store)
    each = f"{stored['1']:.4g} at 1 Hz, {stored['1.4']:.4g} at 1.4 Hz"
    assert f"error of the best set at each scored frequency: {each}" in shown.stdout
    report = cli("report", "multi", "--store", store, "--out", tmp_path / "rep", "--no-animation")
    assert report.returncode == 0, report.stdout + report.stderr
    page = (tmp_path / "rep" / "multi" / "report.html").read_text()
    assert f"{stored['1.4']:.4g} at 1.4 Hz" in page
    assert f"{stored['1']:.4g} in the search" in page and "more than 20 %" not in page
    bad = cli("fit", "--space", space, "--frequencies", "1,fast", "--store", tmp_path / "r.sqlite")
    assert bad.returncode == 2 and "--frequencies must be numbers" in bad.stdout + bad.stderr
    off = cli("fit", "--space", space, "--frequencies", "0.8,1.4", "--store", tmp_path / "r.sqlite")
    assert (
        off.returncode == 2 and "must be one of the scored frequencies" in off.stdout + off.stderr
    )
