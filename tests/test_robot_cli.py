"""`salamuscle robot`: the emulated robot from the command line, Ctrl-C on a real
subprocess (zero torques to every module, checked on the bus), a run on a bus through
python-can, the cycle log's plots, and bad input refused before anything is sent."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
import uuid

import can
import pytest
from clirun import cli

from salamuscle.model import morphology
from salamuscle.robot import defaults
from salamuscle.robot.config import RobotConfig
from salamuscle.robot.drive import Drive
from salamuscle.robot.emulator import EmulatedRobot, Timing
from salamuscle.robot.firmware import module_firmware
from salamuscle.robot.session import robot_test_stimulation


@pytest.fixture(scope="module")
def emulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("robot") / "emulated"
    done = cli("robot", "emulate", "--duration", "5", "--out", out)
    assert done.returncode == 0, done.stdout + done.stderr
    return out, done.stdout


def test_a_newcomer_sees_the_emulated_robot_swim(emulated):
    out, printed = emulated
    for name in ("report.html", "animation.gif", "metrics.json", "cycles.parquet",
                 "figures/angles.png"):  # fmt: skip
        assert (out / name).stat().st_size > 100, name
    assert "Control loop: 625 cycles" in printed  # 5 s at the default 8 ms
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["speed_bl_per_s"] > 0.05
    # Off the stops and never slack (some muscles outrun v_max: a warning of its own).
    assert not [n for n in metrics["limit_warnings"] if "stop" in n or "slack" in n]
    assert "on the emulated robot" in metrics["run"]["parameters"]["source"]


def test_the_cycle_log_is_plotted(emulated, tmp_path):
    out, _ = emulated
    done = cli("robot", "log", out / "cycles.parquet", "--out", tmp_path / "plots")
    assert done.returncode == 0, done.stderr
    assert "625 cycles" in done.stdout and "overruns" in done.stdout
    assert (tmp_path / "plots" / "cycle_times.png").stat().st_size > 1000
    assert (tmp_path / "plots" / "joints.png").stat().st_size > 1000
    bad = tmp_path / "log.txt"
    bad.write_text("x")
    refused = cli("robot", "log", bad)
    assert refused.returncode == 2 and ".parquet or .csv" in refused.stderr


def _interrupted_emulation(folder, signum, inherited):
    """Start `robot emulate --clock real` with SIGINT's disposition ``inherited`` (what a
    parent may leave it: the default, or ignored), send ``signum`` once it swims, and return
    its exit status, stderr and each module's last torque command, from the modules' own
    record of the frames they received."""
    frames = folder / "frames.csv"
    process = subprocess.Popen(
        [sys.executable, "-m", "salamuscle", "robot", "emulate", "--clock", "real",
         "--duration", "120", "--record-frames", str(frames), "--no-animation",
         "--out", str(folder / "out")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ | {"PYTHONUNBUFFERED": "1"},
        preexec_fn=lambda: signal.signal(signal.SIGINT, inherited),
    )  # fmt: skip
    try:
        line = process.stdout.readline()
        while line and "running the emulated robot" not in line:
            line = process.stdout.readline()
        assert line, process.stderr.read()
        time.sleep(1.0)  # the loop is swimming: torques are being sent
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    with open(frames, newline="") as f:
        commands = [r for r in csv.DictReader(f) if r["kind"] == "torque_command"]
    assert len(commands) > 8 * 20  # it ran for a while before the signal
    assert any(float(r["value"]) != 0.0 for r in commands)  # not zeros all along
    last = {}
    for row in commands:
        last[row["module"]] = float(row["value"])
    return process.returncode, stderr, last


ZEROS = {str(m): 0.0 for m in range(1, 9)}


@pytest.mark.parametrize(
    ("signum", "inherited", "status"),
    [
        (signal.SIGINT, signal.SIG_DFL, 130),
        # A parent that ignores SIGINT (a test runner's, a nohup) does not make it lost.
        (signal.SIGINT, signal.SIG_IGN, 130),
        (signal.SIGTERM, signal.SIG_DFL, 143),
    ],
    ids=["ctrl-c", "ctrl-c-with-sigint-ignored-by-the-parent", "sigterm"],
)
def test_a_signal_sends_zero_torque_to_every_module(tmp_path, signum, inherited, status):
    returncode, stderr, last = _interrupted_emulation(tmp_path, signum, inherited)
    assert returncode == status, stderr
    assert "stopping: zero torque to every module" in stderr
    assert last == ZEROS


@pytest.mark.slow
def test_fifty_interrupts_fifty_times_zeros(tmp_path):
    for k in range(50):
        inherited = signal.SIG_IGN if k % 2 else signal.SIG_DFL
        folder = tmp_path / str(k)
        folder.mkdir()
        returncode, stderr, last = _interrupted_emulation(folder, signal.SIGINT, inherited)
        assert (returncode, last) == (130, ZEROS), (k, stderr)


@pytest.mark.parametrize("architecture", ["head", "modules"])
def test_a_run_on_a_bus_through_python_can(tmp_path, architecture):
    """`robot run` opens the configured interface with python-can; here the virtual one,
    with emulated modules listening on its channel in real time (in the modules
    architecture, each running its own muscles)."""
    channel = f"test-{uuid.uuid4()}"
    side = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
    body = morphology.preset("salamander")
    firmware = None
    if architecture == "modules":
        stimulation = robot_test_stimulation(body, defaults.FREQUENCY, defaults.LAG_PER_JOINT_DEG)
        # 250 Hz modules: at 1 kHz the emulator steps its plant every millisecond, at about
        # 0.6 of real time on this machine (docs/robot.md), too close to it beside other jobs.
        firmware = module_firmware(Drive(body, "muscle", None, stimulation), rate_hz=250.0)
    config = RobotConfig.default()
    robot = EmulatedRobot(body, config, side, Timing(), firmware=firmware)
    robot.start_realtime()
    try:
        done = cli(
            "robot", "run", "--interface", "virtual", "--channel", channel, "--duration",
            "0.5", "--period", "0.01", "--architecture", architecture, "--log",
            tmp_path / "run.csv",
        )  # fmt: skip
    finally:
        robot.finish()
        side.shutdown()
    # 3: the watchdog stopped the run. The emulated modules answer from a thread of this
    # process, which a loaded machine can starve for the watchdog's three periods (seen in a
    # fresh-clone run beside other jobs); what this test checks is the bus path itself.
    assert done.returncode in (0, 3), done.stdout + done.stderr
    assert "Control loop:" in done.stdout
    assert (tmp_path / "run.csv").read_text().startswith("cycle,t_start_s")
    kinds = {r.kind for r in robot.received}
    if architecture == "head":
        assert kinds == {"position_request", "torque_command"}
    else:  # the phase, then the exit zeros; the modules computed their own torques
        assert {"position_request", "stimulation_broadcast", "torque_command"} == kinds
        assert all(ticks for ticks in robot.module_log.values())


def _config_file(tmp_path, module_ids=(1, 2, 3, 3, 5, 6, 7, 8), torque_counts=1000.0):
    path = tmp_path / "robot.toml"
    path.write_text(
        '[bus]\ninterface = "virtual"\nchannel = "salamuscle"\nbitrate = 1000000\n'
        '[protocol]\ndbc = "builtin"\nbroadcast = 31\nangle_counts_per_rad = 10430.0\n'
        f"speed_counts_per_rad_s = 1000.0\ntorque_counts_per_nm = {torque_counts}\n"
        f"[robot]\nmodule_ids = {list(module_ids)}\n"
    )
    return path


def _dbc_without_replies(tmp_path):
    from importlib import resources

    text = resources.files("salamuscle.robot").joinpath("data/salamander_modules.dbc")
    kept, inside = [], False
    for line in text.read_text().splitlines():  # the message block: BO_ and its SG_ lines
        if line.startswith("BO_ "):
            inside = "PositionReply" in line
        elif not line.startswith(" SG_"):
            inside = False
        if not inside and "PositionReply" not in line:
            kept.append(line)
    path = tmp_path / "lab.dbc"
    path.write_text("\n".join(kept) + "\n")
    return path


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--interface", "bogus"], "interface"),
        (["--channel", ""], "channel"),
        (["--period", "0"], "period must be > 0"),
        ("dup", "twice"),
        ("dbc", "PositionReply"),
        ("seven", "the configuration names 7 modules, the robot has 8 actuated joints"),
        ("scale", "torque_counts_per_nm = 30000 lets a TorqueCommand carry at most 1.092 N*m"),
        (["--architecture", "modules", "--mode", "pd"], "reconstructed EMG"),
        (["--architecture", "everywhere"], "architecture must be 'head' or 'modules'"),
    ],
)
def test_bad_input_is_refused_before_anything_is_sent(tmp_path, args, message, monkeypatch):
    configs = {
        "dup": {},
        "seven": {"module_ids": range(1, 8)},
        "scale": {"module_ids": range(1, 9), "torque_counts": 30000.0},
    }
    if isinstance(args, str) and args in configs:
        args = ["--config", _config_file(tmp_path, **configs[args])]
    elif args == "dbc":
        args = ["--dbc", _dbc_without_replies(tmp_path)]

    def no_bus(config):
        raise AssertionError("the bus was opened before the input was checked")

    monkeypatch.setattr("salamuscle.robot.session.open_bus", no_bus)
    listener = can.Bus(interface="virtual", channel="salamuscle")  # the default channel
    try:
        done = cli("robot", "run", *args, "--log", tmp_path / "log.csv")
        heard = listener.recv(timeout=0.1)
    finally:
        listener.shutdown()
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert heard is None
    assert not (tmp_path / "log.csv").exists()


def test_a_watchdog_stop_and_unacknowledged_zeros_exit_with_their_own_status(tmp_path):
    """Three modules die at 1 s: the watchdog stops the run (3), and the dead modules
    acknowledge no zero (4, which wins: they may still hold a torque)."""
    from salamuscle.cli.robot import EXIT_UNCONFIRMED_ZERO, EXIT_WATCHDOG, _exit_status
    from salamuscle.robot.controller import RunSummary

    done = cli(
        "robot", "emulate", "--duration", "3", "--dead-module", "2@1", "--dead-module", "4@1",
        "--dead-module", "6@1", "--no-animation", "--out", tmp_path / "out",
    )  # fmt: skip
    assert done.returncode == EXIT_UNCONFIRMED_ZERO == 4, done.stdout + done.stderr
    assert "run stopped: 3 modules (joints 2, 4, 6) silent" in done.stdout
    assert "modules 2, 4, 6 did not acknowledge their zero torque" in done.stderr
    assert "module 2 (joint 2) silent at 1.0" in done.stdout
    watchdog = RunSummary(130, "3 modules (joints 2, 4, 6) silent ...", [], {}, None)
    assert _exit_status(watchdog) == EXIT_WATCHDOG == 3
    assert _exit_status(RunSummary(1250, None, [], {}, None)) == 0
    assert _exit_status(RunSummary(12, "stopped", [], {}, None)) == 0


def test_a_fitted_set_is_driven_on_the_robot_with_the_emg_it_was_fitted_with(tmp_path):
    """Issue 23: `robot emulate --params fitted` drove the fitted muscles with the robot
    test's 54 degrees per joint instead of the EMG they were fitted with. A fit at a
    non-default EMG wave speed, exported, is driven with that EMG, the one a swim of the set
    takes: the stimulation the head applies equals the engine's for the set."""
    import numpy as np
    import pandas as pd

    from salamuscle.cli.robot import _drive
    from salamuscle.io.parameter_file import fitted_emg_wave_speed, read_parameters
    from salamuscle.model.emg import ReconstructedEMG
    from salamuscle.robot.session import robot_test_stimulation

    store, exported = tmp_path / "runs.sqlite", tmp_path / "e.toml"
    fitted = cli(
        "fit", "--population", "4", "--iterations", "1", "--duration", "2", "--transient",
        "1", "--emg-wave-speed", "1.6", "--store", store, "--name", "e",
    )  # fmt: skip
    assert fitted.returncode == 0, fitted.stderr
    assert cli("runs", "export", "e", "--store", store, "--out", exported).returncode == 0
    assert fitted_emg_wave_speed(exported) == 1.6
    body = morphology.preset("salamander")
    engine_emg = ReconstructedEMG.for_robot(body, 1.6, frequency=1.0)
    grid = np.linspace(0.0, 2.0, 401)
    drive = _drive(body, "muscle", str(exported), 1.0, None, "exact")
    np.testing.assert_array_equal(drive.stimulation.at(grid), engine_emg.at(grid))
    # The robot test's EMG stays an option, and is what a set that says nothing gets.
    test_emg = robot_test_stimulation(body, 1.0, 54.0)
    for given in (_drive(body, "muscle", str(exported), 1.0, 54.0, "exact"),
                  _drive(body, "muscle", "robot-test", 1.0, None, "exact")):  # fmt: skip
        np.testing.assert_array_equal(given.stimulation.at(grid), test_emg.at(grid))
    # On the emulated robot, cycle by cycle, delayed by the set's time lag as the engine does.
    out = tmp_path / "emulated"
    done = cli(
        "robot", "emulate", "--params", exported, "--frequency", "1", "--duration", "2",
        "--no-animation", "--out", out,
    )  # fmt: skip
    assert done.returncode in (0, 1), done.stdout + done.stderr  # 1: too short for a report
    log = pd.read_parquet(out / "cycles.parquet")
    lag = read_parameters(exported, body.n_joints).time_lag[0]
    expected = engine_emg.at(log["t_start_s"].to_numpy() - lag)
    for j in range(body.n_joints):
        for s, side in enumerate(("left", "right")):
            np.testing.assert_allclose(log[f"stimulation_{side}_{j + 1}"], expected[:, j, s])
    # A swim of the exported set takes the same EMG, and says so in its parameters.toml.
    swum = cli(
        "swim", "--params", exported, "--duration", "3", "--transient", "1",
        "--no-animation", "--no-step-check", "--out", tmp_path / "swim",
    )  # fmt: skip
    assert swum.returncode == 0, swum.stderr
    assert fitted_emg_wave_speed(tmp_path / "swim" / "parameters.toml") == 1.6


def test_the_modules_compute_the_muscles_from_the_command_line(tmp_path):
    out = tmp_path / "modules"
    done = cli(
        "robot", "emulate", "--architecture", "modules", "--params", "fitted", "--frequency",
        "1", "--duration", "3", "--lost-broadcasts", "0.2", "--no-animation", "--out", out,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    report = (out / "report.html").read_text()
    assert "the muscles computed in the modules" in report
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["speed_bl_per_s"] > 0.2
