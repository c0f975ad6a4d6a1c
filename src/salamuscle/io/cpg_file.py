"""CPG files: TOML describing a `salamuscle.model.cpg.CPG` for a robot, every key optional.

    frequency = 1.0               # Hz: sets the drive through the mapping (or give drive)
    drive = 3.5                   # the descending drive itself (not with frequency)
    turning = 0.0                 # left drive minus right drive (> 0 turns left)
    emg_wave_speed = 1.0          # BL per cycle: the phase biases of the reconstructed EMG
                                  # (default: the parameter set's, else 1)
    body_coupling = 10.0          # 1/s, neighbour to neighbour, both ways
    contralateral_coupling = 10.0 # 1/s, left to right within a joint
    convergence = 20.0            # 1/s, the amplitudes' rate a
    feedback_phase = 0.0          # rad/s per unit stretch: one value, or one per joint
    feedback_amplitude = 0.0      # per unit stretch: one value, or one per joint
    feedback_lead = 0.0           # s: the sensed stretch is xi + lead dxi/dt; one or per joint
    start = "locked"              # "locked" (the EMG's phases and the drive's amplitude)
                                  # or "rest" (every phase 0, every amplitude 0)
    weights = [[...], ...]        # optional N x N (N = 2 joints): replaces the chain's
    phase_bias = [[...], ...]     # optional N x N, rad

    [mapping]                     # optional: the drive's laws (`DriveMapping`)
    frequency_slope = 0.2
    frequency_offset = 0.3
    amplitude_slope = 0.04
    amplitude_offset = 0.66
    low = 1.0
    high = 10.0

`salamuscle swim --cpg FILE` reads it; ``--cpg chain`` is the file with no keys.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from salamuscle.base import tomlfile, validation
from salamuscle.base.errors import InputError
from salamuscle.model.cpg import CPG, DriveMapping
from salamuscle.model.emg import DEFAULT_EMG_WAVE_SPEED
from salamuscle.model.morphology import Robot

CHAIN = "chain"
# The keys that take one number; then those that take lists, a word or a table.
SCALAR_KEYS = (
    "frequency",
    "drive",
    "turning",
    "emg_wave_speed",
    "body_coupling",
    "contralateral_coupling",
    "convergence",
)
KEYS = {
    *SCALAR_KEYS,
    "feedback_phase",
    "feedback_amplitude",
    "feedback_lead",
    "start",
    "weights",
    "phase_bias",
    "mapping",
}
MAPPING_KEYS = {
    "frequency_slope",
    "frequency_offset",
    "amplitude_slope",
    "amplitude_offset",
    "low",
    "high",
}
STARTS = ("locked", "rest")
FEEDBACK_KEYS = ("feedback_phase", "feedback_amplitude", "feedback_lead")


def load_cpg(
    spec: str | Path,
    robot: Robot,
    frequency: float = 1.0,
    emg_wave_speed: float | None = None,
) -> CPG:
    """The CPG of ``spec`` (`CHAIN` or a CPG file) for ``robot``; ``frequency`` (Hz) and
    ``emg_wave_speed`` (BL per cycle) are used where the file gives neither."""
    if str(spec) == CHAIN:
        return cpg_from_table({}, robot, frequency, emg_wave_speed, CHAIN)
    return cpg_from_table(tomlfile.load(spec), robot, frequency, emg_wave_speed, str(spec))


def cpg_from_table(
    data: dict, robot: Robot, frequency: float, emg_wave_speed: float | None, where: str
) -> CPG:
    """A CPG file's table as a `CPG` for ``robot`` (see the module's format)."""
    tomlfile.check_keys(where, data, KEYS, set())
    if "frequency" in data and "drive" in data:
        raise InputError(f"{where}: give frequency or drive, not both.")
    mapping = DriveMapping()
    if "mapping" in data:
        table = data["mapping"]
        if not isinstance(table, dict):
            raise InputError(f"{where}: mapping must be a table of the drive's laws.")
        tomlfile.check_keys(f"{where} [mapping]", table, MAPPING_KEYS, set())
        mapping = DriveMapping(
            **{k: tomlfile.number(f"{where} [mapping]", k, v) for k, v in table.items()}
        )
    scalars = {k: tomlfile.number(where, k, data[k]) for k in SCALAR_KEYS if k in data}
    speed = scalars.get("emg_wave_speed", emg_wave_speed)
    nj = robot.n_joints
    gains = {k: _gain(where, k, data[k], nj) for k in FEEDBACK_KEYS if k in data}
    options = {"mapping": mapping, **gains}
    for key in ("turning", "convergence"):
        if key in scalars:
            options[key] = scalars[key]
    chain_frequency = scalars.get("frequency", frequency)
    if "drive" in scalars:
        validation.at_least(f"{where}: the CPG's drive", scalars["drive"], 0.0)
        chain_frequency = float(mapping.frequency(scalars["drive"]))
        if chain_frequency <= 0.0:
            raise InputError(
                f"{where}: a drive of {scalars['drive']:g} lies outside the mapping's range "
                f"[{mapping.low:g}, {mapping.high:g}]: the oscillators would stand still."
            )
    cpg = CPG.for_robot(
        robot,
        chain_frequency,
        emg_wave_speed=DEFAULT_EMG_WAVE_SPEED if speed is None else speed,
        **{k: scalars[k] for k in ("body_coupling", "contralateral_coupling") if k in scalars},
        **options,
    )
    if "drive" in scalars:
        cpg = cpg.with_drive(scalars["drive"])
    n = 2 * nj
    matrices = {k: _matrix(where, k, data[k], n) for k in ("weights", "phase_bias") if k in data}
    if matrices:
        cpg = replace(cpg, **matrices)
    start = data.get("start", "locked")
    if start not in STARTS:
        raise InputError(f"{where}: start must be one of {', '.join(STARTS)}, got {start!r}.")
    if start == "rest":
        cpg = replace(cpg, initial_phase=np.zeros(n), initial_amplitude=np.zeros(n))
    return cpg


def _gain(where: str, key: str, value, n_joints: int) -> np.ndarray:
    if isinstance(value, list):
        return np.array(tomlfile.numbers(where, key, value, n_joints))
    return np.full(n_joints, tomlfile.number(where, key, value))


def _matrix(where: str, key: str, value, n: int) -> np.ndarray:
    rows = value if isinstance(value, list) else []
    if len(rows) != n or any(not isinstance(row, list) or len(row) != n for row in rows):
        raise InputError(
            f"{where}: {key} must be a {n} x {n} matrix (a list of {n} rows of {n} numbers: "
            "two oscillators per joint)."
        )
    return np.array([[tomlfile.number(where, key, v) for v in row] for row in rows])
