"""DeepLabCut's own files (issue 26): its default .h5 beside its .csv, and the likelihood
threshold on the command line. The .h5 files are written as DeepLabCut writes them, the
DataFrame of its CSV stored with ``to_hdf(key="df_with_missing", format="table")``
(deeplabcut's ``save_data``); the CSV is parsed by pandas, not by our reader."""

import csv
import shutil

import numpy as np
import pandas as pd
import pytest
from clirun import cli

from salamuscle.base.errors import InputError
from salamuscle.model.target import target_from_csv
from salamuscle.tracking import formats, synthetic

TRUTH = synthetic.SyntheticSwim()
SCORER = "DLC_resnet50_salamanderJan1shuffle1_100000"
DLC = f"""scorer,{SCORER},{SCORER},{SCORER},{SCORER},{SCORER},{SCORER}
bodyparts,snout,snout,snout,tail_base,tail_base,tail_base
coords,x,y,likelihood,x,y,likelihood
0,10.0,20.0,0.99,30.0,40.0,0.95
1,11.0,21.0,0.42,31.0,41.0,0.97
2,,,,32.0,42.0,0.91
"""


def _as_h5(csv_path, h5_path=None):
    """The .h5 DeepLabCut writes beside the CSV of the same analysis."""
    frame = pd.read_csv(csv_path, header=[0, 1, 2], index_col=0)
    h5_path = h5_path or csv_path.with_suffix(".h5")
    frame.to_hdf(h5_path, key="df_with_missing", format="table", mode="w")
    return h5_path


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_an_h5_reads_as_its_csv(tmp_path):
    path = _write(tmp_path, "top.csv", DLC)
    h5 = _as_h5(path)
    assert formats.detect_format(h5) == "deeplabcut"
    for threshold in (0.0, 0.6):
        a = formats.read_deeplabcut(path, image_height=600, likelihood_threshold=threshold)
        b = formats.read_tracks(h5, image_height=600, likelihood_threshold=threshold)
        assert a.labels == b.labels == ("snout", "tail_base")
        np.testing.assert_array_equal(a.frames, b.frames)
        np.testing.assert_array_equal(a.views["top"], b.views["top"])
    # 0.42 is below the default threshold: frame 2 (index 1) lacks the snout.
    assert np.isnan(b.views["top"][1, 0]).all() and b.views["top"][0, 0, 1] == 580.0


def _h5_from(tmp_path, frame, key="df_with_missing"):
    path = tmp_path / "bad.h5"
    frame.to_hdf(path, key=key, format="table", mode="w")
    return path


def _frame(levels, rows=2, index=None):
    columns = pd.MultiIndex.from_tuples(levels, names=None)
    return pd.DataFrame(np.full((rows, len(levels)), 0.5), columns=columns, index=index)


def test_h5_refusals(tmp_path):
    three = [("s", "snout", c) for c in ("x", "y", "likelihood")]
    multi = pd.DataFrame(
        np.full((2, 3), 0.5),
        columns=pd.MultiIndex.from_tuples(
            [("s", "ind1", "snout", c) for c in ("x", "y", "likelihood")],
            names=["scorer", "individuals", "bodyparts", "coords"],
        ),
    )
    with pytest.raises(InputError, match="multi-animal DeepLabCut file"):
        formats.read_deeplabcut(_h5_from(tmp_path, multi), image_height=600)
    named = _frame(three)
    named.columns.names = ["scorer", "bodyparts", "coords"]
    labelled = named.set_index(pd.Index(["labeled-data/v/img001.png", "img002.png"]))
    with pytest.raises(InputError, match=r"row 1 is labelled 'labeled-data/v/img001.png', not a"):
        formats.read_deeplabcut(_h5_from(tmp_path, labelled), image_height=600)
    named.iloc[1, 2] = 1.5
    with pytest.raises(InputError, match=r"row 2, column 4 \(snout likelihood\) holds 1.5"):
        formats.read_deeplabcut(_h5_from(tmp_path, named), image_height=600)
    with pytest.raises(InputError, match="column levels are None, None, None"):
        formats.read_deeplabcut(_h5_from(tmp_path, _frame(three)), image_height=600)
    path = tmp_path / "two.h5"
    named.to_hdf(path, key="a", format="table", mode="w")
    named.to_hdf(path, key="b", format="table", mode="a")
    with pytest.raises(InputError, match="holds the tables a, b, not the one table"):
        formats.read_deeplabcut(path, image_height=600)


def test_an_h5_that_pandas_cannot_read_is_one_sentence(tmp_path):
    import tables

    path = tmp_path / "raw.h5"
    with tables.open_file(path, "w") as f:
        f.create_array("/", "points", np.zeros((3, 2)))
    with pytest.raises(InputError, match=r"raw\.h5 holds no pandas table, not the one table"):
        formats.read_deeplabcut(path, image_height=600)


def test_without_pytables_an_h5_asks_for_it(tmp_path, monkeypatch):
    path = _as_h5(_write(tmp_path, "top.csv", DLC))
    monkeypatch.setitem(__import__("sys").modules, "tables", None)  # import fails
    with pytest.raises(InputError, match="needs PyTables: pip install tables"):
        formats.read_deeplabcut(path, image_height=600)


@pytest.fixture(scope="module")
def dlc(tmp_path_factory):
    """Two trials as DeepLabCut files (one per view), and beside each CSV its .h5."""
    folder = tmp_path_factory.mktemp("dlc")
    data = synthetic.write_trials(
        folder, frequencies=(3.0, 5.0), noise_px=0.05, missing=0.1, seed=8, format="deeplabcut"
    )
    for path in sorted(folder.glob("trial*_*.csv")):
        _as_h5(path)
    sheet = data["sheet"].read_text()
    (folder / "trials_h5.csv").write_text(
        sheet.replace("_top.csv", "_top.h5").replace("_side.csv", "_side.h5")
    )
    return data


def _kinematics(data, out, *extra, sheet=None):
    return cli(
        "kinematics",
        sheet or data["sheet"],
        "--calibration",
        data["calibration"],
        "--point-map",
        data["point_map"],
        "--out",
        out,
        "--image-height",
        "1024",
        *extra,
    )


def _table(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_the_h5_and_the_csv_of_the_same_tracks_give_the_same_target(dlc, tmp_path):
    from_csv = _kinematics(dlc, tmp_path / "csv", "--likelihood", "0.5")
    from_h5 = _kinematics(
        dlc, tmp_path / "h5", "--likelihood", "0.5", sheet=dlc["sheet"].parent / "trials_h5.csv"
    )
    assert from_csv.returncode == from_h5.returncode == 0, from_csv.stderr + from_h5.stderr
    a, b = (target_from_csv(tmp_path / d / "target.csv") for d in ("csv", "h5"))
    for field in ("amplitude_rad", "phase_lag_rad", "amplitude_sd_rad", "phase_lag_sd_rad"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=1e-12)
    assert _table(tmp_path / "csv" / "trials.csv") == _table(tmp_path / "h5" / "trials.csv")
    np.testing.assert_allclose(b.amplitude_rad, TRUTH.amplitude_rad, rtol=0.05)


def test_the_likelihood_threshold_from_the_command_line(dlc, tmp_path):
    # Real positions tracked with a likelihood of 0.55: kept at 0.5, lost at the default.
    folder = tmp_path / "d"
    shutil.copytree(dlc["sheet"].parent, folder)
    path = folder / "trial1_top.csv"
    lines = path.read_text().splitlines()
    for index in range(3, len(lines), 7):
        cells = lines[index].split(",")
        if cells[3 * 5 + 3] == "0.99":  # pt6 (spine_3)
            cells[3 * 5 + 3] = "0.55"
        lines[index] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    data = {k: folder / v.name for k, v in dlc.items()}
    counts = {}
    for threshold in ("0.5", None):
        extra = ("--likelihood", threshold) if threshold else ()
        result = _kinematics(data, tmp_path / f"k{threshold}", *extra)
        assert result.returncode == 0, result.stderr
        rows = _table(tmp_path / f"k{threshold}" / "trials.csv")
        header = rows[0]
        row = next(r for r in rows if r[0] == "27001")
        counts[threshold] = sum(
            int(row[header.index(c)])
            for c in ("interpolated", "depth_estimated", "spine_points_dropped")
        )
    assert counts["0.5"] < counts[None]
    bad = _kinematics(data, tmp_path / "bad", "--likelihood", "1.5")
    assert bad.returncode == 2 and "likelihood_threshold must lie in [0, 1], got 1.5" in bad.stderr
    assert not (tmp_path / "bad").exists()


def test_the_likelihood_applies_to_deeplabcut_files_in_a_mixed_sheet(dlc, tmp_path):
    # A DLTdv trial beside the DeepLabCut ones: before issue 26 the likelihood went to the
    # DLTdv reader too, which refused it.
    folder = tmp_path / "mixed"
    shutil.copytree(dlc["sheet"].parent, folder)
    synthetic.write_trials(
        tmp_path / "dltdv", frequencies=(4.0,), noise_px=0.05, missing=0.0, format="dltdv"
    )
    shutil.copy(tmp_path / "dltdv" / "trial1_xypts.csv", folder / "dltdv_xypts.csv")
    sheet = folder / "trials.csv"
    lines = sheet.read_text().splitlines()
    row = next(ln for ln in (tmp_path / "dltdv" / "trials.csv").read_text().splitlines()[1:2])
    cells = row.split(",")
    cells[0], cells[-2] = "27500", "dltdv_xypts.csv"
    lines.insert(1, ",".join([*cells[:-1], "", "", cells[-1]]))
    sheet.write_text("\n".join(lines) + "\n")
    data = {k: folder / v.name for k, v in dlc.items()}
    result = _kinematics(data, tmp_path / "k", "--likelihood", "0.5")
    assert result.returncode == 0, result.stderr
    assert "over 3 trials" in result.stdout
    # Given to a sheet without DeepLabCut files it changes nothing, and says so.
    alone = synthetic.write_trials(tmp_path / "long", frequencies=(4.0,), noise_px=0.05)
    run = cli(
        "kinematics",
        alone["sheet"],
        "--calibration",
        alone["calibration"],
        "--point-map",
        alone["point_map"],
        "--out",
        tmp_path / "k2",
        "--likelihood",
        "0.5",
    )
    assert run.returncode == 0, run.stderr
    assert "the reading option likelihood_threshold changed nothing" in " ".join(run.stderr.split())
