"""The command line: exit codes, messages, files written; `info` as a user runs it, in a
real subprocess, the rest in-process (tests/clirun.py)."""

import subprocess
import sys

import numpy as np
import pytest
from clirun import cli as run


def test_info_prints_presets_and_tables():
    result = subprocess.run(
        [sys.executable, "-m", "salamuscle", "info"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    for text in ("salamander-shaped", "realistic-30", "0.462", "22.50", "0.902", "robot w = 0.63"):
        assert text in result.stdout


def test_emg_and_muscle_curves_write_pngs(tmp_path):
    assert run("emg", "--out", str(tmp_path), "--frequency", "1.2").returncode == 0
    assert run("muscle-curves", "--out", str(tmp_path)).returncode == 0
    for name in ("emg.png", "emg.csv", "muscle_properties.png", "w_rescaling.png", "w_effect.png"):
        data = (tmp_path / name).read_bytes()
        assert len(data) > 1000
    assert (tmp_path / "emg.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = (tmp_path / "emg.csv").read_text().splitlines()[0]
    assert header.startswith("time,left_1,right_1")


def test_emg_csv_round_trips_as_recorded_emg(tmp_path):
    assert run("emg", "--out", str(tmp_path / "a"), "--duration", "1").returncode == 0
    result = run("emg", "--recorded", str(tmp_path / "a" / "emg.csv"), "--out", str(tmp_path / "b"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "b" / "emg.png").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["emg", "--frequency", "-1"], "frequency must be > 0"),
        (["emg", "--robot", "newt"], "unknown robot preset"),
        (["emg", "--time-lag", "2"], "time_lag"),
        (["emg", "--recorded", "missing.csv"], "cannot read"),
        (["muscle-curves", "--w", "-0.5"], "w must be > 0"),
        (["muscle-curves", "--f-max", "-3"], "f_max must be >= 0 N"),
        (["muscle-curves", "--l-opt", "0"], "l_opt must be > 0"),
    ],
)
def test_bad_input_exits_2_with_one_sentence_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "out"
    result = run(*args, "--out", str(out), cwd=tmp_path)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_bad_recorded_file_from_cli(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,left_1,right_1,left_2,right_2\n0,0.1,x,0,0\n")
    result = run("emg", "--robot", "fish", "--recorded", str(bad), "--out", str(tmp_path / "o"))
    assert result.returncode == 2
    assert "holds 'x', which is not a number" in result.stderr


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            "position_bl,duty_cycle\n0.1,0.3\n0.6,1.2\n",
            "duty cycle must lie strictly between 0 and 1",
        ),
        ("position_bl,duty\n0.1,0.3\n", "no column 'duty_cycle'"),
        ("position_bl,duty_cycle\n0.1,abc\n", "holds 'abc', which is not a number"),
        ("position_bl,duty_cycle\n0.1,nan\n", "is 'nan'"),
    ],
)
def test_bad_duty_cycle_table_from_cli(tmp_path, content, message):
    table = tmp_path / "duty.csv"
    table.write_text(content)
    out = tmp_path / "out"
    result = run("emg", "--duty-cycles", str(table), "--out", str(out))
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("time,left_1,right_1,left_2\n0,0,0,0\n0.1,0,0,0\n", "no column 'right_2'"),
        ("time,left_1,right_1,left_2,right_2\n0,0,0,0,0\n0.1,0,nan,0,0\n", "is 'nan'"),
    ],
)
def test_bad_recorded_emg_from_cli(tmp_path, content, message):
    table = tmp_path / "rec.csv"
    table.write_text(content)
    result = run("emg", "--robot", "fish", "--recorded", str(table), "--out", str(tmp_path / "o"))
    assert result.returncode == 2
    assert message in result.stderr
    assert not (tmp_path / "o").exists()


def test_user_duty_cycles_reach_the_plot(tmp_path):
    table = tmp_path / "duty.csv"
    table.write_text("position_bl,duty_cycle\n0.0,0.5\n1.0,0.5\n")
    assert run("emg", "--duty-cycles", str(table), "--out", str(tmp_path)).returncode == 0
    data = np.loadtxt(tmp_path / "emg.csv", delimiter=",", skiprows=1)
    on = (data[:, 2] > 0).mean()  # right_1 bursts half of the time
    assert on == pytest.approx(0.5, abs=0.01)
