"""Fitting: spaces, objective, parameter recovery, the run store, resume and Dask."""

import json
import multiprocessing
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from dataclasses import replace

import fake
import numpy as np
import pytest
from clirun import cli as run

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.fitting.campaign import load_campaign, run_campaign
from salamuscle.fitting.objective import Objective
from salamuscle.fitting.run import FitConfig, export_parameters, run_fit
from salamuscle.fitting.spaces import load_space, space_from_toml, thesis_space
from salamuscle.fitting.store import RunStore
from salamuscle.io.parameter_file import read_parameters
from salamuscle.model import morphology
from salamuscle.model.target import thesis_target
from salamuscle.simulate import DEFAULT_DT

ROBOT = morphology.preset("salamander")
# A small, quick run: enough to exercise every path.
SMALL = {"population": 16, "iterations": 4, "duration": 3.0, "transient": 1.0}


def test_full_space_has_the_thesis_ranges():
    space = thesis_space("Full", ROBOT)
    assert space.dimension == 3 * 8 + 1
    low, high = space.bounds
    np.testing.assert_allclose(low[:8], 0.0)
    np.testing.assert_allclose(high[:8], 200.0)
    np.testing.assert_allclose(low[8:16], 0.095 * 0.724)
    np.testing.assert_allclose(high[8:16], 0.095 * 1.615)
    np.testing.assert_allclose(low[16:24], 0.001)
    np.testing.assert_allclose(high[16:24], 0.0633 * 1.105 * 2)
    assert (low[-1], high[-1]) == (0.0, 1.0)
    restrain = thesis_space("full-restrain", ROBOT, frequency=0.5)
    np.testing.assert_allclose(restrain.bounds[0][8:16], 0.095 * 0.874)
    assert restrain.bounds[1][-1] == 2.0  # the time lag spans one period at 0.5 Hz


def test_decoding_maps_the_unit_box_corners_to_the_bounds():
    space = thesis_space("full", ROBOT)
    params = space.decode(np.vstack([np.zeros(25), np.full(25, 0.5)]))
    np.testing.assert_allclose(params.f_max, [[0.0] * 8, [100.0] * 8])
    np.testing.assert_allclose(params.l_opt[1], 0.095 * (0.724 + 1.615) / 2)
    assert params.time_lag[1] == 0.5
    # The upper face of the time lag is one period: the same as zero.
    assert space.decode(np.ones((1, 25))).time_lag[0] == 0.0
    with pytest.raises(InputError, match=r"\[0, 1\]"):
        space.decode(np.full((1, 25), 1.5))
    with pytest.raises(InputError, match="25 dimensions"):
        space.decode(np.zeros((1, 3)))


def test_profile_space_scales_by_the_weight_and_width_profiles():
    space = thesis_space("profile", ROBOT)
    assert space.names[-3:] == ["f_max_profile", "r_profile", "time_lag"]
    unit = np.full((1, space.dimension), 0.5)
    params = space.decode(unit)
    np.testing.assert_allclose(
        params.f_max[0], 100.0 * np.array([0.902, 0.997, 0.946, 0.708, 0.417, 0.245, 0.134, 0.066])
    )
    r_mid = (0.001 + 0.0633 * 1.105 * 2) / 2
    np.testing.assert_allclose(
        params.r[0], r_mid * np.array([0.800, 0.962, 0.995, 0.790, 0.487, 0.429, 0.384, 0.332])
    )


def test_a_space_for_another_robot_scales_with_its_segments():
    lamprey = morphology.preset("lamprey")
    space = thesis_space("full", lamprey)
    assert space.n_joints == lamprey.n_joints
    np.testing.assert_allclose(space.l_opt[0], 0.724 * lamprey.segment_lengths)
    profile = thesis_space("profile", lamprey)
    assert profile.f_max_profile.size == lamprey.n_joints


def test_user_space_from_toml(tmp_path):
    path = tmp_path / "space.toml"
    path.write_text(
        'name = "narrow"\nkind = "per-joint"\nf_max = [10.0, 50.0]\n'
        "l_opt = [0.08, 0.1]\nr = [[0.01, 0.02]" + ", [0.01, 0.02]" * 7 + "]\n"
    )
    space = load_space(str(path), ROBOT)
    assert space.name == "narrow" and space.dimension == 25
    assert space.bounds[1][0] == 50.0 and space.bounds[0][16] == 0.01
    path.write_text('kind = "per-joint"\nf_max = [10.0, 5.0]\nl_opt = [0.08, 0.1]\nr = [0, 1]\n')
    with pytest.raises(InputError, match="low <= high"):
        space_from_toml(path, ROBOT)
    path.write_text('kind = "per-joint"\nf_max = [10.0, 50.0]\nl_opt = [0.08, 0.1]\n')
    with pytest.raises(InputError, match="missing key 'r'"):
        space_from_toml(path, ROBOT)
    with pytest.raises(InputError, match="unknown parameter space"):
        load_space("huge", ROBOT)


def test_tissue_spaces_open_a_spring_and_a_damper_per_joint_or_per_profile():
    full = thesis_space("full+tissue", ROBOT)
    assert full.name == "Full+tissue" and full.dimension == 5 * 8 + 1
    assert full.names[24] == "tissue_stiffness[1]" and full.names[39] == "tissue_damping[8]"
    params = full.decode(np.ones((1, full.dimension)))
    np.testing.assert_allclose(params.tissue_stiffness, 2.0)
    np.testing.assert_allclose(params.tissue_damping, 0.2)
    # The first 24 dimensions decode as in the space without tissue.
    unit = np.random.default_rng(0).uniform(size=(3, full.dimension))
    plain = thesis_space("full", ROBOT).decode(np.hstack([unit[:, :24], unit[:, -1:]]))
    np.testing.assert_array_equal(full.decode(unit).f_max, plain.f_max)
    profile = thesis_space("profile+tissue", ROBOT)
    assert profile.names[-3:] == ["tissue_stiffness_profile", "tissue_damping_profile", "time_lag"]
    half = profile.decode(np.full((1, profile.dimension), 0.5))
    weight = np.array([0.902, 0.997, 0.946, 0.708, 0.417, 0.245, 0.134, 0.066])
    np.testing.assert_allclose(half.tissue_stiffness[0], 1.0 * weight)
    np.testing.assert_allclose(half.tissue_damping[0], 0.1 * weight)
    assert not thesis_space("full", ROBOT).decode(unit[:, :25]).has_tissue


def test_tissue_ranges_from_toml_are_checked(tmp_path):
    path = tmp_path / "space.toml"
    base = 'kind = "per-joint"\nf_max = [10.0, 50.0]\nl_opt = [0.08, 0.1]\nr = [0.01, 0.1]\n'
    path.write_text(base + "tissue_stiffness = [0, 1]\ntissue_damping = [0, 0.1]\n")
    assert space_from_toml(path, ROBOT).dimension == 41
    path.write_text(base + "tissue_stiffness = [0, 1]\n")
    with pytest.raises(InputError, match="both tissue ranges"):
        space_from_toml(path, ROBOT)
    path.write_text(base + "tissue_stiffness = [0, 900]\ntissue_damping = [0, 0.1]\n")
    with pytest.raises(InputError, match="at or below 100"):
        space_from_toml(path, ROBOT)


def _fake_trajectory(angles, ok):
    p, t_count, n = angles.shape
    time = np.linspace(0, 6, t_count)
    points = np.zeros((p, t_count, n + 2 + 10, 2))
    points[..., 0] = -np.arange(n + 12) * 0.1 + 0.1 * time[None, :, None]  # 0.1 m/s forward
    return fake.trajectory(ROBOT, time, angles, points, ok=ok)


def test_fitness_is_one_over_the_thesis_error():
    space = thesis_space("full", ROBOT)
    target = thesis_target()
    objective = Objective(ROBOT, space, target, duration=6.0, transient=1.0)
    time = np.linspace(0, 6, 601)
    on_target = target.desired_angles(time)
    angles = np.stack([on_target, np.zeros_like(on_target), on_target])
    evaluation = objective.score(_fake_trajectory(angles, np.array([True, True, False])))
    assert evaluation.fitness[0] >= 1e12  # a perfect match: capped, not infinite
    # Straight joints: |A sin| / A averages 2/pi over whole cycles.
    assert evaluation.fitness[1] == pytest.approx(np.pi / 2, rel=1e-2)
    assert evaluation.fitness[2] == 0.0 and evaluation.error[2] == np.inf
    assert evaluation.distance_bl[1] == pytest.approx(0.5 / ROBOT.reference_length, rel=1e-6)
    # distance / (error x energy): energy is 2 J per joint here, 16 J in all.
    other = Objective(ROBOT, space, target, 6.0, 1.0, fitness="distance-per-error-energy")
    e = other.score(_fake_trajectory(angles, np.array([True, True, False])))
    assert e.fitness[1] == pytest.approx(e.distance_bl[1] / (e.error[1] * 16.0))


def test_parameter_recovery(tmp_path):
    """Swim a known parameter set, take its kinematics as the target, and fit F_max, r and
    the time lag of the Profile space (l_opt held): PSO with 32 particles x 25 iterations
    brings the error within 0.02 (the known set itself scores 0.011: cycle-to-cycle
    variation) and recovers the parameters within 5 % (F_max), 2 % (r) and 0.01 s."""
    path = tmp_path / "space.toml"
    path.write_text(
        'kind = "profile"\nf_max = [0.0, 200.0]\nl_opt = [0.0905, 0.0905]\nr = [0.001, 0.1399]\n'
    )
    space = load_space(str(path), ROBOT)
    truth = np.array([0.5] * 8 + [0.17, 0.85, 0.3])
    known = Objective(ROBOT, space, thesis_target(), duration=6.0, transient=3.0)
    target = analysis.target_from_trajectory(
        known.simulate(space.decode(truth[None])), 1.0, transient=3.0
    )
    objective = Objective(ROBOT, space, target, duration=6.0, transient=3.0)
    assert objective.evaluate(truth[None]).error[0] < 0.015
    from salamuscle.fitting.optimizers import make_optimizer

    pso = make_optimizer("pso", space.dimension, 32, seed=0)
    for _ in range(25):
        x = pso.ask()
        pso.tell(x, -objective.evaluate(x).fitness)
    assert 1 / -pso.best_cost < 0.02
    found, true = space.decode(pso.best_x[None]), space.decode(truth[None])
    np.testing.assert_allclose(found.f_max, true.f_max, rtol=0.05)
    np.testing.assert_allclose(found.r, true.r, rtol=0.02)
    assert abs(found.time_lag[0] - true.time_lag[0]) < 0.01


def _history(store, name):
    h = store.history(name)
    return h.best_fitness, h.mean_fitness, h.best_unit


def test_same_seed_same_result_and_export(tmp_path):
    with RunStore(tmp_path / "runs.sqlite") as store:
        config = FitConfig(seed=5, **SMALL)
        a = run_fit(config, store, "a")
        b = run_fit(config, store, "b")
        c = run_fit(FitConfig(seed=6, **SMALL), store, "c")
        for x, y in zip(_history(store, "a"), _history(store, "b"), strict=True):
            assert np.array_equal(x, y)
        assert not np.array_equal(_history(store, "a")[2], _history(store, "c")[2])
        assert a.status == "done" and a.best_fitness == b.best_fitness != c.best_fitness
        record = store.run("a")
        assert record.seed == 5 and record.config["population"] == 16
        assert record.iterations == 4 and record.status == "done"
        # Best fitness never falls.
        assert np.all(np.diff(store.history("a").best_fitness) >= 0)
        path = export_parameters(store, "a", tmp_path / "best.toml")
        params = read_parameters(path, 8)
        np.testing.assert_array_equal(params.f_max[0], a.best_params.f_max[0])
        with pytest.raises(InputError, match="already has a run named 'a'"):
            run_fit(config, store, "a")
        with pytest.raises(InputError, match="no run named 'zz'"):
            store.run("zz")


def test_cmaes_runs_through_the_same_loop(tmp_path):
    with RunStore(tmp_path / "runs.sqlite") as store:
        result = run_fit(FitConfig(optimizer="cmaes", seed=1, **SMALL), store, "cma")
        assert result.status == "done" and result.best_fitness > 0


def _fit_cmd(store, *args):
    return [
        sys.executable,
        "-m",
        "salamuscle",
        "fit",
        "--store",
        str(store),
        "--population",
        "32",
        "--iterations",
        "12",
        "--duration",
        "4",
        "--transient",
        "1",
        "--seed",
        "3",
        *args,
    ]


def _wait_for_iterations(store_path, name, count, proc, timeout=300):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if proc.poll() is not None:
            return
        if store_path.exists():
            try:
                with sqlite3.connect(store_path, timeout=5) as db:
                    rows = db.execute(
                        "SELECT COUNT(*) FROM iterations WHERE run = ?", (name,)
                    ).fetchone()[0]
            except sqlite3.OperationalError:  # tables not created yet
                rows = 0
            if rows >= count:
                return
        time.sleep(0.02)
    raise AssertionError("the run did not reach the iterations in time")


@pytest.mark.parametrize("how", ["kill", pytest.param("ctrl-c", marks=pytest.mark.slow)])
def test_a_stopped_run_resumes_to_the_uninterrupted_result(tmp_path, how):
    store = tmp_path / "runs.sqlite"
    done = subprocess.run(_fit_cmd(store, "--name", "whole"), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    proc = subprocess.Popen(
        _fit_cmd(store, "--name", "cut"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_iterations(store, "cut", 3, proc)
    proc.send_signal(signal.SIGKILL if how == "kill" else signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    with RunStore(store) as runs:
        cut = runs.run("cut")
        assert 3 <= cut.iterations < 12, "the run finished before it could be stopped"
        if how == "ctrl-c":
            assert proc.returncode == 0, err
            assert cut.status == "stopped" and "--resume cut" in out
    resumed = subprocess.run(
        [sys.executable, "-m", "salamuscle", "fit", "--store", str(store), "--resume", "cut"],
        capture_output=True,
        text=True,
    )
    assert resumed.returncode == 0, resumed.stderr
    with RunStore(store) as runs:
        assert runs.run("cut").status == "done"
        for x, y in zip(_history(runs, "whole"), _history(runs, "cut"), strict=True):
            assert np.array_equal(x, y)


def _write_iterations(path, name, count):
    store = RunStore(path)
    store.create_run(name, {"k": 1}, "test", 0)
    for i in range(count):
        store.save_iteration(name, i, float(i), 0.5, np.zeros(3), {"i": i}, 0.0, os.urandom(4096))
    store.close()


def test_two_processes_writing_one_store_do_not_corrupt_it(tmp_path):
    path = tmp_path / "shared.sqlite"
    RunStore(path).close()
    ctx = multiprocessing.get_context("spawn")
    workers = [ctx.Process(target=_write_iterations, args=(path, n, 150)) for n in ("p", "q")]
    for w in workers:
        w.start()
    for w in workers:
        w.join(120)
        assert w.exitcode == 0
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    with RunStore(path) as store:
        for name in ("p", "q"):
            assert store.run(name).iterations == 150
            assert store.checkpoint(name)[0] == 149


def test_a_file_that_is_not_a_store_is_refused(tmp_path):
    bad = tmp_path / "bad.sqlite"
    bad.write_text("not a database at all, just words " * 100)
    with pytest.raises(InputError, match="not a salamuscle run store"):
        RunStore(bad)


@pytest.mark.slow
def test_dask_gives_the_local_result(tmp_path):
    from dask.distributed import Client, LocalCluster

    from salamuscle.fitting.executors import DaskExecutor

    config = FitConfig(seed=2, **(SMALL | {"population": 20}))
    with RunStore(tmp_path / "runs.sqlite") as store:
        local = run_fit(config, store, "local")
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
            with Client(cluster) as client:
                remote = run_fit(config, store, "dask", executor=DaskExecutor(client=client))
        for x, y in zip(_history(store, "local"), _history(store, "dask"), strict=True):
            assert np.array_equal(x, y)
        assert remote.best_fitness == local.best_fitness


def test_campaign_runs_skips_and_refuses(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text(
        "[defaults]\n"
        + "".join(f"{k} = {v}\n" for k, v in SMALL.items())
        + '[[runs]]\nname = "one"\nseed = 1\n'
        + '[[runs]]\nname = "two"\nspace = "profile"\ntail = false\nseed = 2\n'
    )
    campaign = load_campaign(path)
    actions = []
    with RunStore(tmp_path / "runs.sqlite") as store:
        results = run_campaign(campaign, store, on_run=lambda n, a: actions.append((n, a)))
        assert [r.status for r in results] == ["done", "done"]
        assert store.run("two").config["space"] == "profile"
        run_campaign(campaign, store, on_run=lambda n, a: actions.append((n, a)))
    assert actions == [("one", "start"), ("two", "start"), ("one", "skip"), ("two", "skip")]
    path.write_text('[[runs]]\nname = "x"\nspaces = "full"\n')
    with pytest.raises(InputError, match="unknown run setting 'spaces'"):
        load_campaign(path)
    path.write_text('[[runs]]\nname = "x"\nspace = "wide"\n')
    with pytest.raises(InputError, match="unknown parameter space"):
        load_campaign(path)


def test_the_thesis_campaign_example_is_valid():
    campaign = load_campaign("examples/thesis_campaign.toml")
    assert len(campaign.runs) == 28
    spaces = [c.space for _, c in campaign.runs]
    assert spaces.count("full") == 22 and spaces.count("profile") == 4
    assert all(c.population == 200 and c.iterations == 200 for _, c in campaign.runs)


def test_runs_commands_and_report(tmp_path):
    store = tmp_path / "runs.sqlite"
    fit = run(
        "fit", "--store", store, "--name", "r1", "--population", "8", "--iterations", "2",
        "--duration", "6",
    )  # fmt: skip
    assert fit.returncode == 0, fit.stderr
    # Piped output still shows progress: a line for the first and the last iteration.
    assert "r1: iteration 1/2, best fitness" in fit.stdout
    assert "r1: iteration 2/2, best fitness" in fit.stdout

    def cli(*args):
        return run(*args, "--store", store, cwd=tmp_path)

    listed = cli("runs", "list")
    assert listed.returncode == 0 and "r1" in listed.stdout and "2/2" in listed.stdout
    shown = cli("runs", "show", "r1")
    assert shown.returncode == 0 and "F_max" in shown.stdout
    assert "limits of the best set: " in shown.stdout
    exported = cli("runs", "export", "r1")
    assert exported.returncode == 0 and (tmp_path / "r1.toml").exists()
    again = cli("runs", "export", "r1")
    assert again.returncode == 2 and "exists" in again.stderr
    missing = cli("runs", "show", "nope")
    assert missing.returncode == 2 and "no run named 'nope'" in missing.stderr
    reported = cli("report", "r1", "--out", tmp_path / "reports", "--no-animation")
    assert reported.returncode == 0, reported.stderr
    index = (tmp_path / "reports" / "index.html").read_text()
    assert 'href="r1/report.html"' in index
    page = (tmp_path / "reports" / "r1" / "report.html").read_text()
    assert "Fitness history" in page or "fitness" in page.lower()
    assert (tmp_path / "reports" / "r1" / "figures" / "fitness_history.png").exists()
    assert "at the default step." in page  # the search's error beside the re-simulated one
    metrics = json.loads((tmp_path / "reports" / "r1" / "metrics.json").read_text())
    assert metrics["run"]["dt_s"] == DEFAULT_DT  # re-simulated at the default step
    # The page's error at the default step is the one metrics.json holds.
    found = re.search(r"in the search, ([0-9.e+-]+) at the default step", page)
    assert float(found.group(1)) == pytest.approx(metrics["error"], rel=1e-3)
    assert metrics["run"]["parameters"]["time_lag"] > 0  # the lag reached the swim
    # An earlier report stays unless --overwrite.
    again = cli("report", "r1", "--out", tmp_path / "reports", "--no-animation")
    assert again.returncode == 2 and "already holds a report" in again.stderr
    replaced = cli("report", "r1", "--out", tmp_path / "reports", "--overwrite")
    assert (tmp_path / "reports" / "r1" / "animation.gif").exists()
    assert replaced.returncode == 0, replaced.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--optimizer", "ga"], "optimizer must be one of"),
        (["--population", "1"], "population must be at least 2"),
        (["--space", "huge"], "unknown parameter space"),
        (["--resume", "ghost"], "no run store"),
        (["--topology", "star"], "topology"),
        (["--optimizer", "cmaes", "--topology", "ring"], "--topology is a PSO setting"),
        (["--limit-penalty", "-1"], "limit_penalty must be >= 0"),
    ],
)
def test_fit_refuses_bad_input(tmp_path, args, message):
    result = run("fit", "--store", tmp_path / "s.sqlite", *args)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    if (tmp_path / "s.sqlite").exists():
        with RunStore(tmp_path / "s.sqlite") as store:
            assert store.names() == []


def test_the_force_length_width_reaches_the_engine():
    space = thesis_space("full", ROBOT)
    unit = np.full((1, space.dimension), 0.4)
    scores = [
        Objective(ROBOT, space, thesis_target(), 3.0, 1.0, w=w).evaluate(unit).error[0]
        for w in (None, 0.630, 0.35)
    ]
    # None is the robot's rescaled w (0.630): the same; a narrower curve swims otherwise.
    assert scores[0] == pytest.approx(scores[1], rel=1e-3)
    assert abs(scores[2] - scores[0]) > 1e-3
    config = FitConfig(w=0.5, **SMALL)
    assert FitConfig.from_dict(config.to_dict()).build()[1].w == 0.5


def test_fit_takes_the_water_and_the_moment_arm_to_its_objective_and_store(tmp_path):
    store = tmp_path / "runs.sqlite"
    done = run(
        "fit", "--population", "4", "--iterations", "1", "--duration", "2", "--transient",
        "1", "--water", "reactive=1", "--water", "body_normal_drag=3", "--moment-arm",
        "consistent", "--space", "full+tissue", "--store", store, "--name", "w",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with RunStore(store) as runs:
        config = FitConfig.from_dict(runs.run("w").config)
    assert config.water == {"reactive": 1.0, "body_normal_drag": 3.0}
    _, objective = config.build()
    assert objective.water.reactive == 1.0 and objective.water.body.normal_drag == 3.0
    assert objective.moment_arm == "consistent" and objective.space.has_tissue
    for args, message in (
        (["--water", "reactive=7"], "must lie in [0, 1]"),
        (["--no-tail", "--water", "reactive=1"], "needs a tail tip"),
        (["--moment-arm", "lever"], "moment arm must be one of"),
    ):
        refused = run("fit", *args, "--store", tmp_path / "other.sqlite")
        assert refused.returncode == 2 and message in refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "other.sqlite").exists()


def test_a_fit_searches_at_the_step_and_integrator_its_swim_takes():
    """What a fit stores is what `swim` prints: unless told, the search takes the robot's
    own swim step (realistic-30's finer one included) and the swim's integrator, and the
    configuration keeps the step it resolved."""
    from salamuscle.simulate import DEFAULT_INTEGRATOR
    from salamuscle.swim import prepare_swim

    for robot in ("salamander", "realistic-30"):
        config = FitConfig(robot=robot)
        body = morphology.load_robot(robot)
        assert config.dt == prepare_swim(body, None, 1.0).dt
        assert config.integrator == DEFAULT_INTEGRATOR
        assert FitConfig.from_dict(config.to_dict()).dt == config.dt
        objective = Objective(body, thesis_space("full", body), thesis_target())
        assert (objective.dt, objective.integrator) == (config.dt, DEFAULT_INTEGRATOR)
    assert FitConfig(robot="realistic-30").dt < DEFAULT_DT  # its own, finer step


def test_a_fit_whose_every_set_blows_up_stops_with_one_sentence(tmp_path):
    """realistic-30's light links are not stable at Euler 50 ms (they stay finite up to
    20 ms since the step takes the force-velocity chord, docs/engine.md; before it, not at
    4 ms): the run is refused at its first iteration instead of ending 'done' with
    fitness 0."""
    store = tmp_path / "runs.sqlite"
    refused = run(
        "fit", "--robot", "realistic-30", "--population", "4", "--iterations", "2",
        "--duration", "3", "--transient", "1", "--dt", "0.05", "--integrator", "euler",
        "--store", store, "--name", "r30",
    )  # fmt: skip
    assert refused.returncode == 2, refused.stdout
    assert "all of the 4 sets of iteration 1 stopped being finite" in refused.stderr
    assert "50 ms with euler" in refused.stderr and "Traceback" not in refused.stderr
    with RunStore(store) as runs:
        record = runs.run("r30")
    assert record.status == "stopped" and record.iterations == 0


class _Blowing:
    """An executor whose swarms have the given share of non-finite sets: the loop's own
    reaction, whatever the engine does."""

    def __init__(self, blown_per_iteration):
        self.blown = list(blown_per_iteration)

    def evaluate(self, objective, unit):
        from salamuscle.fitting.objective import Evaluation

        n = unit.shape[0]
        error = np.linspace(0.2, 0.4, n)
        error[: self.blown.pop(0)] = np.inf
        fitness = np.where(np.isfinite(error), 1.0 / error, 0.0)
        nj = objective.robot.n_joints
        return Evaluation(
            fitness,
            error,
            np.ones(n),
            np.full(n, np.nan),
            np.zeros((n, nj)),
            np.ones((n, nj, 2)),
            np.full(n, np.nan),
        )


def test_the_first_iteration_mostly_blown_up_warns_once(tmp_path):
    from salamuscle.fitting.run import UnstableSwarmWarning

    config = FitConfig(population=4, iterations=4, duration=3.0, transient=1.0)
    with RunStore(tmp_path / "s.sqlite") as store, pytest.warns(UnstableSwarmWarning) as seen:
        result = run_fit(config, store, "r", executor=_Blowing([2, 3, 3, 1]))
    assert result.status == "done"
    assert len(seen) == 1  # half blown up (2 of 4) is not most; 3 of 4 is, and it warns once
    assert "3 of the 4 sets of iteration 2 stopped being finite" in str(seen[0].message)
    with RunStore(tmp_path / "t.sqlite") as store:
        with pytest.raises(InputError, match="all of the 4 sets of iteration 3"):
            run_fit(config, store, "r", executor=_Blowing([0, 1, 4]))
        record = store.run("r")
        assert record.status == "stopped" and record.iterations == 2


def test_the_command_line_prints_a_swarm_warning_as_one_line(capsys):
    import warnings

    from salamuscle.cli.fitting import _fit_progress
    from salamuscle.fitting.run import UnstableSwarmWarning

    with _fit_progress():
        message = "3 of the 4 sets of iteration 2 stopped being finite."
        warnings.warn(message, UnstableSwarmWarning, stacklevel=1)
    out = capsys.readouterr()
    lines = [line for line in (out.out + out.err).splitlines() if "stopped being finite" in line]
    assert lines == ["warning: 3 of the 4 sets of iteration 2 stopped being finite."]


def test_a_fit_with_the_robot_s_armature_is_swum_with_it(tmp_path):
    """fit --motor-armature: the objective simulates the robot's motors, the store keeps
    it, and the report swims the best set with it: one error on both paths."""
    store = tmp_path / "runs.sqlite"
    done = run(
        "fit", "--population", "8", "--iterations", "2", "--duration", "3", "--transient",
        "1", "--motor-armature", "0.005", "--store", store, "--name", "arm",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with RunStore(store) as runs:
        record = runs.run("arm")
    config = FitConfig.from_dict(record.config)
    assert config.motor_armature == 0.005
    _, objective = config.build()
    setup = config.swim_setup(record.best_unit, built=config.build())
    assert setup.motor_armature == 0.005
    from salamuscle.swim import simulate_swim

    _, swum, _ = simulate_swim(replace(setup, step_check=False))
    assert swum.error == pytest.approx(record.best_evaluation["error"], rel=1e-9)
    bare = objective.simulate(setup.params, motor_armature=0.0)
    assert analysis.trajectory_error(bare, objective.target, 1.0, 1.0)[0] != pytest.approx(
        swum.error, rel=1e-3
    )  # the armature changes the swim
