"""The studies' report: every study run, its numbers in study.json, its figures on the page."""

import json

import pytest

from salamuscle.base.errors import InputError
from salamuscle.studies.robot import Plan, write_studies


@pytest.mark.slow
def test_a_small_study_writes_its_report(tmp_path):
    out = tmp_path / "study"
    page = write_studies(out, Plan((0.01, 0.03), (0.5,), 3.0, 4.0, (0.008, 0.05), 4.0))
    data = json.loads((out / "study.json").read_text())
    assert [r["within_20_percent"] for r in data["ladder"]] == [True] * 4
    sweep = {(r["period_ms"], r["activation"], r["law"]): r for r in data["stability"]}
    assert len(sweep) == 6 and sweep[(10.0, "exact", "explicit")]["stable"]
    assert sweep[(30.0, "euler", "explicit")]["activation_outside_0_1"]  # above its 23.8 ms limit
    assert not sweep[(30.0, "exact", "explicit")]["activation_outside_0_1"]
    assert sweep[(30.0, "exact", "implicit")]["stable"]  # where the thesis' law is not
    faults = {r["fault"]: r for r in data["faults"]}
    assert faults["none"]["cycles_missing_answers"] == 0 and faults["none"]["stable"]
    assert 3.0 < faults["module 4 dies at 3 s"]["first_silent_s"] < 3.1
    assert faults["module 4 dies at 3 s"]["stop_reason"] is None
    assert "3 modules (joints 2, 4, 6)" in faults["modules 2, 4, 6 die at 3 s"]["stop_reason"]
    assert faults["no pause between torque frames, a fast head"]["dropped_frames"] > 0
    assert faults["20 % of replies lost"]["cycles_missing_answers"] > 0
    runs = {(r["architecture"], r["period_ms"]): r for r in data["architectures"]["runs"]}
    assert runs[("modules", 8.0)]["error_ratio"] < 1.25  # issue 23's goal, at the default
    assert runs[("modules", 50.0)]["error"] < runs[("head", 50.0)]["error"]
    sets = {r["set"]: r for r in data["architectures"]["sets"]}
    assert sets["fitted-robot"]["modules_ratio"] < 1.15
    assert sets["fitted-robot"]["error"] < sets["fitted"]["error"]
    module_faults = {r["fault"]: r for r in data["architectures"]["faults"]}
    assert module_faults["20 % of broadcasts lost"]["error_ratio"] < 1.25
    assert module_faults["90 % of broadcasts lost"]["silent_module_ticks"] > 0
    assert module_faults["module 4 dies at 3 s"]["stop_reason"] is None
    cpg = data["module_cpg"]
    assert all(r["error_ratio"] < 1.25 and r["stable"] for r in cpg["runs"])
    assert all(r["locking_error_cycles"] < 0.02 for r in cpg["runs"] + cpg["faults"])
    cpg_faults = {r["fault"]: r for r in cpg["faults"]}
    assert cpg_faults["90 % of oscillator frames lost"]["error_ratio"] < 1.25
    assert cpg_faults["module 4 dies at 3 s"]["stop_reason"] is None
    html = page.read_text()
    assert html.count("data:image/png") == 4
    with pytest.raises(InputError, match="already holds a robot study"):
        write_studies(out, Plan((0.01,), (0.5,), 3.0, 4.0))
