"""Muscle parameter files: TOML with one value per actuated joint.

    f_max = [30.0, 30.0, ...]   # N
    l_opt = [0.090, ...]        # m
    r = [0.095, ...]            # m, the joint width the muscles act across
    time_lag = 0.0              # s, global delay of the stimulation

`salamuscle swim --params FILE` reads it; fitting runs export the same format.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from salamuscle import tomlfile
from salamuscle.simulate import MuscleParameters

KEYS = {"f_max", "l_opt", "r", "time_lag"}


def read_parameters(path: str | Path, n_joints: int) -> MuscleParameters:
    """One set of muscle parameters from ``path`` for a robot of ``n_joints`` joints;
    an unknown or missing key, a wrong count or a bad value is refused in one sentence."""
    where = str(path)
    data = tomlfile.load(path)
    tomlfile.check_keys(where, data, KEYS, KEYS)
    arrays = {
        key: np.array([tomlfile.numbers(where, key, data[key], n_joints)])
        for key in ("f_max", "l_opt", "r")
    }
    lag = tomlfile.number(where, "time_lag", data["time_lag"])
    return MuscleParameters(arrays["f_max"], arrays["l_opt"], arrays["r"], np.array([lag]))


def write_parameters(
    params: MuscleParameters, path: str | Path, set_index: int = 0, comment: str = ""
) -> Path:
    """Write set ``set_index`` of ``params`` in the format `read_parameters` reads. Values
    are written with 17 significant digits, so they read back exactly."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def row(values) -> str:
        return "[" + ", ".join(f"{v:.17g}" for v in values) + "]"

    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [
        f"f_max = {row(params.f_max[set_index])}  # N",
        f"l_opt = {row(params.l_opt[set_index])}  # m",
        f"r = {row(params.r[set_index])}  # m",
        f"time_lag = {params.time_lag[set_index]:.17g}  # s",
    ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
