"""Swimming metrics from a `Trajectory` (thesis 2.2 and 4.5).

Everything is measured over an analysis window: the last whole number of cycles after a
transient (default 5 s), so that averages over the window are not biased by a part cycle.

Frames and signs: the swimming frame has x along the mean swimming direction (the body
centroid's displacement over the window) and y to its left.
Joint phases follow theta_j(t) = A_j sin(2 pi f t + phi_j); the phase lag of joint j is
phi_{j-1} - phi_j (positive when the wave runs from head to tail), as in thesis table 2.1.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.emg import LEFT
from salamuscle.model.morphology import Robot
from salamuscle.model.muscle import V_MAX_PER_L_OPT
from salamuscle.model.target import Target

# The thesis' protocol (4.3): a swim of 10 s whose error is measured from 5 s on. Swims and
# fits score alike by default.
DEFAULT_DURATION = 10.0  # s
DEFAULT_TRANSIENT = 5.0  # s
# A muscle faster than its v_max for this share of the window is warned of: 1 %, above the
# instants a kink crossing or a start-up gives.
OVER_V_MAX_SHARE = 0.01


def analysis_window(time: np.ndarray, frequency: float, transient: float) -> np.ndarray:
    """Mask of the recorded instants in the last whole cycles after ``transient`` (s)."""
    time = np.asarray(time, dtype=float)
    validation.positive("frequency", frequency, " Hz")
    validation.at_least("transient", transient, 0.0, " s")
    period = 1.0 / frequency
    n_cycles = math.floor((time[-1] - transient) / period + 1e-9)
    if n_cycles < 1:
        raise InputError(
            f"the trajectory ends at {time[-1]:g} s: after the {transient:g} s transient it "
            f"holds less than one cycle of {period:g} s."
        )
    start = time[-1] - n_cycles * period
    return time >= start - 1e-9


def kinematic_error(
    joint_angles: np.ndarray, time: np.ndarray, target: Target, frequency: float | None = None
) -> np.ndarray:
    """The thesis' fitting error (MODEL.md section 6) of each set: the mean over joints of
    the mean over time of |theta_j - theta_desired_j| / A_j. ``joint_angles`` (P, T, n)
    rad at ``time`` (T,) s, already cut to the window; returns (P,). A set whose angles
    are not finite gets an infinite error."""
    angles = np.asarray(joint_angles, dtype=float)
    if angles.shape[-1] != target.n_joints:
        raise InputError(
            f"the target has {target.n_joints} joints, the trajectory {angles.shape[-1]}."
        )
    desired = target.desired_angles(time, frequency)
    error = np.mean(np.abs(angles - desired) / target.amplitude_rad, axis=(-2, -1))
    return np.where(np.isfinite(error), error, np.inf)


def trajectory_error(
    trajectory,
    target: Target,
    transient: float = DEFAULT_TRANSIENT,
    frequency: float | None = None,
) -> np.ndarray:
    """The fitting error (`kinematic_error`) of every set of ``trajectory`` over its
    analysis window, (P,); infinite for a set that did not stay finite or that oscillated
    at the step rate (`Trajectory.rang`: its angles are the integrator's). The one place the
    error of a simulated swim is computed: the fitting objective, `analyse` and so the
    swim's metrics all call it. ``frequency`` (Hz) defaults to the trajectory's."""
    f = swimming_frequency(trajectory, frequency)
    window = analysis_window(trajectory.time, f, transient)
    angles = trajectory.actuated_angles[:, window]
    error = kinematic_error(angles, trajectory.time[window], target, f)
    return np.where(trajectory.ok & ~trajectory.rang, error, np.inf)


def swimming_frequency(trajectory, frequency: float | None = None) -> float:
    """``frequency`` (Hz) if given, else the trajectory's own (its EMG's or joint wave's)."""
    f = trajectory.frequency if frequency is None else frequency
    if f is None:
        raise InputError(
            "this trajectory's stimulation has no frequency (a recorded EMG): give frequency=."
        )
    return float(validation.positive("frequency", f, " Hz"))


@dataclass(frozen=True)
class SineFit:
    """theta(t) = amplitude sin(2 pi frequency (t - t_ref) + phase) + offset, per signal
    (rad, Hz, rad, rad); ``t_ref`` (s) is the time the phases refer to."""

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    t_ref: float


def _sine(t, amplitude, frequency, phase, offset):
    return amplitude * np.sin(2 * np.pi * frequency * t + phase) + offset


def _fft_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """The strongest frequency of ``y`` sampled evenly at ``t`` (Hz), refined between bins
    by a parabola through the log magnitudes."""
    n = y.size
    pad = 8 * n  # finer bins than the window alone gives
    spectrum = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(n), pad))
    k = int(np.argmax(spectrum[1:])) + 1
    shift = 0.0
    if 1 <= k < spectrum.size - 1:
        a, b, c = np.log(spectrum[k - 1 : k + 2] + 1e-300)
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
    return (k + shift) / (pad * (t[1] - t[0]))


def sine_fit(time: np.ndarray, signals: np.ndarray) -> SineFit:
    """Least-squares sine fit of each column of ``signals`` (T, n) at ``time`` (T,) s.

    Started as the thesis did (A0 = (max-min)/2, f0 from an FFT) except for the phase: it
    starts from the linear least-squares phase at f0 rather than 0, which keeps the fit
    from falling into a neighbouring minimum. A constant offset is fitted too. A flat
    signal gets amplitude 0 and a NaN phase.
    """
    t = np.asarray(time, dtype=float)
    y = np.atleast_2d(np.asarray(signals, dtype=float).T).T
    t_ref = 0.5 * (t[0] + t[-1])
    tc = t - t_ref
    n = y.shape[1]
    out = {k: np.full(n, np.nan) for k in ("amplitude", "frequency", "phase", "offset")}
    for j in range(n):
        yj = y[:, j]
        half_range = 0.5 * (yj.max() - yj.min())
        if not half_range > 1e-12:
            out["amplitude"][j], out["offset"][j] = 0.0, float(yj.mean())
            continue
        f0 = _fft_frequency(t, yj)
        basis = np.column_stack([np.sin(2 * np.pi * f0 * tc), np.cos(2 * np.pi * f0 * tc)])
        (s, c), *_ = np.linalg.lstsq(basis, yj - yj.mean(), rcond=None)
        p0 = [half_range, f0, math.atan2(c, s), yj.mean()]
        try:
            with warnings.catch_warnings():  # an exact fit has no covariance: not an error
                warnings.simplefilter("ignore", OptimizeWarning)
                (a, f, phi, off), _ = curve_fit(_sine, tc, yj, p0=p0, maxfev=2000)
        except RuntimeError:  # no convergence: keep the linear fit at f0
            a, f, phi, off = math.hypot(s, c), f0, math.atan2(c, s), yj.mean()
        if a < 0:
            a, phi = -a, phi + math.pi
        out["amplitude"][j], out["frequency"][j] = a, f
        out["phase"][j], out["offset"][j] = wrap_angle(phi), off
    return SineFit(**out, t_ref=t_ref)


def wrap_angle(angle):
    """Angle(s) wrapped to (-pi, pi] (rad)."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)


def phase_lags(phase: np.ndarray) -> np.ndarray:
    """Lag of each joint behind the previous one, phi_{j-1} - phi_j wrapped to (-pi, pi]
    (rad); the result has one entry fewer than ``phase`` (the first is for joint 2)."""
    phase = np.asarray(phase, dtype=float)
    return wrap_angle(phase[:-1] - phase[1:])


def wave_speed(positions_bl: np.ndarray, lags: np.ndarray, frequency: float) -> float:
    """Body-wave speed V (BL/s): 2 pi f over the slope of the summed phase lags (rad)
    against the joints' positions (BL), fitted by least squares. NaN if the wave does
    not travel (zero slope)."""
    phase = np.concatenate([[0.0], np.cumsum(lags)])
    slope = np.polyfit(np.asarray(positions_bl, dtype=float), phase, 1)[0]
    return 2 * np.pi * frequency / slope if slope != 0 else math.nan


def swimming_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body points (T, n, 2) m expressed in the swimming frame: x along the displacement
    of the body centroid from the first instant to the last (over whole cycles its
    oscillation cancels, so this is the mean swimming direction; a body that went nowhere
    takes its mean snout-to-tail axis, reversed), y to its left, origin at the centroid's
    mean position. Returns (points in the frame, direction unit vector)."""
    points = np.asarray(points, dtype=float)
    centroid = points.mean(axis=1)
    direction = centroid[-1] - centroid[0]
    if not np.linalg.norm(direction) > 1e-9:
        direction = np.mean(points[:, 0] - points[:, -1], axis=0)
    direction = direction / np.linalg.norm(direction)
    normal = np.array([-direction[1], direction[0]])
    rel = points - centroid.mean(axis=0)
    return np.stack([rel @ direction, rel @ normal], axis=-1), direction


def lateral_displacement(points_in_frame: np.ndarray) -> np.ndarray:
    """Half the peak-to-peak lateral excursion of each point, (max - min)/2 of y (m)."""
    y = points_in_frame[..., 1]
    return 0.5 * (y.max(axis=0) - y.min(axis=0))


def froude_efficiency(
    time: np.ndarray, tail_tip: np.ndarray, tail_behind: np.ndarray, speed: float
) -> float:
    """Froude efficiency of elongated-body theory (Lighthill 1960, 1971) from the tail tip.

    ``tail_tip`` and ``tail_behind`` (T, 2) m: the tip and the point in front of it on the
    last link, in the swimming frame; ``speed`` U (m/s). With h the tip's lateral position,
    h_t its rate and h_x the body's lateral slope at the tip (per m towards the tail),
    w = h_t + U h_x is the water's lateral velocity left behind, and
    eta = 1 - <w^2> / (2 <w h_t>). A travelling wave of slip U/V gives (1 + U/V)/2.
    NaN where the tail does no lateral work on the water (<w h_t> <= 0).
    """
    h_t = np.gradient(tail_tip[:, 1], time)
    dx = tail_tip[:, 0] - tail_behind[:, 0]
    h_x = -(tail_tip[:, 1] - tail_behind[:, 1]) / dx  # x grows forward, h_x towards the tail
    w = h_t + speed * h_x
    work = np.mean(w * h_t)
    return float(1.0 - np.mean(w**2) / (2 * work)) if work > 0 else math.nan


@dataclass(frozen=True)
class Timing:
    """Activation against body curvature, per joint, for the muscles of one ``side``
    (`LEFT` or `RIGHT`): the data of a D'Aout-style diagram (thesis figs 4.18, 4.19).

    Event times (s), arrays (n_cycles, n_joints), one per cycle of ``cycle_start`` (s); NaN
    where a cycle lacks the event: ``longest`` and ``shortest``, when the muscle is longest
    (the joint bent away from it) and shortest; ``angle_max``, when the joint's angle away
    from the muscle is at its maximum, the thesis' "maximal angle" at which "the
    corresponding muscle is fully extended" (fig 4.18): -theta's maximum for the left
    muscle, theta's for the right (theta > 0 bends the body concave to the left; with the
    rigid muscle geometry of `salamuscle.model.joint` it is the longest instant, from which it
    parts where the muscle's length is not the joint angle's alone); ``onset`` and
    ``offset``, when the stimulation rises above and falls below the burst threshold.

    Phases (cycles, per joint; circular means over the cycles):

    - ``onset_phase``: onset after the muscle's longest instant, in (-0.5, 0.5]; negative
      means before it, i.e. (for a cycle that lengthens and shortens for half a cycle each)
      while the muscle is still lengthening;
    - ``offset_phase``: offset after the longest instant, unwrapped to
      [onset_phase, onset_phase + 1), so that the burst runs from one to the other;
    - ``shortest_phase``: the shortest instant after the longest, in [0, 1);
    - ``onset_after_angle_max`` and ``offset_after_angle_max``: the same two against the
      joint angle's maximum (``angle_max``);
    - ``onset_lengthening_fraction``: the fraction of cycles whose onset falls while the
      muscle lengthens (its length rising), in [0, 1];
    - ``emg_phase`` and ``angle_max_phase``: the onset and the angle maximum after the first
      cycle's start, unwrapped along the body from the first joint (each joint within half
      a cycle of the one in front): the EMG wave and the curvature wave.

    ``positions_bl`` (BL behind the snout tip) are the joints'. The wave speeds (BL per
    cycle, positive from head to tail) are the inverse least-squares slopes of
    ``emg_phase`` and ``angle_max_phase`` against ``positions_bl``.
    """

    side: int
    cycle_start: np.ndarray
    longest: np.ndarray
    shortest: np.ndarray
    angle_max: np.ndarray
    onset: np.ndarray
    offset: np.ndarray
    positions_bl: np.ndarray
    onset_phase: np.ndarray
    offset_phase: np.ndarray
    shortest_phase: np.ndarray
    onset_after_angle_max: np.ndarray
    offset_after_angle_max: np.ndarray
    onset_lengthening_fraction: np.ndarray
    emg_phase: np.ndarray
    angle_max_phase: np.ndarray
    emg_wave_speed_bl_per_cycle: float
    curvature_wave_speed_bl_per_cycle: float

    @property
    def side_name(self) -> str:
        """``"left"`` or ``"right"``: whose muscles these are."""
        return "left" if self.side == LEFT else "right"

    @property
    def wave_speed_ratio(self) -> float:
        """EMG wave speed over curvature wave speed (> 1 where, as in the animal, the EMG
        wave runs faster than the bending wave); NaN if either is unknown."""
        emg, bend = self.emg_wave_speed_bl_per_cycle, self.curvature_wave_speed_bl_per_cycle
        return emg / bend if math.isfinite(emg) and math.isfinite(bend) else math.nan

    @property
    def onset_during_lengthening(self) -> np.ndarray:
        """Per joint, whether the onset falls while the muscle lengthens in most cycles."""
        return self.onset_lengthening_fraction > 0.5

    def metrics(self) -> dict:
        """The timing keys of `SwimAnalysis.metrics` (docs/analysis.md, "Timing")."""
        per_joint = {
            "activation_onset_after_longest_cycles": self.onset_phase,
            "activation_offset_after_longest_cycles": self.offset_phase,
            "activation_onset_after_angle_max_cycles": self.onset_after_angle_max,
            "activation_offset_after_angle_max_cycles": self.offset_after_angle_max,
            "activation_onset_lengthening_fraction": self.onset_lengthening_fraction,
            "activation_onset_phase_cycles": self.emg_phase,
            "angle_max_phase_cycles": self.angle_max_phase,
        }
        data: dict = {"timing_side": self.side_name}
        data |= {key: json_ready(value) for key, value in per_joint.items()}
        data["emg_wave_speed_bl_per_cycle"] = json_ready(self.emg_wave_speed_bl_per_cycle)
        data["curvature_wave_speed_bl_per_cycle"] = json_ready(
            self.curvature_wave_speed_bl_per_cycle
        )
        data["emg_to_curvature_wave_speed_ratio"] = json_ready(self.wave_speed_ratio)
        return data


def wrap_cycles(phase):
    """Phase(s) wrapped to (-0.5, 0.5] (cycles)."""
    return wrap_angle(2 * np.pi * np.asarray(phase, dtype=float)) / (2 * np.pi)


def circular_mean_cycles(phases: np.ndarray) -> np.ndarray:
    """Circular mean over the first axis of ``phases`` (cycles), NaN ignored, in
    (-0.5, 0.5]; NaN where a column holds no finite value."""
    angle = 2 * np.pi * np.asarray(phases, dtype=float)
    seen = np.isfinite(angle)
    sin = np.where(seen, np.sin(angle), 0.0).sum(axis=0)
    cos = np.where(seen, np.cos(angle), 0.0).sum(axis=0)
    return np.where(seen.any(axis=0), wrap_cycles(np.arctan2(sin, cos) / (2 * np.pi)), np.nan)


def body_wave(positions_bl: np.ndarray, phase: np.ndarray) -> tuple[np.ndarray, float]:
    """A wave's phase (cycles, one per joint, later = larger) unwrapped along the body from
    the first joint with a value, each joint within half a cycle of the one in front, and
    its speed (BL per cycle, positive from head to tail: `wave_speed` of the lags, at one
    cycle per second). Joints without a phase (NaN) are left out; the speed is NaN with
    fewer than two or when the wave does not travel."""
    positions = np.asarray(positions_bl, dtype=float)
    phase = np.asarray(phase, dtype=float)
    seen = np.isfinite(phase)
    unwrapped = np.full(phase.shape, np.nan)
    if not seen.any():
        return unwrapped, math.nan
    lags = phase_lags(-2 * np.pi * phase[seen])  # rad each joint fires after the one in front
    unwrapped[seen] = phase[seen][0] + np.concatenate([[0.0], np.cumsum(lags)]) / (2 * np.pi)
    speed = wave_speed(positions[seen], lags, 1.0) if seen.sum() >= 2 else math.nan
    return unwrapped, float(speed)


def _cycle_peaks(time: np.ndarray, signal: np.ndarray, starts: np.ndarray, period: float):
    """Instant (s) of each column's maximum in each cycle [start, start + period), (n_cycles,
    n): the largest sample, refined by a parabola through it and its neighbours where it is
    a local maximum of the whole series."""
    n_t = time.size
    cols = np.arange(signal.shape[1])
    out = np.full((starts.size, signal.shape[1]), np.nan)
    for c, t0 in enumerate(starts):
        index = np.flatnonzero((time >= t0 - 1e-9) & (time < t0 + period - 1e-9))
        k = index[np.argmax(signal[index], axis=0)]
        inner = (k > 0) & (k < n_t - 1)
        km, kp = np.clip(k - 1, 0, n_t - 1), np.clip(k + 1, 0, n_t - 1)
        y0, y1, y2 = signal[km, cols], signal[k, cols], signal[kp, cols]
        curvature = y0 - 2 * y1 + y2
        peak = inner & (y1 >= y0) & (y1 >= y2) & (curvature < 0)
        shift = np.where(peak, 0.5 * (y0 - y2) / np.where(peak, curvature, 1.0), 0.0)
        out[c] = time[k] + shift * 0.5 * (time[kp] - time[km])
    return out


def _burst_edges(time: np.ndarray, u: np.ndarray, threshold: float, starts, period):
    """Onset and offset instants (s) of each column's main burst in each cycle, (n_cycles,
    n): of the bursts that start in the cycle, the one with the highest peak. A burst is a
    run above ``threshold`` of the column's peak, and is measured from its own peak: its
    onset and offset are where ``u`` crosses ``threshold`` of that burst's peak, walking
    out from the peak, interpolated linearly between the samples (NaN where the record ends
    first). A run whose highest sample is the record's first or last was cut before its
    peak, has no peak of its own to measure from, and is left out. A small run before
    the main one (as an inverse's stimulation has) thus neither stands for the cycle nor
    moves its onset."""
    onset = np.full((starts.size, u.shape[1]), np.nan)
    offset = np.full_like(onset, np.nan)
    n_t = time.size
    for j in range(u.shape[1]):
        x = u[:, j]
        if not x.max() > 0:
            continue
        above = np.concatenate([[False], x > threshold * x.max(), [False]])
        change = np.flatnonzero(np.diff(above.astype(np.int8)))
        runs = []  # (onset, offset, peak) of each run
        for first, stop in zip(change[::2], change[1::2], strict=True):
            k = first + int(np.argmax(x[first:stop]))
            if k in (0, n_t - 1):
                continue  # cut by the record before its peak
            level = threshold * x[k]
            i = k
            while i > 0 and x[i - 1] > level:
                i -= 1
            m = k
            while m < n_t - 1 and x[m + 1] > level:
                m += 1
            on = np.nan if i == 0 else _crossing(time, x, i - 1, level)
            off = np.nan if m == n_t - 1 else _crossing(time, x, m, level)
            runs.append((on, off, x[k]))
        for c, t0 in enumerate(starts):
            inside = [r for r in runs if t0 <= r[0] < t0 + period]
            if inside:
                onset[c, j], offset[c, j], _ = max(inside, key=lambda r: r[2])
    return onset, offset


def _crossing(time: np.ndarray, x: np.ndarray, i: int, level: float) -> float:
    """The instant (s) where ``x`` passes ``level`` between samples ``i`` and ``i + 1``."""
    fraction = (level - x[i]) / (x[i + 1] - x[i])
    return float(time[i] + fraction * (time[i + 1] - time[i]))


def activation_timing(
    time: np.ndarray,
    muscle_length: np.ndarray,
    stimulation: np.ndarray,
    joint_angles: np.ndarray,
    positions_bl: np.ndarray,
    frequency: float,
    side: int = LEFT,
    threshold: float = 0.05,
) -> Timing:
    """Cycle-by-cycle timing of one side's muscles over the window, from ``time`` (T,) s,
    ``muscle_length`` (T, n, 2) m, the ``stimulation`` (T, n, 2) that drove them, the
    actuated ``joint_angles`` (T, n) rad and the joints' ``positions_bl`` (n,) BL, at
    ``frequency`` Hz. Cycles start at ``time[0]``. A burst is where the stimulation exceeds
    ``threshold`` of its peak. See `Timing` for the conventions."""
    time = np.asarray(time, dtype=float)
    period = 1.0 / frequency
    starts = np.arange(time[0], time[-1] - 0.5 * period + 1e-9, period)
    length = np.asarray(muscle_length, dtype=float)[:, :, side]
    away_from_muscle = (-1.0 if side == LEFT else 1.0) * np.asarray(joint_angles, dtype=float)
    longest = _cycle_peaks(time, length, starts, period)
    shortest = _cycle_peaks(time, -length, starts, period)
    angle_max = _cycle_peaks(time, away_from_muscle, starts, period)
    onset, offset = _burst_edges(
        time, np.asarray(stimulation, dtype=float)[:, :, side], threshold, starts, period
    )

    def after(event, reference):
        return circular_mean_cycles(frequency * (event - reference))

    def burst_after(reference):
        start = after(onset, reference)
        return start, start + np.mod(after(offset, reference) - start, 1.0)

    onset_long, offset_long = burst_after(longest)
    onset_bend, offset_bend = burst_after(angle_max)

    rate = np.gradient(length, time, axis=0)  # m/s, > 0 while the muscle lengthens
    lengthening = np.zeros(onset.shape, dtype=bool)
    for j in range(length.shape[1]):
        seen = np.isfinite(onset[:, j])
        lengthening[seen, j] = np.interp(onset[seen, j], time, rate[:, j]) > 0
    n_onsets = np.isfinite(onset).sum(axis=0)
    fraction = np.where(n_onsets > 0, lengthening.sum(axis=0) / np.maximum(n_onsets, 1), np.nan)

    positions = np.asarray(positions_bl, dtype=float)
    emg_phase, emg_speed = body_wave(positions, after(onset, starts[:, None]))
    bend_phase, bend_speed = body_wave(positions, after(angle_max, starts[:, None]))
    return Timing(
        side=side,
        cycle_start=starts,
        longest=longest,
        shortest=shortest,
        angle_max=angle_max,
        onset=onset,
        offset=offset,
        positions_bl=positions,
        onset_phase=onset_long,
        offset_phase=offset_long,
        shortest_phase=np.mod(after(shortest, longest), 1.0),
        onset_after_angle_max=onset_bend,
        offset_after_angle_max=offset_bend,
        onset_lengthening_fraction=fraction,
        emg_phase=emg_phase,
        angle_max_phase=bend_phase,
        emg_wave_speed_bl_per_cycle=emg_speed,
        curvature_wave_speed_bl_per_cycle=bend_speed,
    )


def target_from_trajectory(
    trajectory,
    frequency: float,
    *,
    transient: float = DEFAULT_TRANSIENT,
    set_index: int = 0,
    samples: int = 100,
    source: str = "a simulated swim",
) -> Target:
    """The kinematics of set ``set_index`` as a target: each whole cycle of its actuated
    joint angles over the window, interpolated linearly at the phases k/``samples``
    (phase = f t mod 1) and averaged over the cycles, as the waveform; the (max-min)/2
    amplitudes of that waveform and the sine-fit lags."""
    window = analysis_window(trajectory.time, frequency, transient)
    time = trajectory.time[window]
    angles = trajectory.actuated_angles[set_index, window]
    period = 1.0 / frequency
    grid = np.arange(samples) / samples
    n_cycles = round((time[-1] - time[0]) * frequency)
    cycles = []
    for c in range(n_cycles):
        inside = (time >= time[0] + c * period - 1e-9) & (time < time[0] + (c + 1) * period)
        if inside.sum() < 4:
            raise InputError(
                f"a cycle holds {inside.sum()} recorded instants; a waveform needs at least 4."
            )
        phase = np.mod(frequency * time[inside], 1.0)
        cycles.append(
            [np.interp(grid, phase, angles[inside, j], period=1.0) for j in range(angles.shape[1])]
        )
    wave = np.mean(cycles, axis=0).T
    lags = phase_lags(sine_fit(time, angles).phase)
    return Target(
        0.5 * (wave.max(axis=0) - wave.min(axis=0)),
        np.concatenate([[np.nan], lags]),
        np.nan,
        np.nan,
        frequency,
        source,
        wave,
    )


def lateral_point_indices(robot: Robot) -> np.ndarray:
    """Indices into ``Trajectory.points`` of the snout tip, the actuated joints and the tail
    tip (the thesis' points 0..9 on the salamander robot)."""
    n_points = robot.n_joints + 2 + (len(robot.tail.segments) if robot.tail else 0)
    return np.concatenate([np.arange(robot.n_joints + 1), [n_points - 1]])


def limit_warnings(
    stop_time_s: np.ndarray,
    shortest_muscle_length_m: np.ndarray,
    over_v_max_share: np.ndarray | None = None,
) -> list[str]:
    """One sentence per kind of limit a swim met: joints beyond their mechanical stop
    (``stop_time_s`` per joint, the actuated joints first, then the tail's), muscles
    whose length reached zero or less (``shortest_muscle_length_m``, (n_actuated, 2); NaN
    without muscles), and muscles that shortened faster than their v_max for at least
    `OVER_V_MAX_SHARE` of the window (``over_v_max_share``, (n_actuated, 2), where known);
    empty when it met none."""
    stop_time_s = np.asarray(stop_time_s, dtype=float)
    shortest = np.asarray(shortest_muscle_length_m, dtype=float)
    na = shortest.shape[0]

    def joint(j: int) -> str:
        return f"{j + 1}" if j < na else f"tail {j + 1 - na}"

    notes = []
    on_stop = np.flatnonzero(stop_time_s > 0)
    if on_stop.size:
        worst = int(on_stop[np.argmax(stop_time_s[on_stop])])
        notes.append(
            f"{on_stop.size} joint(s) reached their mechanical stop "
            f"({', '.join(joint(j) for j in on_stop)}); joint {joint(worst)} spent "
            f"{stop_time_s[worst]:.3g} s beyond it."
        )
    collapsed = np.argwhere(shortest <= 0.0)
    if collapsed.size:
        names = ", ".join(f"{('left', 'right')[s]} {j + 1}" for j, s in collapsed)
        notes.append(
            f"{len(collapsed)} muscle(s) reached a length of zero or less and went slack "
            f"({names}): r tan(theta/2) exceeded the rest length d."
        )
    if over_v_max_share is not None:
        share = np.nan_to_num(np.asarray(over_v_max_share, dtype=float))
        fast = np.argwhere(share >= OVER_V_MAX_SHARE)
        if fast.size:
            names = ", ".join(
                f"{('left', 'right')[s]} {j + 1} {100 * share[j, s]:.0f} %" for j, s in fast
            )
            notes.append(
                f"{len(fast)} muscle(s) shortened faster than their v_max for part of the "
                f"window ({names}): there they give no active force."
            )
    return notes


@dataclass(frozen=True)
class SwimAnalysis:
    """Swimming metrics of one parameter set over the analysis window; units in the names.

    Per joint (n_actuated): ``amplitude_rad`` ((max-min)/2), ``amplitude_sinefit_rad``,
    ``frequency_hz``; per joint from the second: ``phase_lag_rad``, ``phase_lag_cycles``;
    per lateral point (snout tip, joints, tail tip): ``lateral_displacement_bl``.
    ``speed_bl_per_s`` U, ``wave_speed_bl_per_s`` V, ``efficiency`` U/V (the slip ratio),
    ``froude_efficiency`` (elongated-body theory), ``error`` (MODEL.md section 6, NaN
    without a target), per muscle (n, 2) ``working_zone`` min and max of l/l_opt
    (``l_over_l_opt_min``/``max``; with a tendon the fibre's length over its optimum), per
    joint ``energy_j`` and ``mean_power_w`` (both muscles' metabolic energy: the
    contractile elements only) and ``tendon_energy_j`` (the elastic energy both tendons
    stored over the window, and gave back: the sum of the rises of what they hold; zero
    for rigid tendons), and the activation ``timing`` (`Timing`: the stimulation against
    the muscle-tendon unit's length and bending, the EMG and curvature waves). Over the
    whole run, not only the window: ``stop_time_s`` per joint (tail joints included) beyond
    its mechanical stop, and ``shortest_muscle_length_m`` (n, 2), not positive where a
    muscle's geometry collapsed (NaN without muscles); ``over_v_max_share`` (n, 2) the
    share of the window's instants at which a muscle (its fibre) shortened faster than its
    v_max = 2 l_opt/s and so gave no active force (NaN without recorded muscles).
    """

    window_start_s: float
    window_end_s: float
    n_cycles: int
    frequency_hz: np.ndarray
    amplitude_rad: np.ndarray
    amplitude_sinefit_rad: np.ndarray
    phase_lag_rad: np.ndarray
    phase_lag_cycles: np.ndarray
    lateral_displacement_bl: np.ndarray
    distance_bl: float
    speed_bl_per_s: float
    wave_speed_bl_per_s: float
    efficiency: float
    froude_efficiency: float
    error: float
    l_over_l_opt_min: np.ndarray
    l_over_l_opt_max: np.ndarray
    energy_j: np.ndarray
    mean_power_w: np.ndarray
    tendon_energy_j: np.ndarray
    direction: np.ndarray
    stop_time_s: np.ndarray
    shortest_muscle_length_m: np.ndarray
    over_v_max_share: np.ndarray
    timing: Timing | None = field(default=None, repr=False)

    def limit_warnings(self) -> list[str]:
        """`limit_warnings` of this swim."""
        return limit_warnings(
            self.stop_time_s, self.shortest_muscle_length_m, self.over_v_max_share
        )

    def metrics(self) -> dict:
        """The JSON-ready summary (`metrics.json`): numbers and lists, NaN as null."""
        names = (
            "frequency_hz amplitude_rad amplitude_sinefit_rad phase_lag_rad "
            "phase_lag_cycles lateral_displacement_bl distance_bl speed_bl_per_s "
            "wave_speed_bl_per_s efficiency froude_efficiency error l_over_l_opt_min "
            "l_over_l_opt_max energy_j mean_power_w tendon_energy_j stop_time_s "
            "shortest_muscle_length_m over_v_max_share"
        ).split()
        data = {"window_s": [self.window_start_s, self.window_end_s], "n_cycles": self.n_cycles}
        data |= {name: json_ready(getattr(self, name)) for name in names}
        data["limit_warnings"] = self.limit_warnings()
        if self.timing is not None:
            data |= self.timing.metrics()
        return data


def json_ready(value):
    """Nested lists of floats with None where a value is not finite."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr) if np.isfinite(arr) else None
    return [json_ready(v) for v in arr]


@dataclass(frozen=True)
class BatchAnalysis:
    """The analysis of every set of a trajectory: ``analyses[i]`` is set i's
    `SwimAnalysis`, None where the set did not stay finite."""

    analyses: tuple[SwimAnalysis | None, ...]

    def __len__(self) -> int:
        return len(self.analyses)

    def __getitem__(self, set_index: int) -> SwimAnalysis:
        n = len(self.analyses)
        if not -n <= set_index < n:
            raise InputError(f"set {set_index} is outside the {n} sets (0..{n - 1}).")
        found = self.analyses[set_index]
        if found is None:
            raise InputError(f"set {set_index} did not stay finite; there is nothing to analyse.")
        return found

    def table(self):
        """One row per set (`pandas.DataFrame`): whether it stayed finite, the error, U, V,
        U/V, Froude efficiency, distance, the longest time a joint spent on its stop, the
        shortest muscle length, and the amplitudes and lags per joint."""
        import pandas as pd

        rows = []
        for a in self.analyses:
            row: dict = {"ok": a is not None}
            if a is not None:
                row |= {
                    "error": a.error,
                    "speed_bl_per_s": a.speed_bl_per_s,
                    "wave_speed_bl_per_s": a.wave_speed_bl_per_s,
                    "efficiency": a.efficiency,
                    "froude_efficiency": a.froude_efficiency,
                    "distance_bl": a.distance_bl,
                    "max_stop_time_s": float(a.stop_time_s.max(initial=0.0)),
                    "shortest_muscle_length_m": float(np.min(a.shortest_muscle_length_m)),
                }
                row |= {f"amplitude_{j + 1}_rad": v for j, v in enumerate(a.amplitude_rad)}
                row |= {f"phase_lag_{j + 2}_rad": v for j, v in enumerate(a.phase_lag_rad)}
            rows.append(row)
        frame = pd.DataFrame(rows)
        frame.index.name = "set"
        return frame


def analyse(
    trajectory,
    *,
    target: Target | None = None,
    transient: float = DEFAULT_TRANSIENT,
    frequency: float | None = None,
) -> BatchAnalysis:
    """Analyse every set of ``trajectory`` (a `salamuscle.Trajectory`): its robot, muscle
    parameters and the stimulation that drove it come with it; ``target`` gives the error
    (`trajectory_error`); ``frequency`` (Hz) is needed only where the trajectory has none
    (a recorded EMG)."""
    f = swimming_frequency(trajectory, frequency)
    error = (
        np.full(trajectory.n_sets, math.nan)
        if target is None
        else trajectory_error(trajectory, target, transient, f)
    )
    return BatchAnalysis(
        tuple(
            _analyse_set(trajectory, p, f, float(error[p]), transient) if trajectory.ok[p] else None
            for p in range(trajectory.n_sets)
        )
    )


def _analyse_set(trajectory, p: int, frequency: float, error: float, transient: float):
    window = analysis_window(trajectory.time, frequency, transient)
    time = trajectory.time[window]
    robot = trajectory.robot
    na = robot.n_joints
    bl = robot.reference_length
    angles = trajectory.joint_angles[p, window, :na]
    amplitude = 0.5 * (angles.max(axis=0) - angles.min(axis=0))
    fit = sine_fit(time, angles)
    lags = phase_lags(fit.phase)

    frame, direction = swimming_frame(trajectory.points[p, window])
    duration = time[-1] - time[0]
    centroid_x = frame[:, :, 0].mean(axis=1)
    distance = centroid_x[-1] - centroid_x[0]
    speed = distance / duration
    wave = wave_speed(robot.joint_positions_bl, lags, frequency)
    froude = froude_efficiency(time, frame[:, -1], frame[:, -2], speed)
    lateral = lateral_displacement(frame[:, lateral_point_indices(robot)]) / bl

    lo = hi = shortest = over_v_max = np.full((na, 2), np.nan)
    energy = power = tendon = np.full(na, np.nan)
    timing = None
    if trajectory.inputs.mode == "muscle":
        shortest = trajectory.shortest_muscle_length[p]
    if trajectory.muscle_length.shape[1] == trajectory.time.size:
        fibre = trajectory.muscle_length[p, window]
        optimum = trajectory.params.fibre_optimum[p][:, None]
        norm = fibre / optimum
        lo, hi = norm.min(axis=0), norm.max(axis=0)
        v_max = V_MAX_PER_L_OPT * optimum
        over_v_max = (trajectory.muscle_velocity[p, window] >= v_max).mean(axis=0)
        rate = trajectory.energy_rate[p, window].sum(axis=2)
        energy = np.trapezoid(rate, time, axis=0)
        power = energy / duration
        one = trajectory.select(p)
        stored = one.tendon_energy[0, window]
        tendon = np.clip(np.diff(stored, axis=0), 0.0, None).sum(axis=(0, 2))
        if trajectory.inputs.mode == "muscle":
            timing = activation_timing(
                time,
                one.unit_length[0, window],
                trajectory.stimulation[p, window],
                angles,
                robot.joint_positions_bl,
                frequency,
            )
    return SwimAnalysis(
        window_start_s=float(time[0]),
        window_end_s=float(time[-1]),
        n_cycles=round(duration * frequency),
        frequency_hz=fit.frequency,
        amplitude_rad=amplitude,
        amplitude_sinefit_rad=fit.amplitude,
        phase_lag_rad=lags,
        phase_lag_cycles=lags / (2 * np.pi),
        lateral_displacement_bl=lateral,
        distance_bl=float(distance / bl),
        speed_bl_per_s=float(speed / bl),
        wave_speed_bl_per_s=float(wave),
        efficiency=float(speed / bl / wave) if wave == wave else math.nan,
        froude_efficiency=froude,
        error=error,
        l_over_l_opt_min=lo,
        l_over_l_opt_max=hi,
        energy_j=energy,
        mean_power_w=power,
        tendon_energy_j=tendon,
        direction=direction,
        stop_time_s=trajectory.stop_time[p].copy(),
        shortest_muscle_length_m=shortest,
        over_v_max_share=over_v_max,
        timing=timing,
    )
