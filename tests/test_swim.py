"""The `swim` command end to end, its refusals, and its report in a real browser."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from clirun import cli as run

import salamuscle
from salamuscle.base.errors import InputError
from salamuscle.io.parameter_file import read_parameters
from salamuscle.model import morphology
from salamuscle.model.target import thesis_target
from salamuscle.swim import prepare_swim

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# CI installs Chromium and sets this, so that the browser test cannot silently skip there.
REQUIRE_BROWSER = os.environ.get("SALAMUSCLE_REQUIRE_BROWSER") == "1"
FIGURES = 7  # figs 4.14-4.18, 4.20, 4.21
METRIC_KEYS = (
    "amplitude_rad",
    "phase_lag_rad",
    "lateral_displacement_bl",
    "speed_bl_per_s",
    "wave_speed_bl_per_s",
    "efficiency",
    "froude_efficiency",
    "error",
)


@pytest.fixture(scope="module")
def swim_dir(tmp_path_factory):
    """The main job as a user runs it, in a real subprocess; the other commands below run
    in-process (tests/clirun.py)."""
    out = tmp_path_factory.mktemp("swim") / "result"
    result = subprocess.run(
        [sys.executable, "-m", "salamuscle", "swim", "--duration", "6", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "speed U BL/s" in result.stdout and "tail tip" in result.stdout
    return out


def test_swim_writes_every_output(swim_dir):
    for name in (
        "metrics.json",
        "parameters.toml",
        "timeseries.csv",
        "trajectory.npz",
        "report.html",
        "animation.gif",
        "figures/angles.png",
        "figures/amplitude.png",
        "figures/phase_lag.png",
        "figures/lateral_displacement.png",
        "figures/timing.png",
        "figures/working_zones.png",
        "figures/energy.png",
    ):
        assert (swim_dir / name).stat().st_size > 100, name
    # Nothing is left of the staging folder.
    assert [p.name for p in swim_dir.parent.iterdir()] == ["result"]


def test_metrics_json_holds_the_promised_keys_consistently(swim_dir):
    metrics = json.loads((swim_dir / "metrics.json").read_text())
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert len(metrics["amplitude_rad"]) == 8
    assert len(metrics["phase_lag_rad"]) == 7
    assert len(metrics["lateral_displacement_bl"]) == 10
    assert metrics["efficiency"] == pytest.approx(
        metrics["speed_bl_per_s"] / metrics["wave_speed_bl_per_s"]
    )
    assert 0 < metrics["froude_efficiency"] < 1
    # The main job swims the packaged fit, and says so.
    fitted = read_parameters(
        Path(salamuscle.__file__).parent / "reference/data/fitted_salamander_1hz.toml", 8
    )
    assert metrics["run"]["parameters"]["source"] == "fitted"
    assert metrics["run"]["parameters"]["f_max"] == fitted.f_max[0].tolist()
    # Off its stops and never slack; faster than v_max at a few joints (issue 24).
    [note] = metrics["limit_warnings"]
    assert "faster than their v_max" in note
    assert min(min(metrics["shortest_muscle_length_m"])) > 0
    # The amplitudes in the JSON are those of the angles in the time series.
    data = np.genfromtxt(swim_dir / "timeseries.csv", delimiter=",", names=True)
    window = data["time_s"] >= 5.0 - 1e-9
    theta = data["theta_3_rad"][window]
    assert metrics["amplitude_rad"][2] == pytest.approx((theta.max() - theta.min()) / 2)
    # And the error is the thesis' formula applied to the time series.
    amplitude = thesis_target().amplitude_rad
    error = np.mean(
        [
            np.mean(np.abs(data[f"theta_{j}_rad"] - data[f"desired_{j}_rad"])[window]) / a
            for j, a in zip(range(1, 9), amplitude, strict=True)
        ]
    )
    assert metrics["error"] == pytest.approx(error)


def test_parameters_written_read_back_by_swim(swim_dir, tmp_path):
    """The parameters.toml a swim writes is a valid --params file."""
    result = run(
        "swim",
        "--params",
        str(swim_dir / "parameters.toml"),
        "--duration",
        "1",
        "--transient",
        "0",
        "--no-animation",
        "--out",
        str(tmp_path / "again"),
    )
    assert result.returncode == 0, result.stderr
    assert json.loads((tmp_path / "again" / "metrics.json").read_text())["n_cycles"] == 1


def _params(n=8, extra="", drop=None):
    rows = {
        "f_max": "[" + ", ".join(["30.0"] * n) + "]",
        "l_opt": "[" + ", ".join(["0.09"] * n) + "]",
        "r": "[" + ", ".join(["0.095"] * n) + "]",
        "time_lag": "0.0",
    }
    return "".join(f"{k} = {v}\n" for k, v in rows.items() if k != drop) + extra


@pytest.mark.parametrize(
    ("args", "params", "message"),
    [
        (["--robot", "newt"], None, "unknown robot preset 'newt'"),
        (["--duration", "-1"], None, "duration must be > 0"),
        (["--duration", "5.5"], None, "at least one cycle"),
        (["--frequency", "0"], None, "frequency"),
        (["--water", "body_colour=3"], None, "unknown water option"),
        (["--water", "reactive=1.5"], None, "must lie in [0, 1]"),
        (["--no-tail", "--water", "reactive=1"], None, "needs a tail tip"),
        (["--moment-arm", "lever"], None, "moment arm must be one of"),
        ([], _params(extra="gain = 1\n"), "unknown key 'gain'"),
        ([], _params(drop="time_lag"), "missing key 'time_lag'"),
        ([], _params(n=7), "needs 8 values"),
        ([], _params(extra="[table\n"), "not valid TOML"),
        (["--params", "best"], None, "a parameter file (.toml) or a named set"),
        (["--robot", "lamprey", "--params", "fitted"], None, "was fitted for robot"),
        ([], _params().replace("time_lag = 0.0", "time_lag = 1.5"), "time_lag must lie in"),
        ([], _params(extra=f"tendon_ratio = [{'-0.1, ' * 7}0.1]\n"), "tendon_ratio must lie in"),
        ([], _params(extra=f"tendon_ratio = [{'0, ' * 7}1e-5]\n"), "or at least 0.001"),
        ([], _params(extra=f"tissue_stiffness = [{'500, ' * 7}1]\n"), "tissue_stiffness must"),
        ([], _params(extra=f"fast_fraction = [{'0.5, ' * 7}1.5]\n"), "fast_fraction must lie in"),
        # Stable at 2 ms, but amplitudes 21 % off those at 1 ms: the step's numbers.
        (
            ["--robot", "realistic-30", "--dt", "0.002", "--duration", "3", "--transient", "1"],
            None,
            "depends on",
        ),
    ],
)
def test_bad_input_exits_2_with_one_sentence_and_writes_nothing(tmp_path, args, params, message):
    if params is not None:
        (tmp_path / "p.toml").write_text(params)
        args = [*args, "--params", str(tmp_path / "p.toml")]
    out = tmp_path / "out"
    result = run("swim", *args, "--out", str(out))
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] in ([], ["p.toml"])


def test_an_earlier_result_is_kept_without_overwrite(swim_dir):
    before = (swim_dir / "metrics.json").read_bytes()
    result = run("swim", "--duration", "6", "--out", str(swim_dir))
    assert result.returncode == 2
    assert "already holds a swim result" in result.stderr
    assert (swim_dir / "metrics.json").read_bytes() == before


def test_prepare_swim_refuses_a_time_lag_beyond_one_period():
    from salamuscle.model.parameters import MuscleParameters

    robot = morphology.preset("salamander")
    params = MuscleParameters.uniform(8, time_lag=1.2)
    with pytest.raises(InputError, match="time_lag"):
        prepare_swim(robot, params)


@pytest.mark.skipif(
    CHROMIUM is None and not REQUIRE_BROWSER, reason="Debian's chromium is not installed"
)
def test_report_renders_in_chromium_without_console_errors(swim_dir):
    from playwright.sync_api import sync_playwright

    assert CHROMIUM is not None, "SALAMUSCLE_REQUIRE_BROWSER=1 but chromium is not installed"
    messages, page_errors = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM,
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
            ],
        )
        page = browser.new_page()
        page.on("console", lambda msg: messages.append((msg.type, msg.text)))
        page.on("pageerror", lambda exc: page_errors.append(str(exc)))
        page.goto(Path(swim_dir / "report.html").resolve().as_uri())
        page.wait_for_load_state("load")
        images = page.evaluate(
            "Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight,"
            " i.getBoundingClientRect().width])"
        )
        tables = page.evaluate("document.querySelectorAll('table').length")
        title = page.title()
        browser.close()
    assert len(images) == FIGURES + 1  # the figures and the animation
    for complete, width, height, shown in images:
        assert complete and width > 100 and height > 100 and shown > 100
    assert tables >= 4
    assert "salamander" in title
    assert not page_errors
    assert not [m for m in messages if m[0] == "error"]


def test_the_robot_test_muscles_are_one_option_away(tmp_path):
    out = tmp_path / "robot-test"
    result = run(
        "swim", "--params", "robot-test", "--duration", "2", "--transient", "1",
        "--no-animation", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "muscle parameters: robot-test" in result.stdout
    parameters = json.loads((out / "metrics.json").read_text())["run"]["parameters"]
    assert parameters["source"] == "robot-test" and parameters["f_max"] == [30.0] * 8


def test_the_default_muscles_depend_on_the_robot_and_frequency():
    salamander = morphology.preset("salamander")
    assert prepare_swim(salamander).params_source == "fitted"
    assert prepare_swim(salamander, frequency=0.5).params_source == "robot-test"
    assert prepare_swim(salamander.without_tail()).params_source == "robot-test"
    lamprey = prepare_swim(morphology.preset("lamprey"))
    assert lamprey.params_source == "robot-test" and lamprey.params.f_max[0, 0] == 30.0


def test_a_swim_that_meets_a_stop_says_so_everywhere(tmp_path):
    """Nearly no moment arm (r = 1 mm) and long, strong muscles: the front joints fold to
    their stops. The table, metrics.json and the report all say so."""
    params = tmp_path / "floppy.toml"
    params.write_text(
        _params().replace("0.095", "0.001").replace("30.0", "200.0").replace("0.09,", "0.15,")
        .replace("0.09]", "0.15]")
    )  # fmt: skip
    out = tmp_path / "floppy"
    result = run(
        "swim", "--params", str(params), "--duration", "6", "--transient", "2",
        "--no-animation", "--out", str(out),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "warning:" in result.stdout and "reached their mechanical stop" in result.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stop_time_s"][0] > 0.1
    assert any("mechanical stop" in note for note in metrics["limit_warnings"])
    assert "Warning: " in (out / "report.html").read_text()


def test_a_body_with_its_own_step_swims_at_it_unless_told():
    robot = morphology.preset("realistic-30")
    assert prepare_swim(robot, animation=False).dt == morphology.REALISTIC_30_STEP
    assert prepare_swim(robot, animation=False, dt=1e-3).dt == 1e-3
    assert prepare_swim(morphology.preset("salamander"), animation=False).dt == 2e-3
    traj = salamuscle.simulate(robot, duration=0.01, record_interval=0.005)
    assert traj.dt == morphology.REALISTIC_30_STEP


@pytest.mark.slow
@pytest.mark.parametrize("name", list(morphology.PRESETS))
def test_every_preset_passes_the_step_check_at_its_default_step(name, tmp_path):
    # The swim's own check (speed and amplitudes within 3 % at half the step), on the
    # muscles swim gives each preset: what "Steps per preset" in docs/engine.md promises.
    result = run("swim", "--robot", name, "--no-animation", "--out", str(tmp_path / name))
    assert result.returncode == 0, result.stderr
    if morphology.preset(name).step is not None:
        assert "swims at its own step" in result.stdout
