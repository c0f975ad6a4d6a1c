"""The fitness of a whole swarm (MODEL.md section 6): one engine call simulates every
particle; the thesis' fitness is 1/error, its first attempt distance/(error x energy)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from salamuscle import analysis
from salamuscle.analysis import json_ready
from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.fitting import defaults
from salamuscle.fitting.spaces import ParameterSpace
from salamuscle.fitting.timing_objective import (
    TimingReference,
    published_reference,
    timing_distance,
)
from salamuscle.io.cpg_file import cpg_from_table
from salamuscle.model.cpg import CPG, DriveMapping
from salamuscle.model.emg import DEFAULT_EMG_WAVE_SPEED, ReconstructedEMG, check_emg_wave_speed
from salamuscle.model.joint import check_moment_arm, muscle_lengths
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import Target, target_for_robot
from salamuscle.model.water import Water, link_hydrodynamics
from salamuscle.simulate import default_step, simulate

FITNESS = ("inverse-error", "distance-per-error-energy")


@dataclass(frozen=True)
class Evaluation:
    """Per particle (P,): ``fitness`` (higher is better, 0 for a set that blew up),
    ``error`` (MODEL.md section 6; inf for a blown-up set), ``distance_bl`` over the
    window and ``energy_j``, the metabolic energy of all muscles over the run (NaN when the
    fitness does not need it); over the whole run, ``stop_time_s`` (P, n_joints_all), each
    joint's time beyond its mechanical stop, and ``shortest_muscle_length_m``
    (P, n_actuated, 2), not positive where a muscle's geometry collapsed; the
    ``timing_distance`` (cycles, `salamuscle.fitting.timing_objective`) of its onsets from
    the reference, NaN when the fitness has no timing term. Scored at several frequencies
    (`Objective.frequencies`), the error, distance, energy and timing distance are the means
    over them, the stop time the longest, the muscle length the shortest, and
    ``error_at`` (P, K) holds the error at each; None where the evaluation was made by
    hand."""

    fitness: np.ndarray
    error: np.ndarray
    distance_bl: np.ndarray
    energy_j: np.ndarray
    stop_time_s: np.ndarray
    shortest_muscle_length_m: np.ndarray
    timing_distance: np.ndarray
    error_at: np.ndarray | None = None

    def summary(self, index: int, frequencies: tuple[float, ...] = ()) -> dict:
        """Particle ``index``'s error and limits, JSON-ready (the run store keeps the best
        one's); a non-finite error is None. With the ``frequencies`` it was scored at, its
        error at each, ``error_at_hz`` (keys the frequencies in Hz)."""
        summary = {
            "error": json_ready(self.error[index]),
            "timing_distance": json_ready(self.timing_distance[index]),
            "stop_time_s": json_ready(self.stop_time_s[index]),
            "shortest_muscle_length_m": json_ready(self.shortest_muscle_length_m[index]),
        }
        if frequencies and self.error_at is not None:
            at = self.error_at[index]
            summary["error_at_hz"] = {
                f"{f:g}": json_ready(e) for f, e in zip(frequencies, at, strict=True)
            }
        return summary


@dataclass(frozen=True)
class Objective:
    """What a particle is scored on: ``robot`` swimming ``duration`` s on the reconstructed
    EMG at the space's frequency, its wave travelling ``emg_wave_speed`` BL per cycle from
    head to tail, steps of ``dt`` s with ``integrator``, measured after ``transient`` s
    against ``target``. ``limit_penalty`` (default 0, the thesis' protocol)
    adds to a particle's error ``limit_penalty`` times (the longest fraction of the run a
    joint spent beyond its stop, plus 1 if a muscle's length reached zero).
    ``frequencies`` (Hz; a CPG space, whose drive then sets each) swims every set at each
    of them, its time lag keeping its phase (the share of a period it spans at the space's
    frequency), and scores the mean of their errors; () scores it at the space's
    frequency."""

    robot: Robot
    space: ParameterSpace
    target: Target
    duration: float = analysis.DEFAULT_DURATION
    transient: float = analysis.DEFAULT_TRANSIENT
    dt: float | None = defaults.SEARCH_DT  # None: the robot's swim step
    integrator: str = defaults.SEARCH_INTEGRATOR
    fitness: str = "inverse-error"
    water: Water = field(default_factory=Water)
    w: float | None = None  # force-length width; None: the robot's rescaled w
    limit_penalty: float = defaults.LIMIT_PENALTY
    moment_arm: str = "thesis"  # `salamuscle.model.joint.moment_arm`
    emg_wave_speed: float = DEFAULT_EMG_WAVE_SPEED  # BL per cycle, `salamuscle.model.emg`
    timing_weight: float = 0.0
    timing_reference: TimingReference | None = None
    motor_armature: float = 0.0  # kg*m^2 at each actuated joint: the robot's motors
    frequencies: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        self._check_frequencies()
        if self.fitness not in FITNESS:
            raise InputError(f"fitness must be one of {', '.join(FITNESS)}, got {self.fitness!r}.")
        validation.at_least("limit_penalty", self.limit_penalty, 0.0)
        validation.at_least("timing_weight", self.timing_weight, 0.0)
        validation.at_least("motor armature", self.motor_armature, 0.0, " kg*m^2")
        if self.timing_weight > 0 and self.timing_reference is None:
            object.__setattr__(self, "timing_reference", published_reference())
        check_moment_arm(self.moment_arm)
        check_emg_wave_speed(self.emg_wave_speed)
        link_hydrodynamics(self.robot, self.water)  # refused here, not at the first swarm
        if self.dt is None:
            object.__setattr__(self, "dt", default_step(self.robot))
        validation.positive("duration", self.duration, " s")
        validation.at_least("transient", self.transient, 0.0, " s")
        slowest = min(self.frequencies or (self.space.beat_range[0],))
        if self.duration - self.transient < 1.0 / slowest - 1e-9:
            raise InputError(
                f"the duration ({self.duration:g} s) must exceed the {self.transient:g} s "
                f"transient by at least one cycle ({1 / slowest:g} s at {slowest:g} Hz, "
                "the slowest a set is swum at)."
            )
        if self.space.n_joints != self.robot.n_joints:
            raise InputError(
                f"the space is for {self.space.n_joints} joints, the robot has "
                f"{self.robot.n_joints}."
            )
        if self.space.tendon_ratio is not None and self.integrator == "extrapolated":
            raise InputError(
                f"space {self.space.name!r} opens tendons, which need integrator 'bdf2' or "
                "'euler', not 'extrapolated'."
            )
        # The salamander's 8-joint target is carried to other robots here and in
        # `salamuscle.swim.prepare_swim` by the one rule, so fit and swim score one error.
        object.__setattr__(self, "target", target_for_robot(self.robot, self.target))

    def _check_frequencies(self) -> None:
        freqs = tuple(
            float(validation.positive("a scored frequency", f, " Hz")) for f in self.frequencies
        )
        object.__setattr__(self, "frequencies", freqs)
        if not freqs:
            return
        where = f"space {self.space.name!r}"
        if self.space.cpg is None:
            raise InputError(
                f"scoring at several frequencies needs a CPG space, whose drive sets each "
                f"frequency; {where} drives the muscles with the reconstructed EMG (use "
                "+cpg or a space file's [cpg] table)."
            )
        if "drive" in self.space.cpg:
            raise InputError(
                f"{where} opens the CPG's drive, which each scored frequency sets: open the "
                "burst law (amplitude_slope, amplitude_offset) instead."
            )
        if len(set(freqs)) != len(freqs):
            raise InputError(f"the scored frequencies must differ, got {list(freqs)}.")
        for f in freqs:  # each must have a drive
            DriveMapping().drive_for(f)

    @property
    def frequency(self) -> float:
        return self.space.frequency

    def cpgs(self, tables: list[dict], frequencies: np.ndarray | None = None) -> list[CPG]:
        """The CPGs of a CPG space's sets, from their tables (`ParameterSpace.cpg_tables`),
        as a CPG file with those keys builds them, each at its ``frequencies`` (Hz; None:
        the space's frequency) unless its table opens the drive."""
        where = f"space {self.space.name!r}"
        at = np.full(len(tables), self.frequency) if frequencies is None else frequencies
        return [
            cpg_from_table(t, self.robot, float(f), self.emg_wave_speed, where)
            for t, f in zip(tables, at, strict=True)
        ]

    def simulate(
        self,
        params: MuscleParameters,
        cpg_tables: list[dict] | None = None,
        frequencies: np.ndarray | None = None,
        **options,
    ):
        """The trajectory every evaluation rests on: the reconstructed EMG, or each set's CPG
        of ``cpg_tables`` at its ``frequencies`` (Hz, see `cpgs`; options pass to
        `simulate`)."""
        emg = ReconstructedEMG.for_robot(self.robot, self.emg_wave_speed, frequency=self.frequency)
        drive = emg if cpg_tables is None else self.cpgs(cpg_tables, frequencies)
        settings = {
            "dt": self.dt,
            "integrator": self.integrator,
            "water": self.water,
            "record_muscles": False,
            "record_torques": False,
            "w": self.w,
            "moment_arm": self.moment_arm,
            "motor_armature": self.motor_armature,
            "energy_model": "umberger2010" if self.fitness != "inverse-error" else None,
        } | options
        return simulate(self.robot, params, drive, self.duration, **settings)

    def evaluate(self, unit: np.ndarray) -> Evaluation:
        """Score the unit-box points (P, D) in one engine call."""
        return self.score(self.swim_points(unit))

    def swim_points(self, unit: np.ndarray, **options):
        """The trajectory of the unit-box points (P, D) that `evaluate` scores: one set each,
        or at K `frequencies` K P sets, frequency by frequency (options pass to
        `simulate`, e.g. ``record_muscles``)."""
        params, tables = self.space.decode(unit), self.space.cpg_tables(unit)
        if not self.frequencies:
            return self.simulate(params, tables, **options)
        every = np.tile(np.arange(params.n_sets), len(self.frequencies))
        at = np.repeat(self.frequencies, params.n_sets)
        # the lag keeps its phase, the share of a period it spans at the space's frequency
        lag = params.time_lag[every] * self.frequency / at
        tiled = replace(params.select(every), time_lag=lag)
        return self.simulate(tiled, [tables[i] for i in every], at, **options)

    def score(self, traj) -> Evaluation:
        """The evaluation of a simulated batch: of its sets, or, scored at K `frequencies`,
        of each of its P = sets / K particles over its K swims (frequency by frequency)."""
        if traj.oscillators is None:
            error = analysis.trajectory_error(traj, self.target, self.transient, self.frequency)
        else:  # each set's CPG beats at its own frequency, and a swim is scored there
            error = np.array([self._cpg_error(traj, p) for p in range(traj.n_sets)])
        distance = np.where(traj.ok, self._distance(traj) / self.robot.reference_length, 0.0)
        timing = np.full(error.shape, np.nan)
        if self.timing_weight > 0:
            timing = timing_distance(
                self.onsets(traj), self.robot.joint_positions_bl, self.timing_reference
            )
        energy = np.full(error.shape, np.nan)
        if self.fitness != "inverse-error":
            energy = traj.energy.sum(axis=(1, 2))
        k = max(len(self.frequencies), 1)

        def rows(values: np.ndarray) -> np.ndarray:  # (K, P, ...): one row per frequency
            return np.asarray(values).reshape(k, -1, *np.shape(values)[1:])

        error_at = rows(error).T
        error, distance = rows(error).mean(axis=0), rows(distance).mean(axis=0)
        timing, energy = rows(timing).mean(axis=0), rows(energy).mean(axis=0)
        stop_time = rows(traj.stop_time).max(axis=0)
        shortest = rows(traj.shortest_muscle_length).min(axis=0)
        swam = rows(traj.ok & ~traj.rang).all(axis=0)
        penalised = np.maximum(error, 1e-12)  # a perfect match scores high, not infinite
        if self.limit_penalty > 0:
            on_stop = stop_time.max(axis=1) / self.duration
            collapsed = (shortest <= 0).any(axis=(1, 2))
            penalised = penalised + self.limit_penalty * (on_stop + collapsed)
        if self.timing_weight > 0:
            penalised = penalised + self.timing_weight * timing
        if self.fitness == "inverse-error":
            fitness = 1.0 / penalised
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                fitness = distance / (penalised * energy)
        fitness = np.where(swam & np.isfinite(fitness), fitness, 0.0)
        return Evaluation(fitness, error, distance, energy, stop_time, shortest, timing, error_at)

    def _distance(self, traj) -> np.ndarray:
        """Each set's centroid travel (m) over the last whole cycles after the transient:
        cycles of the EMG, or of the frequency a set's CPG beat at where it beat."""
        if traj.oscillators is None:
            window = analysis.analysis_window(traj.time, self.frequency, self.transient)
            centroid = traj.points[:, window].mean(axis=2)
            return np.linalg.norm(centroid[:, -1] - centroid[:, 0], axis=-1)
        out = np.zeros(traj.n_sets)
        for p, beat in enumerate(traj.oscillator_frequency):
            f = float(beat) if np.isfinite(beat) and beat > 0 else self.frequency
            window = analysis.analysis_window(traj.time, f, self.transient)
            centroid = traj.points[p, window].mean(axis=1)
            out[p] = np.linalg.norm(centroid[-1] - centroid[0])
        return out

    def _cpg_error(self, traj, p: int) -> float:
        beat = traj.oscillator_frequency[p]
        if not (np.isfinite(beat) and beat > 0 and traj.ok[p]):
            return np.inf
        one = traj.select(p)
        return float(analysis.trajectory_error(one, self.target, self.transient, beat)[0])

    @staticmethod
    def _stimulation(traj, p: int, window: np.ndarray, time: np.ndarray) -> np.ndarray:
        """Set ``p``'s stimulation over ``window`` (T, n, 2): the EMG at t - its lag, or its
        CPG's bursts at the recorded phases and amplitudes, delayed as the engine delays
        them (2 pi nu lag)."""
        lag = traj.params.time_lag[p]
        if traj.oscillators is None:
            return traj.inputs.stimulation.at(time - lag)
        cpg = (
            traj.inputs.stimulation[p]
            if isinstance(traj.inputs.stimulation, tuple)
            else (traj.inputs.stimulation)
        )
        osc = traj.oscillators[p, window]
        offset = cpg.node_table()[:, 0] * lag
        return cpg.stimulation(osc[:, :, 0] - offset, osc[:, :, 1])

    def onsets(self, traj) -> np.ndarray:
        """Each set's left-muscle onsets after the unit's longest length (cycles, (P, n);
        NaN where none, or for a set that failed), as a swim measures them
        (`salamuscle.analysis.activation_timing` over the window, the unit lengths from
        the joint geometry and the EMG its set was driven by)."""
        params, n = traj.params, self.robot.n_joints
        rest = self.robot.segment_lengths[:n]
        out = np.full((traj.ok.size, n), np.nan)
        beats = traj.oscillator_frequency
        for p in np.flatnonzero(traj.ok & ~traj.rang):
            # a CPG's set is measured at the frequency it beat at, as its swim is
            f = self.frequency if beats is None else float(beats[p])
            window = analysis.analysis_window(traj.time, f, self.transient)
            time = traj.time[window]
            theta = traj.actuated_angles[p, window]
            left, right = muscle_lengths(theta, rest, params.r[p])
            u = self._stimulation(traj, p, window, time)
            timing = analysis.activation_timing(
                time, np.stack([left, right], axis=-1), u, theta, self.robot.joint_positions_bl, f
            )
            out[p] = timing.onset_phase
        return out
