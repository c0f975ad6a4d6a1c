"""The controller's record of every cycle: the wall time of each phase (read, compute,
write), overruns, which modules answered, the safety functions' decisions, and per joint
the angle, velocity, torque, stimulation, activation, muscle lengths and forces. Written as
Parquet (through pyarrow) or CSV, read back, summarised and plotted
(`salamuscle robot log`).

Columns (times in s, angles in rad, velocities in rad/s, torques in N*m, lengths in m,
forces in N): ``cycle``, ``t_start_s``, ``read_s``, ``compute_s``, ``write_s``,
``cycle_s`` (read + compute + write), ``overrun`` (the cycle took longer than the period),
``answered`` (modules), ``note`` (a stop's reason); per joint j (1-based):
``angle_j``, ``velocity_j``, ``torque_j``, ``answered_j``, ``silent_j``, ``guarded_j``,
``clamped_j``, and per muscle ``stimulation_<left|right>_j``, ``activation_<...>_j``,
``length_<...>_j_m``, ``velocity_<...>_j_m_s`` (shortening), ``force_<...>_j_n`` and
``energy_rate_<...>_j_w`` (metabolic, W).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from salamuscle.base.errors import InputError

SIDES = ("left", "right")
FORMATS = (".parquet", ".csv")


class CycleLog:
    """Rows of cycles, kept in memory until written; ``period_s`` marks overruns."""

    def __init__(self, n_joints: int, period_s: float) -> None:
        self.n_joints = n_joints
        self.period_s = period_s
        self._rows: list[dict] = []

    def add(
        self,
        *,
        cycle,
        t_start,
        read_s,
        compute_s,
        write_s,
        answered,
        silent,
        guarded,
        clamped,
        angle,
        velocity,
        torque,
        drive,
        note,
    ) -> None:
        """One cycle's record (see the module's columns)."""
        total = read_s + compute_s + write_s
        row = {
            "cycle": cycle,
            "t_start_s": t_start,
            "read_s": read_s,
            "compute_s": compute_s,
            "write_s": write_s,
            "cycle_s": total,
            "overrun": total > self.period_s,
            "answered": int(np.sum(answered)),
            "note": note or "",
        }
        for j in range(self.n_joints):
            n = j + 1
            row |= {
                f"angle_{n}": float(angle[j]),
                f"velocity_{n}": float(velocity[j]),
                f"torque_{n}": float(torque[j]),
                f"answered_{n}": bool(answered[j]),
                f"silent_{n}": bool(silent[j]),
                f"guarded_{n}": bool(guarded[j]),
                f"clamped_{n}": bool(clamped[j]),
            }
            for s, side in enumerate(SIDES):
                row |= {
                    f"stimulation_{side}_{n}": float(drive.stimulation[j, s]),
                    f"activation_{side}_{n}": float(drive.activation[j, s]),
                    f"length_{side}_{n}_m": float(drive.length[j, s]),
                    f"velocity_{side}_{n}_m_s": float(drive.velocity[j, s]),
                    f"force_{side}_{n}_n": float(drive.force[j, s]),
                    f"energy_rate_{side}_{n}_w": float(drive.energy_rate[j, s]),
                }
        self._rows.append(row)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self._rows)

    def write(self, path: str | Path) -> Path:
        return write_log(self.frame(), path)


def write_log(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write ``frame`` as Parquet or CSV, by ``path``'s suffix."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise InputError(f"a cycle log is a .parquet or .csv file, got {path.name!r}.")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".parquet":
        frame.to_parquet(path, index=False)
    else:
        frame.to_csv(path, index=False, float_format="%.9g")
    return path


def read_log(path: str | Path) -> pd.DataFrame:
    """A cycle log written by `write_log`; a file that is not one is refused."""
    path = Path(path)
    if path.suffix not in FORMATS:
        raise InputError(f"a cycle log is a .parquet or .csv file, got {path.name!r}.")
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except FileNotFoundError:
        raise InputError(f"cannot read {path}: no such file.") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is not a cycle log: {exc}.") from None
    needed = ("cycle", "t_start_s", "read_s", "compute_s", "write_s")
    missing = [c for c in needed if c not in frame]
    if missing:
        raise InputError(f"{path} is not a cycle log: it has no column {missing[0]!r}.")
    return frame


@dataclass(frozen=True)
class Timing:
    """A run's timing: ``cycles``, the mean and largest time of each phase and of the whole
    cycle (s), ``overruns`` (cycles longer than the period), and ``jitter_s``, the standard
    deviation of the interval between cycle starts."""

    cycles: int
    mean_s: dict[str, float]
    max_s: dict[str, float]
    overruns: int
    jitter_s: float
    mean_period_s: float


def timing(frame: pd.DataFrame) -> Timing:
    """The timing summary of a cycle log."""
    phases = ("read_s", "compute_s", "write_s", "cycle_s")
    starts = frame["t_start_s"].to_numpy()
    intervals = np.diff(starts)
    return Timing(
        cycles=len(frame),
        mean_s={p: float(frame[p].mean()) for p in phases},
        max_s={p: float(frame[p].max()) for p in phases},
        overruns=int(frame["overrun"].sum()) if "overrun" in frame else 0,
        jitter_s=float(intervals.std()) if intervals.size > 1 else 0.0,
        mean_period_s=float(intervals.mean()) if intervals.size else float("nan"),
    )


def n_joints(frame: pd.DataFrame) -> int:
    """How many joints a cycle log holds."""
    n = 0
    while f"angle_{n + 1}" in frame:
        n += 1
    return n
