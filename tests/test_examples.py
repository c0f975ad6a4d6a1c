"""The scripts in examples/ run as a new user runs them, and write what they promise."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(name: str, out: Path) -> subprocess.CompletedProcess:
    return run_with(name, out)


def run_with(name: str, out: Path, *options: str) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), str(out), *options], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done


def test_simulate_batch(tmp_path):
    run("simulate_batch.py", tmp_path)
    assert (tmp_path / "batch.png").stat().st_size > 10_000
    rows = (tmp_path / "batch.csv").read_text().splitlines()
    assert len(rows) == 17 and rows[0].startswith("set,f_max_n,ok,error")


@pytest.mark.slow  # docs/api.md's fit-then-swim block, run by default, covers the same path
def test_fit_and_swim(tmp_path):
    done = run("fit_and_swim.py", tmp_path)
    assert "error in the fit" in done.stdout
    assert (tmp_path / "swim" / "report.html").exists()
    again = run("fit_and_swim.py", tmp_path)  # a second run reuses the finished fit
    assert "reusing it" in again.stdout


@pytest.mark.slow  # the tracking pipeline's own tests cover the same path
def test_tracked_points_to_target(tmp_path):
    run("tracked_points_to_target.py", tmp_path)
    assert (tmp_path / "kinematics" / "target.csv").exists()


def test_train_policy(tmp_path):
    done = run_with("train_policy.py", tmp_path, "--generations", "15")
    rows = (tmp_path / "returns.csv").read_text().splitlines()[1:]
    mean = [float(r.split(",")[1]) for r in rows]
    # the return rises: the last generations' mean well above the first ones'
    assert np.mean(mean[-3:]) > np.mean(mean[:3]) + 10.0
    assert "constant drive 3.5" in done.stdout
    assert (tmp_path / "returns.png").stat().st_size > 10_000
