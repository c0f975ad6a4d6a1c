"""The scripts in examples/ run as a new user runs them, and write what they promise."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(name: str, out: Path) -> subprocess.CompletedProcess:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), str(out)], capture_output=True, text=True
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
