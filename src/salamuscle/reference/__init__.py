"""The thesis tables the model needs, packaged as CSV files with typed loaders.

Each file starts with a line ``# source: ...`` naming where its numbers come from; every
loaded table keeps that text in its ``source`` field. Positions are as the thesis gives
them (SVL for Delvolve's EMG, joint index for the robot); conversion to BL is done by
the callers with `morphometrics().svl_per_bl`.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

__all__ = [
    "DutyCycleTables",
    "JointProfile",
    "Morphometrics",
    "PublishedTiming",
    "SegmentWidths",
    "TargetKinematics",
    "delvolve_duty_cycles",
    "morphometrics",
    "published_emg_timing",
    "shaped_widths",
    "tail_spring_constants",
    "target_kinematics",
    "weight_profile",
    "width_profile",
]


@cache
def _read(name: str) -> tuple[str, dict[str, list[str]]]:
    text = resources.files(__package__).joinpath("data", name).read_text(encoding="utf-8")
    first, _, body = text.partition("\n")
    source = first.removeprefix("# source:").strip()
    rows = list(csv.DictReader(body.splitlines()))
    columns = {key: [row[key] for row in rows] for key in rows[0]}
    return source, columns


def _floats(cells: list[str]) -> np.ndarray:
    # Tables are cached and shared: read-only arrays keep one caller from editing another's.
    arr = np.array([float(c) if c.strip() else np.nan for c in cells])
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class TargetKinematics:
    """Median salamander joint kinematics at 1 Hz (thesis table 2.1).

    ``phase_lag_rad[j]`` is the lag of joint j behind joint j-1 (NaN for the first joint).
    `salamuscle.model.target.thesis_target` turns it into the desired angles.
    """

    joint: np.ndarray
    amplitude_max_rad: np.ndarray
    amplitude_sinefit_rad: np.ndarray
    phase_lag_rad: np.ndarray
    source: str


@dataclass(frozen=True)
class DutyCycleTables:
    """Delvolve's EMG burst and cycle durations by position along the body (thesis A.4).

    One row per (cycle-duration class, position) that the thesis reports; positions in SVL.
    """

    position_svl: np.ndarray
    cycle_duration_ms: np.ndarray
    burst_duration_ms: np.ndarray
    source: str

    @property
    def duty_cycle(self) -> np.ndarray:
        """Burst duration over cycle duration for every row (fraction of a cycle)."""
        return self.burst_duration_ms / self.cycle_duration_ms

    @property
    def cycle_classes_ms(self) -> np.ndarray:
        """The distinct cycle durations (ms), one per table of appendix A.4."""
        return np.unique(self.cycle_duration_ms)

    def mean_by_position(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (SVL, ascending) and the duty cycle averaged over the tables there."""
        positions = np.unique(self.position_svl)
        duty = self.duty_cycle
        means = np.array([duty[self.position_svl == p].mean() for p in positions])
        return positions, means


@dataclass(frozen=True)
class JointProfile:
    """One value per joint or tail joint, numbered from 1 (thesis tables 4.1, 4.3, 4.4)."""

    joint: np.ndarray
    value: np.ndarray
    source: str


@dataclass(frozen=True)
class SegmentWidths:
    """Widths of the shaped robot's head and segments 1..8 (thesis table 4.2), in m."""

    segment: tuple[str, ...]
    width_m: np.ndarray
    source: str


@dataclass(frozen=True)
class Morphometrics:
    """Body ratios: SVL/BL of the robot and body width/BL of the X-ray salamander."""

    svl_per_bl: float
    width_per_bl: float
    source: str


@dataclass(frozen=True)
class PublishedTiming:
    """Published EMG onset and offset phases by position along the body (docs/timing.md),
    in cycles after the muscle's longest length (negative: before it, while the muscle
    lengthens), the convention of `salamuscle.analysis.Timing`. One row per species and
    position, each with its publication (``reference``) and how its numbers were converted
    (``conversion``); positions in BL of the animal's total length."""

    species: tuple[str, ...]
    position_bl: np.ndarray
    onset_after_longest_cycles: np.ndarray
    offset_after_longest_cycles: np.ndarray
    reference: tuple[str, ...]
    conversion: tuple[str, ...]
    source: str


@cache
def target_kinematics() -> TargetKinematics:
    """Thesis table 2.1: amplitudes ((max-min)/2 and sine fit) and phase lags, rad."""
    source, col = _read("target_kinematics.csv")
    return TargetKinematics(
        joint=np.array([int(j) for j in col["joint"]]),
        amplitude_max_rad=_floats(col["amplitude_max_rad"]),
        amplitude_sinefit_rad=_floats(col["amplitude_sinefit_rad"]),
        phase_lag_rad=_floats(col["phase_lag_rad"]),
        source=source,
    )


@cache
def delvolve_duty_cycles() -> DutyCycleTables:
    """Thesis appendix A.4: the three tables of EMG burst and cycle durations."""
    source, col = _read("delvolve_duty_cycles.csv")
    return DutyCycleTables(
        position_svl=_floats(col["position_svl"]),
        cycle_duration_ms=_floats(col["cycle_duration_ms"]),
        burst_duration_ms=_floats(col["burst_duration_ms"]),
        source=source,
    )


def _joint_profile(name: str, column: str) -> JointProfile:
    source, col = _read(name)
    return JointProfile(
        joint=np.array([int(j) for j in col["joint"]]), value=_floats(col[column]), source=source
    )


@cache
def tail_spring_constants() -> JointProfile:
    """Thesis table 4.1: rotational stiffness of the 10 tail joints, N*m/rad."""
    return _joint_profile("tail_springs.csv", "stiffness_nm_per_rad")


@cache
def width_profile() -> JointProfile:
    """Thesis table 4.3: body width at each joint scaled to [0, 1] (profiles r)."""
    return _joint_profile("width_profile.csv", "value")


@cache
def weight_profile() -> JointProfile:
    """Thesis table 4.4: body mass at each joint scaled to [0, 1] (profiles F_max)."""
    return _joint_profile("weight_profile.csv", "value")


@cache
def shaped_widths() -> SegmentWidths:
    """Thesis table 4.2: widths of the shaped robot's head and 8 segments, in m."""
    source, col = _read("shaped_widths.csv")
    return SegmentWidths(
        segment=tuple(col["segment"]), width_m=_floats(col["width_cm"]) / 100.0, source=source
    )


@cache
def morphometrics() -> Morphometrics:
    """SVL/BL ratio of the robot (thesis A.2) and width/BL of the salamander (thesis 4.2.2)."""
    source, col = _read("morphometrics.csv")
    values = dict(zip(col["quantity"], _floats(col["value"]), strict=True))
    return Morphometrics(
        svl_per_bl=float(values["svl_per_bl"]),
        width_per_bl=float(values["width_per_bl"]),
        source=source,
    )


@cache
def published_emg_timing() -> PublishedTiming:
    """Published onset and offset phases of swimming EMG along the body, converted to
    cycles after the muscle's longest length (fish; no salamander numbers were found)."""
    source, col = _read("published_emg_timing.csv")
    return PublishedTiming(
        species=tuple(col["species"]),
        position_bl=_floats(col["position_bl"]),
        onset_after_longest_cycles=_floats(col["onset_after_longest_cycles"]),
        offset_after_longest_cycles=_floats(col["offset_after_longest_cycles"]),
        reference=tuple(col["reference"]),
        conversion=tuple(col["conversion"]),
        source=source,
    )
