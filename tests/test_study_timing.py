"""The timing study: the verdict rule on inputs with known answers, `salamuscle study timing`
end to end on a tiny campaign, its refusals, and the EMG wave speed reaching fit and swim
alike."""

import itertools
import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from clirun import cli as run

from salamuscle.base.errors import InputError
from salamuscle.fitting.run import FitConfig
from salamuscle.fitting.store import RunStore
from salamuscle.model import morphology
from salamuscle.model.emg import ReconstructedEMG, check_emg_wave_speed
from salamuscle.studies.timing import ModelTiming, check_pattern, timing_cost, verdict
from salamuscle.swim import simulate_swim

ROBOT = morphology.preset("salamander")
POSITIONS = ROBOT.joint_positions_bl  # 0.086 ... 0.688 BL, 8 joints
# docs/timing.md, "The shipped fit": every onset during shortening, the trend right.
SHIPPED_ONSETS = np.array([0.160, 0.197, 0.179, 0.157, 0.116, 0.112, 0.110, 0.045])
# The animal's pattern: near the longest length in front, into lengthening behind.
ANIMAL_ONSETS = np.linspace(0.05, -0.25, 8)
TINY = {"population": 4, "iterations": 1, "duration": 3.0, "transient": 1.0}


def _model(name, onsets, ratio, error, energy=10.0, space="full", speed=1.0) -> ModelTiming:
    lengthening = (onsets < 0).astype(float)
    return ModelTiming(
        run=name,
        robot="salamander",
        tail=True,
        frequency=1.0,
        space=space,
        emg_wave_speed=speed,
        status="done",
        iterations=2,
        iterations_planned=2,
        search_error=error,
        error=error,
        energy_per_cycle_j=energy,
        mean_power_w=energy,
        emg_wave_speed_measured=speed,
        curvature_wave_speed=speed / ratio,
        positions_bl=POSITIONS,
        onset_after_longest=onsets,
        offset_after_longest=onsets + 0.3,
        onset_lengthening_fraction=lengthening,
    )


def test_the_rule_passes_the_animals_pattern_and_fails_the_others():
    animal = _model("animal", ANIMAL_ONSETS, 1.4, 0.3).check
    assert animal.reproduces
    assert animal.rear_lengthening_share == 1.0 and animal.onset_slope_cycles_per_bl < 0
    shipped = _model("shipped", SHIPPED_ONSETS, 1.21, 0.12).check
    assert shipped.emg_faster and shipped.shifts_towards_tail and shipped.front_near_longest
    assert not shipped.rear_lengthening and not shipped.reproduces
    slow_emg = _model("slow", ANIMAL_ONSETS, 0.9, 0.3).check
    assert not slow_emg.emg_faster and not slow_emg.reproduces
    # Everything in lengthening, deepest in front: no shift towards the tail.
    reversed_ = _model("reversed", ANIMAL_ONSETS[::-1] - 0.1, 1.4, 0.3).check
    assert not reversed_.shifts_towards_tail and not reversed_.front_near_longest
    assert not reversed_.reproduces
    # A phase wrapping through +-0.5 along the body is unwrapped, not read as a jump back.
    wrapping = np.array([0.1, 0.0, -0.1, -0.2, -0.3, -0.4, -0.5, 0.4])
    assert check_pattern(POSITIONS, wrapping, wrapping < 0, 1.4).onset_slope_cycles_per_bl < 0


def test_the_verdict_says_plainly_which_model_reproduces_the_pattern_and_at_what_cost():
    shipped = _model("shipped", SHIPPED_ONSETS, 1.21, 0.12, energy=20.0)
    no = verdict([shipped])
    assert no.startswith("No model reproduces the animal's pattern: onsets fall during ")
    assert "shortening at every joint of the one model" in no
    assert "shipped (full, EMG wave 1 BL/cycle), at kinematic error 0.12 and 20 J" in no
    assert "+0.16 cycle after the longest length at joint 1 and +0.04 at joint 8" in no
    animal = _model("animal", ANIMAL_ONSETS, 1.4, 0.3, energy=30.0, speed=1.6)
    slow = _model("slow", ANIMAL_ONSETS, 0.9, 0.5)
    yes = verdict([shipped, animal, slow])
    assert yes.startswith("1 of 3 models reproduce the animal's pattern")
    assert "the best of them is animal (full, EMG wave 1.6 BL/cycle), at kinematic error 0.3" in yes
    assert "the best kinematic fit, shipped (full, EMG wave 1 BL/cycle)" in yes
    assert yes.endswith("does not reproduce it.")
    assert verdict([animal]).endswith("also the best kinematic fit of all.")
    mixed = verdict([shipped, slow])
    assert (
        "most rear-half onsets do not fall clearly during lengthening (more than 0.05 cycle "
        "before the longest length) in 1 of 2" in mixed
    )
    assert "the EMG wave is not faster than the bending wave in 1 of 2" in mixed


def _record(name, front, **settings):
    config = FitConfig(**{"timing_weight": 1.0, **settings}).to_dict()
    points = [{"error": e, "timing_distance": d, "unit": []} for e, d in front]
    return SimpleNamespace(
        name=name, config=config, best_unit=[-1.0], best_evaluation={"front": points}
    )


def test_the_timing_cost_is_the_front_of_the_swum_sets_and_the_searches_at_the_swims_step():
    swum = [
        replace(_model("a", SHIPPED_ONSETS, 1.2, 0.12), timing_distance=0.30),
        replace(_model("b", ANIMAL_ONSETS, 1.4, 0.40), timing_distance=0.02),
        replace(_model("c", SHIPPED_ONSETS, 1.2, 0.50), timing_distance=0.25),  # beaten by b
        replace(_model("d", SHIPPED_ONSETS, 1.2, 0.90), timing_distance=0.25),
        replace(_model("e", SHIPPED_ONSETS, 1.2, 0.95), timing_distance=0.25),
    ]
    records = [
        _record("a", [(0.13, 0.20), (0.2, 0.08), (0.3, 0.1)]),  # (0.3, 0.1) is beaten
        _record("b", []),
        # Searched at another step, and against another reference: their errors and
        # distances are not the swim's, so only their swum sets join.
        _record("c", [(0.01, 0.0)], dt=0.004, integrator="euler"),
        _record("d", [(0.01, 0.0)], timing_reference="needed_timing.csv"),
        _record("e", [(0.01, 0.0)], timing_weight=0.0, timing_reference=None),
    ]
    cost = timing_cost(swum, records)
    assert [(p.run, p.error, p.timing_distance, p.source) for p in cost.points] == [
        ("a", 0.12, 0.30, "swim"),
        ("a", 0.13, 0.20, "search"),
        ("a", 0.2, 0.08, "search"),
        ("b", 0.40, 0.02, "swim"),
    ]
    assert cost.least_error_within(0.25).error == 0.13
    assert cost.least_error_within(0.1).error == 0.2
    assert cost.least_error_within(0.05).run == "b"
    assert cost.least_error_within(0.01) is None
    words = cost.sentence()
    assert "within 0.05 cycle, error 0.4 (b)" in words
    assert "within 0.1 cycle, error 0.2 (a)" in words
    assert "closest set found lies 0.02 cycle from the published onsets, at error 0.4 (b)" in words
    within = cost.metrics()["least_error_within_cycles"]
    assert within["0.05"] == {"error": 0.4, "run": "b"} and within["0.2"]["error"] == 0.13
    # b's onsets are the animal's pattern: the least error that reproduces it.
    assert cost.least_error_reproducing().run == "b" and cost.points[-1].reproduces


def test_a_runs_best_set_joins_the_front_once_as_its_model():
    model = replace(_model("a", SHIPPED_ONSETS, 1.2, 0.12), timing_distance=0.30)
    # The search scored the best set a rounding below the swim: without the skip it would
    # be swum again.
    record = _record("a", [(0.12 - 1e-12, 0.30), (0.2, 0.08)])
    for k, p in enumerate(record.best_evaluation["front"]):
        p["unit"] = [float(k)]
    record.best_unit = [0.0]  # the best set, on the run's own front
    asked = []
    cost = timing_cost([model], [record], lambda r, unit: asked.append(unit) or (0.2, 0.08, False))
    assert asked == [[1.0]]
    assert [(p.error, p.source) for p in cost.points] == [(0.12, "swim"), (0.2, "search")]


def test_the_front_holds_only_swum_sets_and_takes_the_next_where_a_swim_is_refused():
    swum = [replace(_model("a", SHIPPED_ONSETS, 1.2, 0.12), timing_distance=0.30)]
    front = [(0.13, 0.20), (0.2, 0.08), (0.3, 0.07), (0.5, 0.01)]
    record = _record("a", front)
    for k, p in enumerate(record.best_evaluation["front"]):
        p["unit"] = [float(k)]
    asked = []

    def swim_set(record, unit):  # set 1 depends on its step; the others swim 0.01 worse
        asked.append(unit[0])
        error, distance = front[int(unit[0])]
        return None if unit[0] == 1.0 else (error + 0.01, distance, unit[0] == 2.0)

    cost = timing_cost(swum, [record], swim_set)
    assert [(p.error, p.timing_distance) for p in cost.points] == [
        (0.12, 0.30), (0.14, 0.20), (0.31, 0.07), (0.51, 0.01)
    ]  # fmt: skip
    assert sorted(asked) == [0.0, 1.0, 2.0, 3.0] and cost.refused == 1
    assert "1 of the searches' sets were left off the front" in cost.sentence()
    assert cost.least_error_reproducing().error == 0.31
    assert "reproduces the animal's pattern swims at error 0.31, 0.07 cycle" in cost.sentence()
    assert cost.metrics()["least_error_reproducing_pattern"]["timing_distance_cycles"] == 0.07


def _campaign(path, runs):
    text = "[defaults]\n" + "".join(f"{k} = {v}\n" for k, v in TINY.items())
    for name, settings in runs:
        text += f'[[runs]]\nname = "{name}"\n' + "".join(
            f"{k} = {json.dumps(v)}\n" for k, v in settings.items()
        )
    path.write_text(text)
    return path


def test_study_timing_runs_the_campaign_and_writes_one_report(tmp_path):
    campaign = _campaign(
        tmp_path / "timing.toml",
        [("plain", {"space": "full", "seed": 1, "timing_weight": 1.0}),
         ("tissue", {"space": "full+tissue", "emg_wave_speed": 1.6, "seed": 2})],
    )  # fmt: skip
    store, out = tmp_path / "runs.sqlite", tmp_path / "study"
    done = run("study", "timing", campaign, "--store", store, "--out", out)
    assert done.returncode == 0, done.stderr
    assert "start: plain" in done.stdout and "start: tissue" in done.stdout
    data = json.loads((out / "study.json").read_text())
    assert [m["run"] for m in data["models"]] == ["plain", "tissue"]
    plain, tissue = data["models"]
    assert tissue["space"] == "full+tissue" and tissue["emg_wave_speed_bl_per_cycle"] == 1.6
    # The EMG wave the swim measured is the one put in (onsets at 5 % of a burst).
    assert tissue["emg_wave_speed_measured_bl_per_cycle"] == pytest.approx(1.6, rel=0.03)
    assert plain["emg_wave_speed_measured_bl_per_cycle"] == pytest.approx(1.0, rel=0.03)
    for model in data["models"]:
        assert len(model["activation_onset_after_longest_cycles"]) == ROBOT.n_joints
        assert model["energy_per_cycle_j"] > 0 and model["error"] > 0
        assert set(model["pattern"]) >= {"emg_faster", "rear_lengthening", "reproduces"}
    assert data["verdict"][:40] in done.stdout
    page = (out / "report.html").read_text()
    assert data["verdict"].replace("'", "&#x27;") in page
    assert page.count("data:image/png;base64,") == 3
    assert {p.name for p in (out / "figures").iterdir()} == {
        "onset_along_body.png",
        "error_energy.png",
        "timing_cost.png",
    }
    # One distance: the study's, from the swim, is the one the fit's timing term stored for
    # the same set.
    with RunStore(store) as runs:
        searched = runs.run("plain").best_evaluation
    assert plain["timing_weight"] == 1.0 and tissue["timing_weight"] == 0.0
    assert plain["timing_distance_cycles"] == pytest.approx(searched["timing_distance"], abs=1e-9)
    assert plain["error"] == pytest.approx(searched["error"], abs=1e-9)
    cost = data["timing_cost"]
    assert cost["runs"] == ["plain", "tissue"]
    assert {p["source"] for p in cost["front"]} <= {"search", "swim"}
    front = [(p["error"], p["timing_distance_cycles"]) for p in cost["front"]]
    assert front == sorted(front) and all(b[1] < a[1] for a, b in itertools.pairwise(front))
    assert "What the published timing costs in kinematic error" in page
    again = run("study", "timing", campaign, "--store", store, "--out", out)
    assert again.returncode == 2 and "already holds a timing study" in again.stderr
    # The store alone, one run chosen: the fits are not repeated.
    alone = run("study", "timing", "--store", store, "--out", tmp_path / "one", "--run", "tissue")
    assert alone.returncode == 0, alone.stderr
    assert "start:" not in alone.stdout
    one = json.loads((tmp_path / "one" / "study.json").read_text())
    assert [m["run"] for m in one["models"]] == ["tissue"]
    assert one["models"][0]["error"] == pytest.approx(tissue["error"], rel=1e-12)


def test_a_run_whose_best_set_the_swim_refuses_is_left_out_of_the_verdict(tmp_path, monkeypatch):
    from salamuscle.fitting.campaign import load_campaign, run_campaign
    from salamuscle.studies import timing

    campaign = _campaign(
        tmp_path / "timing.toml",
        [("kept", {"space": "full", "seed": 1}),
         ("refused", {"space": "full", "seed": 2, "timing_weight": 1.0})],
    )  # fmt: skip
    swim = timing.simulate_swim

    def refusing(setup):  # the swim's step check, as it refuses a set depending on its step
        if setup.params_source.endswith("refused"):
            raise InputError("the swim depends on its step")
        return swim(setup)

    monkeypatch.setattr(timing, "simulate_swim", refusing)
    with RunStore(tmp_path / "runs.sqlite") as runs:
        run_campaign(load_campaign(campaign), runs)
        study = timing.study_runs(runs, ["kept", "refused"])
        assert [m.run for m in study.models] == ["kept"]
        assert study.refused == (("refused", "the swim depends on its step"),)
        assert study.metrics()["refused_runs"] == [
            {"run": "refused", "reason": "the swim depends on its step"}
        ]
        # The refused run's search front is swum set by set: the same refusal keeps its
        # best set off, its other sets join where they swim.
        assert all(p.run == "kept" or p.source == "search" for p in study.cost.points)
        with pytest.raises(InputError, match="no run's best set swims: run 'refused': the swim"):
            timing.study_runs(runs, ["refused"])
        # A configuration that cannot be set up is an error, not a refusal.
        monkeypatch.setattr(
            FitConfig, "swim_setup", lambda *a, **k: (_ for _ in ()).throw(InputError("no file"))
        )
        with pytest.raises(InputError, match="the best of kept: no file"):
            timing.study_runs(runs, ["kept"])
    timing.write_timing_study(study, tmp_path / "study")
    page = (tmp_path / "study" / "report.html").read_text()
    assert "Left out: run refused, whose best set the swim refused: the swim depends" in page


@pytest.mark.parametrize(
    ("settings", "args", "message"),
    [
        ({"emg_wave_speed": 0.0}, [], "emg_wave_speed must lie in [0.2, 20] BL per cycle"),
        ({"emg_wave_speed": 45}, [], "emg_wave_speed must lie in [0.2, 20] BL per cycle"),
        ({}, ["--run", "ghost"], "run 'ghost' is not in the campaign"),
        (None, [], "no run store at"),
    ],
)
def test_study_timing_refuses_bad_input_and_writes_nothing(tmp_path, settings, args, message):
    campaign = [] if settings is None else [_campaign(tmp_path / "c.toml", [("a", settings)])]
    store, out = tmp_path / "runs.sqlite", tmp_path / "study"
    refused = run("study", "timing", *campaign, "--store", store, "--out", out, *args)
    assert refused.returncode == 2
    assert message in refused.stderr and "Traceback" not in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    assert not store.exists() and not out.exists()


def test_an_output_that_is_a_file_is_refused_before_any_fit(tmp_path):
    campaign = _campaign(tmp_path / "c.toml", [("a", {})])
    (tmp_path / "taken").write_text("mine")
    refused = run("study", "timing", campaign, "--store", tmp_path / "s.sqlite", "--out",
                  tmp_path / "taken")  # fmt: skip
    assert refused.returncode == 2 and "is not a folder" in refused.stderr
    assert not (tmp_path / "s.sqlite").exists() and (tmp_path / "taken").read_text() == "mine"


def test_the_emg_wave_speed_is_checked_at_every_door(tmp_path):
    for value in (0.1, 21.0, float("nan"), True, [1.0, 2.0]):
        with pytest.raises(InputError, match="emg_wave_speed must"):
            check_emg_wave_speed(value)
    with pytest.raises(InputError, match="not both"):
        ReconstructedEMG.for_robot(ROBOT, 1.5, phase_lag=ReconstructedEMG(POSITIONS).phase_lag)
    for command in (["fit", "--store", tmp_path / "s.sqlite"], ["swim", "--out", tmp_path / "o"]):
        refused = run(*command, "--emg-wave-speed", "50")
        assert refused.returncode == 2 and "emg_wave_speed must lie in" in refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "s.sqlite").exists() and not (tmp_path / "o").exists()


def test_fit_and_swim_score_one_error_for_a_non_default_emg_wave_speed():
    """What is fitted is what is swum, with the EMG wave at 1.6 BL per cycle: the objective
    of a stored configuration and the swim built from it give one set the same error."""
    config = FitConfig(emg_wave_speed=1.6, dt=2e-3, integrator="bdf2", **TINY)
    assert FitConfig.from_dict(config.to_dict()) == config  # stored with the run
    old = {k: v for k, v in config.to_dict().items() if k != "emg_wave_speed"}
    assert FitConfig.from_dict(old).emg_wave_speed == 1.0  # a store from before it: the default
    space, objective = config.build()
    unit = np.full((1, space.dimension), 0.5)
    fitted = objective.evaluate(unit).error[0]
    setup = config.swim_setup(unit[0])
    lag = setup.stimulation.onset_cycles[:, 0]
    np.testing.assert_allclose(np.diff(lag), np.diff(POSITIONS) / 1.6)
    _, swum, _ = simulate_swim(setup)
    assert swum.error == pytest.approx(fitted, rel=1e-12)
    assert swum.timing.emg_wave_speed_bl_per_cycle == pytest.approx(1.6, rel=0.03)
    # The default EMG swims otherwise: the speed is not lost on either path.
    default = replace(config, emg_wave_speed=1.0)
    assert abs(default.build()[1].evaluate(unit).error[0] - fitted) > 1e-3


def test_the_timing_campaign_example_sweeps_spaces_and_emg_wave_speeds():
    from salamuscle.fitting.campaign import load_campaign

    runs = [config for _, config in load_campaign("examples/timing_campaign.toml").runs]
    models = {(c.space, c.emg_wave_speed) for c in runs}
    assert len(runs) == len(models) == 15
    assert {s for s, _ in models} == {"full", "full+tissue", "profile+tissue"}
    assert {v for _, v in models} == {0.7, 1.0, 1.3, 1.6, 2.0}
    assert all(c.tail and c.frequency == 1.0 and c.dt == 2e-3 for c in runs)


def test_the_pareto_campaign_fits_the_full_budgets_models_at_three_timing_weights():
    from salamuscle.fitting.campaign import load_campaign

    full = [c for _, c in load_campaign("examples/timing_campaign_full.toml").runs]
    pareto = [c for _, c in load_campaign("examples/timing_campaign_pareto.toml").runs]
    models = {(c.space, c.emg_wave_speed) for c in full}
    assert {(c.space, c.emg_wave_speed) for c in pareto} == models
    for space, speed in models:
        weights = {c.timing_weight for c in pareto if (c.space, c.emg_wave_speed) == (space, speed)}
        assert weights == {0.3, 1.0, 3.0}
    # At the swim's step and the thesis' budget, so that the study's front joins their sets.
    assert all(c.timing_reference is None and c.integrator == "bdf2" for c in pareto)
    assert all(c.dt == 2e-3 and c.population == c.iterations == 200 for c in pareto)


def test_the_small_timing_campaign_has_the_same_models_at_a_smaller_budget():
    from salamuscle.fitting.campaign import load_campaign

    runs = load_campaign("examples/timing_campaign.toml").runs
    full = {(c.space, c.emg_wave_speed) for _, c in runs}
    small = [c for _, c in load_campaign("examples/timing_campaign_small.toml").runs]
    assert len(small) == 15 and {(c.space, c.emg_wave_speed) for c in small} == full
    assert all(c.population * c.iterations < 200 * 200 and c.dt == 2e-3 for c in small)


def test_the_extensions_campaign_covers_tendons_fibres_and_tissue_and_builds():
    from salamuscle.fitting.campaign import load_campaign

    runs = [c for _, c in load_campaign("examples/timing_campaign_extensions.toml").runs]
    spaces = {c.space for c in runs}
    assert all("+tendon" in s or "+fibres" in s for s in spaces)
    assert {"full+tendon", "full+fibres", "profile+tissue+tendon+fibres"} <= spaces
    assert all(c.tail and c.frequency == 1.0 and c.dt == 2e-3 for c in runs)
    for config in runs:
        config.build()  # every space and setting is accepted before a run starts


def test_the_cpg_campaign_separates_the_feedback_from_the_wave_speed_and_builds():
    from salamuscle.fitting.campaign import load_campaign

    runs = [c for _, c in load_campaign("examples/timing_campaign_cpg.toml").runs]
    assert len(runs) == 12 and {c.seed for c in runs} == {1, 2, 3}
    assert all(c.timing_weight == 1.0 for c in runs)
    opened = {}
    for config in runs:
        space, _ = config.build()  # every space and setting is accepted
        opened[config.space] = set(space.cpg or {})
    assert opened["full"] == set()
    assert opened["examples/spaces/full_cpg_wave.toml"] == {"emg_wave_speed"}
    assert "emg_wave_speed" not in opened["examples/spaces/full_cpg_feedback.toml"]
    assert opened["examples/spaces/full_cpg_both.toml"] == (
        opened["examples/spaces/full_cpg_feedback.toml"] | {"emg_wave_speed"}
    )


def test_an_onset_at_the_longest_length_is_not_counted_as_lengthening():
    """Onsets a sample before the longest length (-0.01 cycle) are at it, within the
    timing's resolution: the rear half does not count as lengthening until the onsets lie
    more than 0.05 cycle before it."""
    at_peak = np.array([0.16, 0.19, 0.18, 0.14, 0.12, -0.01, -0.01, -0.01])
    check = check_pattern(POSITIONS, at_peak, (at_peak < 0).astype(float), 1.6)
    assert check.rear_lengthening_share == 0.0 and not check.reproduces
    before = at_peak - np.array([0, 0, 0, 0, 0, 0.1, 0.1, 0.1])
    assert check_pattern(POSITIONS, before, (before < 0).astype(float), 1.6).rear_lengthening
