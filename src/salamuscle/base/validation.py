"""Checks at the edge of the package: each raises `InputError` with one sentence."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from salamuscle.base.errors import InputError


def _first_offender(values: np.ndarray, bad: np.ndarray) -> float:
    return float(values[bad].flat[0])


def finite(name: str, value: ArrayLike, unit: str = "") -> np.ndarray:
    """Return `value` as a float array, or raise if it holds NaN or infinity."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}.") from None
    bad = ~np.isfinite(arr)
    if bad.any():
        raise InputError(f"{name} must be finite, got {_first_offender(arr, bad)}{unit}.")
    return arr


def at_least(name: str, value: ArrayLike, low: float, unit: str = "") -> np.ndarray:
    """Return `value` as a finite float array with every entry >= `low`."""
    arr = finite(name, value, unit)
    bad = arr < low
    if bad.any():
        raise InputError(
            f"{name} must be >= {low:g}{unit}, got {_first_offender(arr, bad):g}{unit}."
        )
    return arr


def positive(name: str, value: ArrayLike, unit: str = "") -> np.ndarray:
    """Return `value` as a finite float array with every entry > 0."""
    arr = finite(name, value, unit)
    bad = arr <= 0
    if bad.any():
        raise InputError(f"{name} must be > 0{unit}, got {_first_offender(arr, bad):g}{unit}.")
    return arr


def in_closed(name: str, value: ArrayLike, low: float, high: float, unit: str = "") -> np.ndarray:
    """Return `value` as a finite float array with every entry in [low, high]."""
    arr = finite(name, value, unit)
    bad = (arr < low) | (arr > high)
    if bad.any():
        raise InputError(
            f"{name} must lie in [{low:g}, {high:g}]{unit}, "
            f"got {_first_offender(arr, bad):g}{unit}."
        )
    return arr


def in_open(name: str, value: ArrayLike, low: float, high: float, unit: str = "") -> np.ndarray:
    """Return `value` as a finite float array with every entry in (low, high)."""
    arr = finite(name, value, unit)
    bad = (arr <= low) | (arr >= high)
    if bad.any():
        raise InputError(
            f"{name} must lie strictly between {low:g} and {high:g}{unit}, "
            f"got {_first_offender(arr, bad):g}{unit}."
        )
    return arr


def header_columns(
    what: str, header: list[str], required: tuple[str, ...], optional: tuple[str, ...] = ()
) -> None:
    """Refuse a CSV header (``what`` names the file, e.g. "the trial sheet x.csv") that
    lacks a ``required`` column or has one outside ``required`` and ``optional``."""
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{what} lacks the column(s) {', '.join(missing)}.")
    unknown = [c for c in header if c not in required + optional]
    if unknown:
        raise InputError(f"{what} has unknown column(s) {', '.join(unknown)}.")
