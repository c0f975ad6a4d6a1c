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

from salamuscle import protocol, validation
from salamuscle.emg import LEFT
from salamuscle.errors import InputError
from salamuscle.morphology import Robot
from salamuscle.target import Target

DEFAULT_TRANSIENT = protocol.TRANSIENT  # s; the thesis measures its error from 5 s on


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
    analysis window, (P,); infinite for a set that did not stay finite. The one place the
    error of a simulated swim is computed: the fitting objective, `analyse` and so the
    swim's metrics all call it. ``frequency`` (Hz) defaults to the trajectory's."""
    f = swimming_frequency(trajectory, frequency)
    window = analysis_window(trajectory.time, f, transient)
    angles = trajectory.actuated_angles[:, window]
    error = kinematic_error(angles, trajectory.time[window], target, f)
    return np.where(trajectory.ok, error, np.inf)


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
    """Activation against body curvature, per joint, one side (the data of a D'Aout-style
    diagram). Event times (s) per cycle, arrays (n_cycles, n_joints): when the muscle is
    longest (``longest``, the joint bent away from it) and shortest, and when its
    stimulation starts and ends; NaN where a cycle lacks the event. ``onset_phase`` and
    ``offset_phase`` (cycles, per joint): circular mean of onset and offset after the
    muscle's longest instant, the lag D'Aout and Aerts report."""

    side: int
    cycle_start: np.ndarray
    longest: np.ndarray
    shortest: np.ndarray
    onset: np.ndarray
    offset: np.ndarray
    onset_phase: np.ndarray
    offset_phase: np.ndarray


def activation_timing(
    time: np.ndarray,
    muscle_length: np.ndarray,
    stimulation: np.ndarray,
    frequency: float,
    side: int = LEFT,
    threshold: float = 0.05,
) -> Timing:
    """Cycle-by-cycle timing of one side's muscles, from ``time`` (T,) s, ``muscle_length``
    (T, n, 2) m and ``stimulation`` (T, n, 2) over the window. A burst is where the
    stimulation exceeds ``threshold`` of its peak."""
    period = 1.0 / frequency
    starts = np.arange(time[0], time[-1] - 0.5 * period + 1e-9, period)
    n = muscle_length.shape[1]
    events = {k: np.full((starts.size, n), np.nan) for k in ("lo", "sh", "on", "off")}
    length = muscle_length[:, :, side]
    u = stimulation[:, :, side]
    for c, t0 in enumerate(starts):
        inside = (time >= t0 - 1e-9) & (time < t0 + period - 1e-9)
        tc = time[inside]
        events["lo"][c] = tc[np.argmax(length[inside], axis=0)]
        events["sh"][c] = tc[np.argmin(length[inside], axis=0)]
    peak = u.max(axis=0)
    for j in range(n):
        if not peak[j] > 0:
            continue
        on = u[:, j] > threshold * peak[j]
        rises = time[1:][on[1:] & ~on[:-1]]
        falls = time[1:][~on[1:] & on[:-1]]
        for c, t0 in enumerate(starts):
            for key, instants in (("on", rises), ("off", falls)):
                found = instants[(instants >= t0) & (instants < t0 + period)]
                if found.size:
                    events[key][c, j] = found[0]

    def circular_mean_after(event):
        angle = 2 * np.pi * (event - events["lo"]) / period
        seen = np.isfinite(angle)
        sin = np.where(seen, np.sin(angle), 0.0).sum(axis=0)
        cos = np.where(seen, np.cos(angle), 0.0).sum(axis=0)
        mean = np.mod(np.arctan2(sin, cos) / (2 * np.pi), 1.0)
        return np.where(seen.any(axis=0), mean, np.nan)

    return Timing(
        side,
        starts,
        events["lo"],
        events["sh"],
        events["on"],
        events["off"],
        circular_mean_after(events["on"]),
        circular_mean_after(events["off"]),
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


def limit_warnings(stop_time_s: np.ndarray, shortest_muscle_length_m: np.ndarray) -> list[str]:
    """One sentence per kind of limit a swim met: joints beyond their mechanical stop
    (``stop_time_s`` per joint, the actuated joints first, then the tail's) and muscles
    whose length reached zero or less (``shortest_muscle_length_m``, (n_actuated, 2); NaN
    without muscles); empty when it met none."""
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
    (``l_over_l_opt_min``/``max``), per joint ``energy_j`` and ``mean_power_w`` (both
    muscles), and the activation ``timing``. Over the whole run, not only the window:
    ``stop_time_s`` per joint (tail joints included) beyond its mechanical stop, and
    ``shortest_muscle_length_m`` (n, 2), not positive where a muscle's geometry collapsed
    (NaN without muscles).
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
    direction: np.ndarray
    stop_time_s: np.ndarray
    shortest_muscle_length_m: np.ndarray
    timing: Timing | None = field(default=None, repr=False)

    def limit_warnings(self) -> list[str]:
        """`limit_warnings` of this swim."""
        return limit_warnings(self.stop_time_s, self.shortest_muscle_length_m)

    def metrics(self) -> dict:
        """The JSON-ready summary (`metrics.json`): numbers and lists, NaN as null."""
        names = (
            "frequency_hz amplitude_rad amplitude_sinefit_rad phase_lag_rad "
            "phase_lag_cycles lateral_displacement_bl distance_bl speed_bl_per_s "
            "wave_speed_bl_per_s efficiency froude_efficiency error l_over_l_opt_min "
            "l_over_l_opt_max energy_j mean_power_w stop_time_s shortest_muscle_length_m"
        ).split()
        data = {"window_s": [self.window_start_s, self.window_end_s], "n_cycles": self.n_cycles}
        data |= {name: json_ready(getattr(self, name)) for name in names}
        data["limit_warnings"] = self.limit_warnings()
        if self.timing is not None:
            data["activation_onset_after_longest_cycles"] = json_ready(self.timing.onset_phase)
            data["activation_offset_after_longest_cycles"] = json_ready(self.timing.offset_phase)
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

    lo = hi = shortest = np.full((na, 2), np.nan)
    energy = power = np.full(na, np.nan)
    timing = None
    if trajectory.inputs.mode == "muscle":
        shortest = trajectory.shortest_muscle_length[p]
    if trajectory.muscle_length.shape[1] == trajectory.time.size:
        length = trajectory.muscle_length[p, window]
        norm = length / trajectory.params.l_opt[p][:, None]
        lo, hi = norm.min(axis=0), norm.max(axis=0)
        rate = trajectory.energy_rate[p, window].sum(axis=2)
        energy = np.trapezoid(rate, time, axis=0)
        power = energy / duration
        if trajectory.inputs.mode == "muscle":
            timing = activation_timing(time, length, trajectory.stimulation[p, window], frequency)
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
        direction=direction,
        stop_time_s=trajectory.stop_time[p].copy(),
        shortest_muscle_length_m=shortest,
        timing=timing,
    )
