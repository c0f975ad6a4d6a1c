"""`salamuscle study cpg`: its numbers against what each swim must give, and the report."""

import json

import numpy as np
import pytest
from clirun import cli

from salamuscle.studies.cpg import CPGPlan, run_cpg_study


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("cpg") / "study"
    return run_cpg_study(out, CPGPlan.quick()), out


def test_the_locked_cpg_swims_the_open_loop_gait(study):
    numbers, _ = study
    for row in numbers["frequency"]["rows"]:
        if row["open_loop"] is None:  # the set's lag exceeds the period: refused
            assert row["frequency_hz"] > 1.0
            continue
        assert row["cpg"]["speed_bl_per_s"] == pytest.approx(
            row["open_loop"]["speed_bl_per_s"], rel=0.02
        )
    assert numbers["frequency"]["rows"][1]["cpg"]["error"] == pytest.approx(0.12, abs=0.01)


def test_turning_and_drag_go_the_way_physics_says(study):
    numbers, _ = study
    rate = {r["turning"]: r["heading_rate_rad_s"] for r in numbers["turning"]}
    assert rate[4.0] > rate[0.0] > rate[-4.0]
    for row in numbers["feedback"]["drag"]:
        assert row["speed_change"] < 0.0  # twice the drag, slower


def test_the_push_departs_only_after_it(study):
    numbers, _ = study
    push = numbers["feedback"]["push"]
    time = np.array(push["time_s"])
    at = numbers["plan"]["push_at"]
    for departure in push["departure_rad"]:
        departure = np.array(departure)
        assert np.all(departure[time < at - 1e-9] == 0.0)  # the pair was the same swim
        assert departure[time > at].max() > 1e-3


def test_the_report_shows_the_studys_numbers(study):
    numbers, out = study
    page = (out / "report.html").read_text()
    saved = json.loads((out / "study.json").read_text())
    assert saved["feedback"]["steady"][0]["speed_bl_per_s"] == pytest.approx(
        numbers["feedback"]["steady"][0]["speed_bl_per_s"]
    )
    for heading in ("Frequency: the gait from 0.5 to 2 Hz", "Turning", "Feedback"):
        assert heading in page
    speed = numbers["feedback"]["steady"][0]["speed_bl_per_s"]
    assert f"{speed:.4g}" in page


def test_the_command_refuses_to_overwrite_a_study(study):
    _, out = study
    refused = cli("study", "cpg", "--quick", "--out", out)
    assert refused.returncode == 2 and "--overwrite" in refused.stderr
