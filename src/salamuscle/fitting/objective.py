"""The fitness of a whole swarm (MODEL.md section 6): one engine call simulates every
particle; the thesis' fitness is 1/error, its first attempt distance/(error x energy)."""

from __future__ import annotations

from dataclasses import dataclass, field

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
from salamuscle.model.cpg import CPG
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
    the reference, NaN when the fitness has no timing term."""

    fitness: np.ndarray
    error: np.ndarray
    distance_bl: np.ndarray
    energy_j: np.ndarray
    stop_time_s: np.ndarray
    shortest_muscle_length_m: np.ndarray
    timing_distance: np.ndarray

    def summary(self, index: int) -> dict:
        """Particle ``index``'s error and limits, JSON-ready (the run store keeps the best
        one's); a non-finite error is None."""
        return {
            "error": json_ready(self.error[index]),
            "timing_distance": json_ready(self.timing_distance[index]),
            "stop_time_s": json_ready(self.stop_time_s[index]),
            "shortest_muscle_length_m": json_ready(self.shortest_muscle_length_m[index]),
        }


@dataclass(frozen=True)
class Objective:
    """What a particle is scored on: ``robot`` swimming ``duration`` s on the reconstructed
    EMG at the space's frequency, its wave travelling ``emg_wave_speed`` BL per cycle from
    head to tail, steps of ``dt`` s with ``integrator``, measured after ``transient`` s
    against ``target``. ``limit_penalty`` (default 0, the thesis' protocol)
    adds to a particle's error ``limit_penalty`` times (the longest fraction of the run a
    joint spent beyond its stop, plus 1 if a muscle's length reached zero)."""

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

    def __post_init__(self) -> None:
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
        if self.duration - self.transient < 1.0 / self.frequency - 1e-9:
            raise InputError(
                f"the duration ({self.duration:g} s) must exceed the {self.transient:g} s "
                f"transient by at least one cycle ({1 / self.frequency:g} s)."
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

    @property
    def frequency(self) -> float:
        return self.space.frequency

    def cpgs(self, tables: list[dict]) -> list[CPG]:
        """The CPGs of a CPG space's sets, from their tables (`ParameterSpace.cpg_tables`),
        as a CPG file with those keys builds them."""
        where = f"space {self.space.name!r}"
        return [
            cpg_from_table(t, self.robot, self.frequency, self.emg_wave_speed, where)
            for t in tables
        ]

    def simulate(self, params: MuscleParameters, cpg_tables: list[dict] | None = None, **options):
        """The trajectory every evaluation rests on: the reconstructed EMG, or each set's CPG
        of ``cpg_tables`` (options pass to `simulate`)."""
        emg = ReconstructedEMG.for_robot(self.robot, self.emg_wave_speed, frequency=self.frequency)
        drive = emg if cpg_tables is None else self.cpgs(cpg_tables)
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
        traj = self.simulate(self.space.decode(unit), self.space.cpg_tables(unit))
        return self.score(traj)

    def score(self, traj) -> Evaluation:
        """The evaluation of a simulated batch."""
        if traj.oscillators is None:
            error = analysis.trajectory_error(traj, self.target, self.transient, self.frequency)
        else:  # each set's CPG beats at its own frequency, and a swim is scored there
            error = np.array([self._cpg_error(traj, p) for p in range(traj.n_sets)])
        window = analysis.analysis_window(traj.time, self.frequency, self.transient)
        centroid = traj.points[:, window].mean(axis=2)
        distance = np.linalg.norm(centroid[:, -1] - centroid[:, 0], axis=-1)
        distance = np.where(traj.ok, distance / self.robot.reference_length, 0.0)
        shortest = traj.shortest_muscle_length
        penalised = np.maximum(error, 1e-12)  # a perfect match scores high, not infinite
        if self.limit_penalty > 0:
            on_stop = traj.stop_time.max(axis=1) / self.duration
            collapsed = (shortest <= 0).any(axis=(1, 2))
            penalised = penalised + self.limit_penalty * (on_stop + collapsed)
        timing = np.full(error.shape, np.nan)
        if self.timing_weight > 0:
            timing = timing_distance(
                self.onsets(traj), self.robot.joint_positions_bl, self.timing_reference
            )
            penalised = penalised + self.timing_weight * timing
        energy = np.full(error.shape, np.nan)
        if self.fitness == "inverse-error":
            fitness = 1.0 / penalised
        else:
            energy = traj.energy.sum(axis=(1, 2))
            with np.errstate(divide="ignore", invalid="ignore"):
                fitness = distance / (penalised * energy)
        fitness = np.where(traj.ok & ~traj.rang & np.isfinite(fitness), fitness, 0.0)
        return Evaluation(fitness, error, distance, energy, traj.stop_time, shortest, timing)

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
