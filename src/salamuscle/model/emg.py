"""Muscle stimulation: EMG reconstructed from Delvolve's tables (thesis 2.3), or recorded.

A stimulation ``u`` is dimensionless in [0, 1] and laid out as (time, joint, side) with
side 0 = left muscle and side 1 = right muscle (`LEFT`, `RIGHT`). Times are in s,
frequencies in Hz, positions along the body in BL from the snout tip, phases in cycles.

Reconstruction: each muscle fires one half-sine burst per cycle, of amplitude 0.8, lasting
the duty cycle found at its joint's position (Delvolve's three tables averaged per position,
linearly interpolated, held constant beyond the measured range). A burst starts at the
rostrocaudal phase lag of its position relative to the first joint; the left side fires
half a cycle after the right.

The global time lag of a fit (`salamuscle.MuscleParameters.time_lag`) belongs to the
parameter set, not to the stimulation: the engine delays whatever stimulation drives the
muscles by each set's lag, u_applied(t) = u(t - time_lag), and records what it applied
(`salamuscle.Trajectory.stimulation`). There is no other place a lag is applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from salamuscle import reference
from salamuscle.base import validation, vecmath
from salamuscle.base.csvfile import csv_header, read_numeric_csv
from salamuscle.base.errors import InputError
from salamuscle.model.morphology import Robot

LEFT, RIGHT = 0, 1
BURST_AMPLITUDE = 0.8  # thesis 2.3: leaves room to raise activation with frequency
LEFT_LAG_CYCLES = 0.5
DEFAULT_LAG_CYCLES_PER_BL = 1.0  # assumption (MODEL.md 3): Delvolve's fig 6 is not in the text
# The same assumption as the speed of the EMG's travelling wave, in BL per cycle (docs/timing.md,
# "The EMG wave speed"): uncertain, so it is an option, swept by the timing study.
DEFAULT_EMG_WAVE_SPEED = 1.0 / DEFAULT_LAG_CYCLES_PER_BL
# BL per cycle; outside, a value is taken for a unit slip (a lag per joint in degrees, a
# speed in m/s): below 0.2 neighbouring joints of the salamander robot would fire almost
# half a cycle apart, above 20 the whole body within a twentieth of a cycle.
EMG_WAVE_SPEED_RANGE = (0.2, 20.0)


@njit(cache=True, fastmath=vecmath.FASTMATH, error_model=vecmath.ERROR_MODEL, inline="always")
def half_sine_burst_kernel(t, frequency, onset_cycles, duty, amplitude):
    """Stimulation at time t (s) of a muscle bursting once a cycle, from ``onset_cycles``."""
    phase = frequency * t - onset_cycles
    s = phase - np.floor(phase)
    # libm-free sine (the engine calls this in loops over SIMD lanes); its argument is in
    # [0, pi) where the burst is on, and beyond it (a value then discarded) off.
    burst = amplitude * vecmath.sin_half_turn(math.pi * s / duty)
    return burst if s < duty else 0.0


@njit(cache=True)
def _bursts(time, frequency, onsets, duty, amplitude):
    n_joints = onsets.shape[0]
    out = np.empty((time.size, n_joints, 2))
    for k in range(time.size):
        for j in range(n_joints):
            for side in range(2):
                out[k, j, side] = half_sine_burst_kernel(
                    time[k], frequency, onsets[j, side], duty[j], amplitude
                )
    return out


def check_time_lag(time_lag: float, frequency: float) -> float:
    """``time_lag`` (s) of a parameter set swimming at ``frequency`` (Hz), refused outside
    [0, 1/frequency): the thesis' TimeLag is a shift within one cycle (MODEL.md 6)."""
    period = 1.0 / float(validation.positive("frequency", frequency, " Hz"))
    lag = float(validation.finite("time_lag", time_lag, " s"))
    if not 0.0 <= lag < period:
        raise InputError(
            f"time_lag must lie in [0, {period:g}) s (one period at {frequency:g} Hz), "
            f"got {lag:g} s."
        )
    return lag


@dataclass(frozen=True)
class Stimulation:
    """Stimulation sampled on a uniform time grid: ``u`` is (len(time), n_joints, 2)."""

    time: np.ndarray
    u: np.ndarray

    @property
    def n_joints(self) -> int:
        return self.u.shape[1]

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0]) if self.time.size > 1 else 0.0


@dataclass(frozen=True)
class BodyProfile:
    """A quantity along the body: ``value`` at ``position_bl``, interpolated linearly and
    held constant beyond the first and last positions."""

    position_bl: np.ndarray
    value: np.ndarray
    source: str

    def __post_init__(self) -> None:
        pos = validation.finite(f"{self.source}: position_bl", self.position_bl, " BL")
        validation.finite(f"{self.source}: value", self.value)
        if pos.size == 0 or pos.shape != np.shape(self.value):
            raise InputError(
                f"{self.source}: needs as many values as positions, at least one, "
                f"got {pos.size} positions and {np.size(self.value)} values."
            )
        if np.any(np.diff(pos) <= 0):
            raise InputError(f"{self.source}: positions must increase strictly along the body.")

    def at(self, position_bl: ArrayLike) -> np.ndarray:
        return np.interp(np.asarray(position_bl, dtype=float), self.position_bl, self.value)


def duty_cycle_profile() -> BodyProfile:
    """Delvolve's duty cycles (thesis A.4), averaged over the three tables, against BL."""
    positions_svl, duty = reference.delvolve_duty_cycles().mean_by_position()
    svl_per_bl = reference.morphometrics().svl_per_bl
    return BodyProfile(
        positions_svl * svl_per_bl, duty, "Delvolve et al. 1997 duty cycles (thesis A.4), mean"
    )


def default_phase_lag_profile(lag_cycles_per_bl: float = DEFAULT_LAG_CYCLES_PER_BL) -> BodyProfile:
    """ASSUMED rostrocaudal lag: a constant ``lag_cycles_per_bl`` cycles per BL (default 1).

    Delvolve's measured lags (their fig 6) are not in the thesis text; replace this with
    `phase_lag_profile_from_csv` when a measured table is at hand.
    """
    lag = float(validation.finite("lag_cycles_per_bl", lag_cycles_per_bl, " cycles/BL"))
    return BodyProfile(
        np.array([0.0, 1.0]),
        np.array([0.0, lag]),
        f"default phase lag: {lag:g} cycle/BL (assumption, not measured)",
    )


def check_emg_wave_speed(emg_wave_speed: float) -> float:
    """``emg_wave_speed`` (BL per cycle, head to tail), refused outside `EMG_WAVE_SPEED_RANGE`."""
    if isinstance(emg_wave_speed, bool) or np.ndim(emg_wave_speed) != 0:
        raise InputError(
            f"emg_wave_speed must be one number (BL per cycle), got {emg_wave_speed!r}."
        )
    speed = float(validation.finite("emg_wave_speed", emg_wave_speed, " BL per cycle"))
    low, high = EMG_WAVE_SPEED_RANGE
    if not low <= speed <= high:
        raise InputError(
            f"emg_wave_speed must lie in [{low:g}, {high:g}] BL per cycle (the EMG wave's speed "
            f"from head to tail; 1 is one cycle of lag per body length), got {speed:g}."
        )
    return speed


def wave_speed_phase_lag_profile(emg_wave_speed: float) -> BodyProfile:
    """ASSUMED rostrocaudal lag of an EMG wave travelling at ``emg_wave_speed`` BL per cycle
    from head to tail: a constant 1 / ``emg_wave_speed`` cycles per BL (the default speed,
    1 BL per cycle, gives `default_phase_lag_profile`'s values)."""
    speed = check_emg_wave_speed(emg_wave_speed)
    return BodyProfile(
        np.array([0.0, 1.0]),
        np.array([0.0, 1.0 / speed]),
        f"EMG wave {speed:g} BL/cycle, a lag of {1.0 / speed:.4g} cycle/BL "
        "(assumption, not measured)",
    )


def phase_lag_profile_from_csv(path: str | Path) -> BodyProfile:
    """A user table of the phase lag along the body: columns ``position_bl``, ``lag_cycles``."""
    columns = read_numeric_csv(path, ("position_bl", "lag_cycles"))
    return BodyProfile(columns["position_bl"], columns["lag_cycles"], f"phase lag from {path}")


def duty_cycle_profile_from_csv(path: str | Path) -> BodyProfile:
    """A user table of the duty cycle along the body: columns ``position_bl``, ``duty_cycle``
    (fractions of a cycle, each strictly between 0 and 1)."""
    columns = read_numeric_csv(path, ("position_bl", "duty_cycle"))
    validation.in_open(f"{path}: duty cycle", columns["duty_cycle"], 0.0, 1.0)
    return BodyProfile(columns["position_bl"], columns["duty_cycle"], f"duty cycle from {path}")


@dataclass(frozen=True)
class ReconstructedEMG:
    """Half-sine EMG bursts for muscles at ``joint_positions_bl``, built from profiles, at
    ``frequency`` (Hz); periodic, so defined at any time, negative ones included.
    ``left_lag_cycles`` is the delay of each left muscle behind its right partner."""

    joint_positions_bl: np.ndarray
    frequency: float = 1.0
    amplitude: float = BURST_AMPLITUDE
    duty_cycle: BodyProfile = field(default_factory=duty_cycle_profile)
    phase_lag: BodyProfile = field(default_factory=default_phase_lag_profile)
    left_lag_cycles: float = LEFT_LAG_CYCLES

    def __post_init__(self) -> None:
        pos = validation.finite("joint position", self.joint_positions_bl, " BL")
        if pos.ndim != 1 or pos.size == 0:
            raise InputError("joint positions must be a non-empty list of positions in BL.")
        object.__setattr__(self, "joint_positions_bl", pos)
        validation.positive("frequency", self.frequency, " Hz")
        validation.in_closed("EMG amplitude", self.amplitude, 0.0, 1.0)
        validation.in_open("duty cycle", self.duty_cycles, 0.0, 1.0)
        validation.finite("left_lag_cycles", self.left_lag_cycles, " cycles")

    @classmethod
    def for_robot(
        cls, robot: Robot, emg_wave_speed: float | None = None, **options
    ) -> ReconstructedEMG:
        """The reconstructed EMG at the actuated joints of ``robot``; with
        ``emg_wave_speed`` (BL per cycle), its lag is `wave_speed_phase_lag_profile`'s. The
        fitting objective and the swim both build their EMG here."""
        if emg_wave_speed is not None:
            if "phase_lag" in options:
                raise InputError("give an EMG wave speed or a phase-lag profile, not both.")
            options["phase_lag"] = wave_speed_phase_lag_profile(emg_wave_speed)
        return cls(robot.joint_positions_bl, **options)

    @property
    def n_joints(self) -> int:
        return self.joint_positions_bl.size

    @property
    def duty_cycles(self) -> np.ndarray:
        """Duty cycle of each joint's muscles (fraction of a cycle)."""
        return self.duty_cycle.at(self.joint_positions_bl)

    @property
    def onset_cycles(self) -> np.ndarray:
        """Burst onset of each muscle in cycles, (n_joints, 2) with columns left, right."""
        lag = self.phase_lag.at(self.joint_positions_bl)
        right = lag - lag[0]
        return np.stack([right + self.left_lag_cycles, right], axis=1)

    def at(self, time: ArrayLike) -> np.ndarray:
        """Stimulation at the given times (s): (len(time), n_joints, 2)."""
        t = np.atleast_1d(validation.finite("time", time, " s"))
        return _bursts(t, self.frequency, self.onset_cycles, self.duty_cycles, self.amplitude)

    def sample(self, duration: float, dt: float, time_lag: float = 0.0) -> Stimulation:
        """Stimulation on the grid 0, dt, ..., up to ``duration`` (s) inclusive; with a
        ``time_lag`` (s), as the engine applies it to a parameter set of that lag:
        u(t - time_lag)."""
        lag = float(validation.at_least("time_lag", time_lag, 0.0, " s"))
        return Stimulation(*_grid_and(lambda t: self.at(t - lag), duration, dt))


def _grid_and(sampler, duration: float, dt: float):
    duration = float(validation.positive("duration", duration, " s"))
    dt = float(validation.positive("dt", dt, " s"))
    time = np.arange(math.floor(duration / dt + 1e-9) + 1) * dt
    return time, sampler(time)


@dataclass(frozen=True)
class RecordedEMG:
    """A recorded (rectified, normalised) EMG: ``u`` is (len(time), n_joints, 2) in [0, 1]."""

    time: np.ndarray
    u: np.ndarray
    source: str = "recorded EMG"

    @classmethod
    def from_csv(cls, path: str | Path, n_joints: int | None = None) -> RecordedEMG:
        """Read a CSV with a ``time`` column (s) and ``left_j``, ``right_j`` for j = 1..n.

        With ``n_joints`` given, every one of its 2 n channels must be present; otherwise
        n is the largest j for which both channels exist, and none may be missing below it.
        """
        header = csv_header(path)
        if n_joints is None:
            n_joints = 0
            while f"left_{n_joints + 1}" in header or f"right_{n_joints + 1}" in header:
                n_joints += 1
            if n_joints == 0:
                raise InputError(f"{path}: no EMG channel columns (left_1, right_1, ...).")
        channels = [f"{side}_{j}" for j in range(1, n_joints + 1) for side in ("left", "right")]
        columns = read_numeric_csv(path, ("time", *channels))
        time = columns["time"]
        if time.size < 2 or np.any(np.diff(time) <= 0):
            raise InputError(f"{path}: column 'time' must increase strictly, over 2 rows or more.")
        u = np.stack(
            [
                np.stack([columns[f"left_{j}"], columns[f"right_{j}"]], axis=1)
                for j in range(1, n_joints + 1)
            ],
            axis=1,
        )
        bad = (u < 0) | (u > 1)
        if bad.any():
            row, joint, side = (int(i[0]) for i in np.nonzero(bad))
            column = f"{('left', 'right')[side]}_{joint + 1}"
            raise InputError(
                f"{path}: row {row + 2}, column '{column}' holds {u[row, joint, side]:g}; "
                "a stimulation must lie in [0, 1]."
            )
        return cls(time, u, str(path))

    @property
    def n_joints(self) -> int:
        return self.u.shape[1]

    def at(self, time: ArrayLike, periodic: bool = False) -> np.ndarray:
        """Linear interpolation at the given times (s); ``periodic`` repeats the recording."""
        t = np.atleast_1d(validation.finite("time", time, " s"))
        t0, t1 = self.time[0], self.time[-1]
        if periodic:
            t = t0 + np.mod(t - t0, t1 - t0)
        elif t.min() < t0 - 1e-12 or t.max() > t1 + 1e-12:
            raise InputError(
                f"{self.source} covers {t0:g} to {t1:g} s, but {t.min():g} to {t.max():g} s "
                "was asked; shorten the run or repeat the recording (periodic=True)."
            )
        flat = self.u.reshape(self.time.size, -1)
        out = np.stack([np.interp(t, self.time, flat[:, c]) for c in range(flat.shape[1])], 1)
        return out.reshape(t.size, *self.u.shape[1:])

    def resample(
        self, dt: float, duration: float | None = None, periodic: bool = False
    ) -> Stimulation:
        """The recording on the grid t0, t0 + dt, ... over ``duration`` s (default: all of it)."""
        span = self.time[-1] - self.time[0] if duration is None else duration
        time, u = _grid_and(lambda t: self.at(self.time[0] + t, periodic), span, dt)
        return Stimulation(time, u)
