"""Reading the small CSV tables users give (EMG profiles and recordings, timing references):
named numeric columns, '#' lines as comments, every cell a finite number, refused in one
sentence naming the file, row and column otherwise."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from salamuscle.base.errors import InputError


def csv_header(path: str | Path) -> list[str]:
    """The column names of a CSV's header row (its first line that is not a comment)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            row = next(csv.reader(_data_lines(f)), None)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}.") from None
    except UnicodeDecodeError:
        raise InputError(f"{path} is not a text file (UTF-8).") from None
    if row is None:
        raise InputError(f"{path} is empty.")
    return [c.strip() for c in row]


def _data_lines(f):
    return (line for line in f if not line.lstrip().startswith("#") and line.strip())


def read_numeric_csv(path: str | Path, required: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Columns ``required`` of a CSV as float arrays; '#' lines are comments."""
    header = csv_header(path)
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path} has no column {missing[0]!r} (found: {', '.join(header)}).")
    index = {name: header.index(name) for name in required}
    values: dict[str, list[float]] = {name: [] for name in required}
    with open(path, newline="", encoding="utf-8") as f:
        lines = _data_lines(f)
        next(lines)
        for row_number, row in enumerate(csv.reader(lines), start=2):
            for name, i in index.items():
                cell = row[i].strip() if i < len(row) else ""
                if not cell:
                    raise InputError(
                        f"{path}: row {row_number}, column {name!r} is empty; "
                        "every value must be a finite number."
                    )
                try:
                    value = float(cell)
                except ValueError:
                    raise InputError(
                        f"{path}: row {row_number}, column {name!r} holds {cell!r}, "
                        "which is not a number."
                    ) from None
                if not math.isfinite(value):
                    raise InputError(
                        f"{path}: row {row_number}, column {name!r} is {cell!r}; "
                        "every value must be a finite number."
                    )
                values[name].append(value)
    if not values[required[0]]:
        raise InputError(f"{path} has a header but no data rows.")
    return {name: np.array(v) for name, v in values.items()}
