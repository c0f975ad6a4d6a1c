"""Reading the TOML files users write (robots, muscle parameters): one clear sentence for
each thing that can be wrong with them."""

from __future__ import annotations

import tomllib
from pathlib import Path

from salamuscle.base.errors import InputError


def load(path: str | Path) -> dict:
    """The TOML file at ``path`` as a dict; unreadable or invalid files are an InputError."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}.") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path} is not valid TOML: {exc}.") from None


def check_keys(where: str, table: dict, allowed: set[str], required: set[str]) -> None:
    """Refuse a key outside ``allowed`` and a missing key of ``required``."""
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise InputError(
            f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(allowed))}."
        )
    missing = sorted(required - set(table))
    if missing:
        raise InputError(f"{where}: missing key {missing[0]!r}.")


def number(where: str, key: str, value) -> float:
    """``value`` as a float; booleans, strings and tables are refused."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{where}: {key} must be a number, got {value!r}.")
    return float(value)


def numbers(where: str, key: str, value, count: int) -> list[float]:
    """``value`` as a list of exactly ``count`` floats."""
    if not isinstance(value, list):
        raise InputError(f"{where}: {key} must be a list of {count} numbers, got {value!r}.")
    if len(value) != count:
        raise InputError(f"{where}: {key} needs {count} values (one per joint), got {len(value)}.")
    return [number(where, key, v) for v in value]
