"""DeepLabCut's HDF5 output (``.h5``, its default), read into the pieces its CSV holds.

DeepLabCut's video analysis keeps one pandas DataFrame per video and writes it twice:
``DataFrame.to_hdf(name, key="df_with_missing", format="table", mode="w")`` and, when
asked, ``DataFrame.to_csv`` (``deeplabcut/pose_estimation_*/predict_videos.py``,
``save_data``). Its columns are a MultiIndex with the levels ``scorer, bodyparts, coords``
(``scorer, individuals, bodyparts, coords`` for multi-animal projects), its index the frame
index from 0. The CSV's header rows are those levels, its first column the index, so one
validation (`formats.read_deeplabcut`) serves both files. pandas reads HDF5 through
PyTables (the ``tables`` package).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salamuscle.base.errors import InputError

SIGNATURE = b"\x89HDF\r\n\x1a\n"  # the first 8 bytes of every HDF5 file
KEY = "df_with_missing"  # the key DeepLabCut writes its table under


def is_hdf5(path: str | Path) -> bool:
    """Whether the file at ``path`` starts with the HDF5 signature (False if unreadable:
    the reader that follows says why)."""
    try:
        with open(path, "rb") as f:
            return f.read(len(SIGNATURE)) == SIGNATURE
    except OSError:
        return False


@dataclass(frozen=True)
class Table:
    """The pieces of a DeepLabCut table: ``levels`` the column levels' names; ``header``
    one list of cells per level (a cell per data column, as the CSV's header rows give
    them after their first cell); ``index`` (R,) the row labels; ``values`` (R, C) float."""

    levels: list[str]
    header: list[list[str]]
    index: list
    values: np.ndarray


def read_table(path: Path) -> Table:
    """The DataFrame DeepLabCut stored in the HDF5 file at ``path`` (key ``df_with_missing``,
    or the file's only key)."""
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - pandas is a dependency
        raise InputError(f"reading {path} (HDF5) needs pandas: pip install pandas.") from None
    try:
        with pd.HDFStore(path, mode="r") as store:
            keys = [key.lstrip("/") for key in store.keys()]
            key = KEY if KEY in keys else (keys[0] if len(keys) == 1 else None)
            frame = None if key is None else store.get(key)
    except ImportError:
        raise InputError(
            f"reading {path}, an HDF5 file, needs PyTables: pip install tables (or export "
            "DeepLabCut's CSV with save_as_csv=True)."
        ) from None
    except (OSError, ValueError, TypeError, KeyError, AttributeError) as exc:
        raise InputError(f"cannot read {path} as DeepLabCut's HDF5 output ({exc}).") from None
    if frame is None:
        held = f"the tables {', '.join(keys)}" if keys else "no pandas table"
        raise InputError(
            f"{path} holds {held}, not the one table {KEY!r} DeepLabCut writes per video; "
            "give the analysis file of one video."
        )
    if not isinstance(frame, pd.DataFrame):
        raise InputError(
            f"{path} holds a {type(frame).__name__}, not the DataFrame of DeepLabCut's "
            "video analysis."
        )
    columns = frame.columns
    levels = [str(name) for name in columns.names]
    header = [[str(cell) for cell in columns.get_level_values(k)] for k in range(columns.nlevels)]
    try:
        values = frame.to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"{path} holds cells that are not numbers; DeepLabCut's table holds x, y and "
            "likelihood values."
        ) from None
    return Table(levels, header, list(frame.index), values)
