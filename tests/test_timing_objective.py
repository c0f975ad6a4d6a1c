"""The timing term of the fitness (salamuscle.fitting.timing_objective): its distance on
known cases, the front, the objective's onsets against the swim's, and a fit that keeps
the front."""

import json

import numpy as np
import pytest
from clirun import cli

from salamuscle.base.errors import InputError
from salamuscle.fitting.objective import Objective
from salamuscle.fitting.run import FitConfig, run_fit
from salamuscle.fitting.spaces import thesis_space
from salamuscle.fitting.store import RunStore
from salamuscle.fitting.timing_objective import (
    TimingReference,
    pareto_front,
    read_reference,
    timing_distance,
)
from salamuscle.io.parameter_file import load_parameters
from salamuscle.model.morphology import salamander
from salamuscle.model.target import thesis_target
from salamuscle.swim import prepare_swim, simulate_swim

POSITIONS = np.array([0.1, 0.3, 0.5, 0.7])


def test_the_distance_is_the_rms_circular_gap():
    reference = TimingReference(np.array([0.2, 0.6]), np.array([0.0, -0.45]), "test")
    same = -1.125 * (POSITIONS - 0.2)  # through both reference points
    assert timing_distance(same, POSITIONS, reference)[0] == pytest.approx(0.0, abs=1e-12)
    shifted = same + 0.1
    assert timing_distance(shifted, POSITIONS, reference)[0] == pytest.approx(0.1)
    # -0.45 and +0.45 are 0.1 cycle apart round the circle, not 0.9.
    wrapped = np.array([0.0, 0.0, 0.45, 0.45])
    one = timing_distance(wrapped, np.array([0.1, 0.2, 0.6, 0.7]), reference)[0]
    assert one == pytest.approx(np.sqrt(0.1**2 / 2))
    # No burst next to a reference position: the worst gap there.
    silent = np.array([np.nan, np.nan, 0.45, 0.45])
    two = timing_distance(silent, np.array([0.1, 0.2, 0.6, 0.7]), reference)[0]
    assert two == pytest.approx(np.sqrt((0.5**2 + 0.1**2) / 2))


def test_the_front_keeps_only_the_unbeaten():
    error = np.array([0.1, 0.2, 0.15, 0.3, np.inf, 0.12])
    timing = np.array([0.3, 0.1, 0.35, 0.05, 0.0, 0.2])
    assert pareto_front(error, timing).tolist() == [0, 5, 1, 3]


def test_a_reference_file_is_read_or_refused_in_one_sentence(tmp_path):
    good = tmp_path / "ref.csv"
    good.write_text("# source: a test\nposition_bl,onset_after_longest_cycles,other\n0.4,-0.1,x\n")
    ref = read_reference(good)
    assert ref.position_bl.tolist() == [0.4] and ref.onset_after_longest_cycles.tolist() == [-0.1]
    missing = tmp_path / "missing.csv"
    missing.write_text("position_bl,onset\n0.4,-0.1\n")
    with pytest.raises(InputError, match="no column 'onset_after_longest_cycles'"):
        read_reference(missing)
    bad = tmp_path / "bad.csv"
    bad.write_text("position_bl,onset_after_longest_cycles\n0.4,soon\n")
    with pytest.raises(InputError, match="row 2, column 'onset_after_longest_cycles'"):
        read_reference(bad)


def test_the_objective_measures_the_onsets_a_swim_reports():
    """One source of truth: the fit's onsets of the shipped set are the ones its swim's
    metrics hold (activation_timing on the recorded stimulation and unit lengths)."""
    robot = salamander()
    fitted, _ = load_parameters("fitted", robot)
    objective = Objective(robot, thesis_space("full", robot), thesis_target(), timing_weight=1.0)
    traj = objective.simulate(fitted)
    onsets = objective.onsets(traj)[0]
    setup = prepare_swim(robot, fitted, animation=False)
    _, swum, _ = simulate_swim(setup)
    assert onsets == pytest.approx(swum.timing.onset_phase, abs=1e-9)
    evaluation = objective.score(traj)
    distance = timing_distance(onsets, robot.joint_positions_bl, objective.timing_reference)
    assert evaluation.timing_distance[0] == pytest.approx(distance[0])
    assert evaluation.fitness[0] == pytest.approx(1 / (evaluation.error[0] + distance[0]))


def test_a_fit_with_a_timing_term_keeps_its_front(tmp_path):
    store_path = tmp_path / "runs.sqlite"
    config = FitConfig(population=16, iterations=2, duration=3.0, transient=1.0,
                       timing_weight=0.5)  # fmt: skip
    with RunStore(store_path) as store:
        run_fit(config, store, "t")
        record = store.run("t")
    front = record.best_evaluation["front"]
    assert front and all(len(p["unit"]) == 25 for p in front)
    errors = [p["error"] for p in front]
    timings = [p["timing_distance"] for p in front]
    assert errors == sorted(errors) and timings == sorted(timings, reverse=True)
    best = record.best_evaluation
    assert record.best_fitness == pytest.approx(1 / (best["error"] + 0.5 * best["timing_distance"]))
    shown = cli("runs", "show", "t", "--store", store_path)
    assert shown.returncode == 0 and "Front: error against timing distance" in shown.stdout
    refused = cli("fit", "--timing-reference", tmp_path / "none.csv", "--timing-weight", "1",
                  "--store", tmp_path / "other.sqlite")  # fmt: skip
    assert refused.returncode == 2 and "cannot read the timing reference" in refused.stderr
    assert not (tmp_path / "other.sqlite").exists()
    json.dumps(record.best_evaluation)  # the store's JSON holds it


def test_the_report_of_a_timing_run_draws_its_front(tmp_path):
    store_path = tmp_path / "runs.sqlite"
    fit = cli("fit", "--population", "16", "--iterations", "2", "--duration", "3",
              "--transient", "1", "--timing-weight", "0.5", "--store", store_path,
              "--name", "t")  # fmt: skip
    assert fit.returncode == 0, fit.stderr
    done = cli("report", "t", "--store", store_path, "--out", tmp_path / "r", "--no-animation")
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "r" / "t" / "figures" / "front.png").exists()
    page = (tmp_path / "r" / "t" / "report.html").read_text()
    with RunStore(store_path) as store:
        error = store.run("t").best_evaluation["error"]
    assert f"Error of the best set: {error:.4g} in the search" in page
