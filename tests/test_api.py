"""The public API a notebook uses: the package's names, a trajectory that knows what made it,
batches analysed whole, one set selected and tabled, figures that leave pyplot alone."""

import subprocess
import sys

import numpy as np
import pytest

import salamuscle
from salamuscle import InputError
from salamuscle.simulate import DEFAULT_DT

ROBOT = salamuscle.preset("salamander")


@pytest.fixture(scope="module")
def batch():
    uniform = salamuscle.MuscleParameters.uniform(8, n_sets=3)
    params = salamuscle.MuscleParameters(
        uniform.f_max * np.array([[0.5], [1.0], [2.0]]),
        uniform.l_opt,
        uniform.r,
        np.array([0.0, 0.1, 0.2]),
    )
    return salamuscle.simulate(ROBOT, params, duration=3.0)


def test_every_exported_name_resolves():
    for name in salamuscle.__all__:
        assert getattr(salamuscle, name) is not None, name
    assert callable(salamuscle.simulate) and callable(salamuscle.analyse)
    assert set(salamuscle.__all__) <= set(dir(salamuscle))
    with pytest.raises(AttributeError, match="no attribute 'simulation'"):
        salamuscle.simulation  # noqa: B018


def test_a_trajectory_knows_what_made_it(batch):
    assert batch.robot == ROBOT and batch.n_sets == 3
    assert batch.frequency == 1.0 and batch.dt == DEFAULT_DT
    np.testing.assert_array_equal(batch.params.time_lag, [0.0, 0.1, 0.2])
    assert isinstance(batch.inputs.stimulation, salamuscle.ReconstructedEMG)
    # So its analysis needs nothing more: the EMG's frequency, the parameters' l_opt.
    first = salamuscle.analyse(batch, transient=1.0)[0]
    assert first.l_over_l_opt_min.shape == (8, 2)


def test_a_recorded_stimulation_has_no_frequency_to_give():
    time = np.arange(0, 2.001, 0.001)
    recorded = salamuscle.RecordedEMG(time, np.full((time.size, 8, 2), 0.2))
    traj = salamuscle.simulate(ROBOT, stimulation=recorded, duration=2.0)
    assert traj.frequency is None
    with pytest.raises(InputError, match="give frequency="):
        salamuscle.analyse(traj, transient=0.5)
    assert salamuscle.analyse(traj, transient=0.5, frequency=1.0)[0].n_cycles == 1


def test_a_batch_is_analysed_whole_and_one_set_is_the_same_alone(batch):
    target = salamuscle.thesis_target()
    whole = salamuscle.analyse(batch, target=target, transient=1.0)
    assert len(whole) == 3
    alone = salamuscle.analyse(batch.select(2), target=target, transient=1.0)
    assert len(alone) == 1
    assert alone[0].error == pytest.approx(whole[2].error, rel=1e-14)
    np.testing.assert_array_equal(alone[0].amplitude_rad, whole[2].amplitude_rad)
    table = whole.table()
    assert list(table.index) == [0, 1, 2] and table["ok"].all()
    np.testing.assert_allclose(table["error"], [whole[p].error for p in range(3)])
    amplitudes = [whole[p].amplitude_rad[7] for p in range(3)]
    np.testing.assert_allclose(table["amplitude_8_rad"], amplitudes)
    with pytest.raises(InputError, match="outside the 3 sets"):
        whole[3]


def test_one_set_selected_and_tabled(batch):
    one = batch.select(1)
    assert one.n_sets == 1 and one.params.f_max[0, 0] == batch.params.f_max[1, 0]
    for name in salamuscle.Trajectory.SET_ARRAYS:
        np.testing.assert_array_equal(getattr(one, name)[0], getattr(batch, name)[1], name)
    table = batch.table(1)
    assert len(table) == batch.time.size
    np.testing.assert_array_equal(table["theta_3_rad"], batch.joint_angles[1, :, 2])
    np.testing.assert_array_equal(table["stimulation_left_2"], batch.stimulation[1, :, 1, 0])
    np.testing.assert_array_equal(table["force_right_8_n"], batch.muscle_force[1, :, 7, 1])
    assert batch.select([0, 2]).n_sets == 2 and batch.select(slice(1, None)).n_sets == 2
    for bad in (3, -4, [0, 5]):
        with pytest.raises(InputError, match="outside the 3 sets"):
            batch.select(bad)
    with pytest.raises(InputError, match="select sets by"):
        batch.select(1.5)


def test_drawing_a_report_leaves_the_callers_backend_and_pyplot_alone(tmp_path):
    """A notebook's backend stays its own and no figure is left open in pyplot."""
    script = f"""
import matplotlib
matplotlib.use("pdf")
import matplotlib.pyplot as plt
import numpy as np
from salamuscle.report import (  # noqa: F401
    animation, curves, figures, fit_page, swim_page, tracking_figures, tracking_page
)
from salamuscle.model.emg import ReconstructedEMG
from salamuscle.model.morphology import preset
emg = ReconstructedEMG.for_robot(preset("salamander")).sample(1.0, 0.01)
curves.emg_figure(emg, __import__("pathlib").Path(r"{tmp_path}") / "emg.png")
assert matplotlib.get_backend() == "pdf", matplotlib.get_backend()
assert plt.get_fignums() == [], plt.get_fignums()
print("ok")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "emg.png").stat().st_size > 1000
