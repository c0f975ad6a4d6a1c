"""The public entry: ``simulate(robot, params, stimulation, ...) -> Trajectory``.

This module packs the descriptions (robot, water, muscle parameters, stimulation, mode)
into the flat arrays the compiled engine takes, and unpacks what it records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numba
import numpy as np
from numpy.typing import ArrayLike

from salamuscle import engine
from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.engine import batch, dynamics, forces
from salamuscle.engine.oscillators import NODE_COLUMNS
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import ReconstructedEMG, RecordedEMG, Stimulation
from salamuscle.model.energy import MODELS, SLOW_FIBRE_FRACTION
from salamuscle.model.joint import check_moment_arm, muscle_lengths, rescaled_w
from salamuscle.model.morphology import Robot
from salamuscle.model.muscle import V_MAX_PER_L_OPT
from salamuscle.model.parameters import JointLimits, MuscleParameters, selected_sets
from salamuscle.model.tendon import tendon_energy
from salamuscle.model.water import Water, link_hydrodynamics, links
from salamuscle.model.wave import JointWave

DEFAULT_DT = 2e-3  # s; chosen from the convergence study in docs/engine.md
DEFAULT_INTEGRATOR = "bdf2"
DEFAULT_RECORD_INTERVAL = 0.01  # s
# A run of zigzag steps this long (s) is an oscillation of the integrator: the locked
# sawtooth of issue 21 lasts the whole run; swims that converge zigzag for at most 0.2 s
# after a start on moving angles, and the Full box's sets at 2 ms for 17 steps (docs/engine.md).
RINGING_TIME = 0.5
INTEGRATORS = {
    "extrapolated": engine.INTEGRATOR_EXTRAPOLATED,
    "euler": engine.INTEGRATOR_EULER,
    "bdf2": engine.INTEGRATOR_BDF2,
}
MODES = {
    "muscle": engine.MODE_MUSCLE,
    "passive": engine.MODE_MUSCLE,
    "prescribed": engine.MODE_PRESCRIBED,
    "pd": engine.MODE_PD,
    "torque": engine.MODE_TORQUE,
}


@dataclass(frozen=True)
class SimulationInputs:
    """What a `simulate` call was given, checked: a `Trajectory` carries it, so that what
    made a trajectory travels with it (the arguments of `simulate`, same names)."""

    robot: Robot
    params: MuscleParameters
    stimulation: ReconstructedEMG | RecordedEMG | Stimulation | CPG | tuple[CPG, ...] | None
    mode: str
    wave: JointWave | None
    water: Water
    duration: float
    dt: float
    integrator: str
    w: float
    velocity: str
    activation: str
    energy_model: str | None
    joint_limits: JointLimits
    moment_arm: str = "thesis"

    @property
    def frequency(self) -> float | None:
        """The swimming frequency (Hz): the reconstructed EMG's, or the joint wave's in the
        prescribed and PD modes; a CPG's intrinsic frequency (the locked chain's without
        feedback; with one CPG per set their mean; `Trajectory.oscillator_frequency`
        measures the run's); None for a
        recorded or sampled stimulation."""
        if self.mode == "muscle" and isinstance(self.stimulation, ReconstructedEMG | CPG):
            return float(self.stimulation.frequency)
        if self.mode == "muscle" and isinstance(self.stimulation, tuple):
            return float(np.mean([c.frequency for c in self.stimulation]))
        if self.mode in ("prescribed", "pd") and self.wave is not None:
            return float(self.wave.frequency)
        return None


@dataclass(frozen=True)
class Trajectory:
    """What a simulation recorded, P parameter sets at T instants, and what made it
    (``inputs``: robot, parameters, stimulation, settings).

    Shapes: ``time`` (T,) s; ``head_pose`` (P, T, 3): snout-tip x, y (m) and heading (rad);
    ``head_velocity`` (P, T, 3): their rates in the world (m/s, m/s, rad/s);
    ``joint_angles``/``joint_velocities`` (P, T, n_joints_all) rad, rad/s, actuated joints first
    then tail joints; ``points`` (P, T, n_links + 1, 2) m, snout tip, joints, tail tip;
    ``stimulation`` (the one that drove the muscles, each set's time lag applied),
    ``activation``, ``muscle_length`` (m), ``muscle_velocity`` (m/s, > 0 shortening),
    ``muscle_force`` (N), ``energy_rate`` (W) (P, T, n_actuated, 2), side 0 left, 1 right
    (with a tendon, the length and velocity are the fibre's and the force the tendon's;
    `unit_length` is the whole unit's),
    zero time length when muscles were not recorded; ``joint_torque`` (P, T, n_joints_all)
    N*m, zero time length when neither torques nor muscles were recorded; ``energy``
    (P, n_actuated, 2) J over the run. Over the whole run, at every step:
    ``stop_time`` (P, n_joints_all) s spent beyond the joint's mechanical stop and
    ``angle_range`` (P, n_joints_all, 2) the smallest and largest joint angle (rad), both
    NaN for a set that did not stay finite. ``ok`` (P,) False where a set's state stopped
    being finite. ``step_oscillation`` (P,) s: the longest run of steps in which a joint's
    rate zigzagged at the step rate (NaN where not watched); `rang` flags the sets whose
    run makes an oscillation of the integrator, whose numbers are the step's, not the
    body's (docs/engine.md, "The force-velocity kink"). ``oscillators`` (P, T, N, 2): a
    CPG's oscillators' phase (rad) and amplitude at every record (N = 2 n_actuated, i = 2
    joint + side), None without a CPG.
    """

    time: np.ndarray
    head_pose: np.ndarray
    head_velocity: np.ndarray
    joint_angles: np.ndarray
    joint_velocities: np.ndarray
    points: np.ndarray
    stimulation: np.ndarray
    activation: np.ndarray
    muscle_length: np.ndarray
    muscle_velocity: np.ndarray
    muscle_force: np.ndarray
    joint_torque: np.ndarray
    energy_rate: np.ndarray
    energy: np.ndarray
    stop_time: np.ndarray
    angle_range: np.ndarray
    ok: np.ndarray
    step_oscillation: np.ndarray
    inputs: SimulationInputs
    oscillators: np.ndarray | None = None

    # The per-set arrays, in field order (all but time and inputs).
    SET_ARRAYS = tuple(
        (
            "head_pose head_velocity joint_angles joint_velocities points stimulation "
            "activation muscle_length muscle_velocity muscle_force joint_torque energy_rate "
            "energy stop_time angle_range ok step_oscillation"
        ).split()
    )

    @property
    def robot(self) -> Robot:
        return self.inputs.robot

    @property
    def params(self) -> MuscleParameters:
        return self.inputs.params

    @property
    def frequency(self) -> float | None:
        """Swimming frequency (Hz), None where the stimulation does not say (recorded EMG)."""
        return self.inputs.frequency

    @property
    def dt(self) -> float:
        return self.inputs.dt

    @property
    def n_sets(self) -> int:
        return self.ok.shape[0]

    @property
    def rang(self) -> np.ndarray:
        """(P,) True where a set's rates zigzagged at the step rate for `RINGING_TIME` in a
        row or longer: an oscillation of the integrator."""
        return self.step_oscillation >= RINGING_TIME

    @property
    def n_actuated(self) -> int:
        return self.robot.n_joints

    @property
    def actuated_angles(self) -> np.ndarray:
        return self.joint_angles[..., : self.n_actuated]

    @property
    def shortest_muscle_length(self) -> np.ndarray:
        """The shortest length (m) each muscle reached over the run, (P, n_actuated, 2),
        from the joint's angle range: the left muscle at the largest angle, the right at
        the smallest. Not positive where the joint bent beyond what the muscle's geometry
        allows (l = d -+ r tan(theta/2) <= 0; the muscle was then slack, without force);
        NaN for a set that did not stay finite."""
        na = self.n_actuated
        shortest = np.full((self.n_sets, na, 2), np.nan)
        ok = self.ok
        d = self.robot.segment_lengths
        r = self.params.r[ok]
        shortest[ok, :, 0] = muscle_lengths(self.angle_range[ok, :na, 1], d, r)[0]
        shortest[ok, :, 1] = muscle_lengths(self.angle_range[ok, :na, 0], d, r)[1]
        return shortest

    @property
    def unit_length(self) -> np.ndarray:
        """Each muscle-tendon unit's length (m), (P, T, n_actuated, 2): the joint geometry's
        muscle length at the recorded angles, the fibre's plus the tendon's (the recorded
        ``muscle_length`` itself where the tendon is rigid)."""
        d = self.robot.segment_lengths
        theta = self.actuated_angles[..., None]
        left, right = muscle_lengths(theta, d[:, None], self.params.r[:, None, :, None])
        return np.concatenate([left, right], axis=-1)

    @property
    def tendon_energy(self) -> np.ndarray:
        """The elastic energy (J) each tendon holds, (P, T, n_actuated, 2): F_max l_s
        eps^3 / (3 EPS_REF^2) (`salamuscle.model.tendon.tendon_energy`); zero for a rigid one."""
        if self.muscle_length.shape[1] != self.time.size:
            return np.zeros_like(self.muscle_length)
        slack = (self.params.l_opt - self.params.fibre_optimum)[:, None, :, None]
        f_max = self.params.f_max[:, None, :, None]
        return tendon_energy(self.unit_length - self.muscle_length, f_max, slack)

    def select(self, sets: int | slice | ArrayLike) -> Trajectory:
        """The sets at ``sets`` (an index, a slice or indices) as a trajectory of their own."""
        index = selected_sets(sets, self.n_sets)
        arrays = {name: getattr(self, name)[index] for name in self.SET_ARRAYS}
        inputs = replace(self.inputs, params=self.params.select(index))
        if isinstance(inputs.stimulation, tuple):
            inputs = replace(inputs, stimulation=tuple(inputs.stimulation[i] for i in index))
        oscillators = None if self.oscillators is None else self.oscillators[index]
        return Trajectory(time=self.time, inputs=inputs, oscillators=oscillators, **arrays)

    @property
    def oscillator_frequency(self) -> np.ndarray | None:
        """Each set's CPG frequency over the run's second half (Hz, (P,)): the mean rate of
        its oscillators' phases; None without recorded oscillators."""
        if self.oscillators is None or self.oscillators.shape[1] < 3:
            return None
        half = self.oscillators.shape[1] // 2
        phase = self.oscillators[:, half:, :, 0]
        span = self.time[-1] - self.time[half]
        return (phase[:, -1] - phase[:, 0]).mean(axis=1) / (2 * math.pi * span)

    def beat_frequency(self, default: float) -> float:
        """The frequency (Hz) set 0 is analysed at: its CPG's beat over the run's second
        half, or ``default`` (the EMG's) without recorded oscillators."""
        beat = self.oscillator_frequency
        if beat is None:
            return float(default)
        return float(validation.positive("the CPG's frequency", beat[0], " Hz"))

    def table(self, set_index: int = 0):
        """Set ``set_index``'s recorded time series as a `pandas.DataFrame`, one row per
        instant: ``time_s``, the head's pose, every joint angle, and per muscle its
        stimulation, activation, force and length where muscles were recorded, and per
        joint its torque where torques were (the columns of a swim's ``timeseries.csv``,
        docs/formats.md)."""
        import pandas as pd

        p = int(selected_sets(set_index, self.n_sets)[0])
        columns = {
            "time_s": self.time,
            "head_x_m": self.head_pose[p, :, 0],
            "head_y_m": self.head_pose[p, :, 1],
            "heading_rad": self.head_pose[p, :, 2],
        }
        for j in range(self.joint_angles.shape[2]):
            columns[f"theta_{j + 1}_rad"] = self.joint_angles[p, :, j]
        if self.activation.shape[1] == self.time.size:
            for name, array, unit in (
                ("stimulation", self.stimulation, ""),
                ("activation", self.activation, ""),
                ("force", self.muscle_force, "_n"),
                ("length", self.muscle_length, "_m"),
            ):
                for j in range(self.n_actuated):
                    for side, label in ((0, "left"), (1, "right")):
                        columns[f"{name}_{label}_{j + 1}{unit}"] = array[p, :, j, side]
        if self.joint_torque.shape[1] == self.time.size:
            for j in range(self.n_actuated):
                columns[f"torque_{j + 1}_nm"] = self.joint_torque[p, :, j]
        return pd.DataFrame(columns)


def pack_muscles(params: MuscleParameters) -> np.ndarray:
    """(P, n_joints, `batch.MUSCLE_COLUMNS`): the engine's per-joint muscle parameters."""
    columns = [None] * batch.MUSCLE_COLUMNS
    columns[batch.MUSCLE_F_MAX] = params.f_max
    columns[batch.MUSCLE_L_OPT] = params.l_opt
    columns[batch.MUSCLE_R] = params.r
    columns[batch.MUSCLE_TISSUE_K] = params.tissue_stiffness
    columns[batch.MUSCLE_TISSUE_C] = params.tissue_damping
    columns[batch.MUSCLE_TENDON_RATIO] = params.tendon_ratio
    fast = params.fast_fraction
    columns[batch.MUSCLE_FAST_FRACTION] = np.zeros(params.f_max.shape) if fast is None else fast
    return np.ascontiguousarray(np.stack(columns, axis=2))


def pack_links(robot: Robot, water: Water) -> np.ndarray:
    """Link table (n_links, `LINK_COLUMNS`) of the engine, water's added mass included."""
    chain = links(robot)
    hydro = link_hydrodynamics(robot, water)
    table = np.empty((len(chain), dynamics.LINK_COLUMNS))
    for i, link in enumerate(chain):
        table[i, dynamics.LINK_LENGTH] = link.length
        table[i, dynamics.LINK_COM] = 0.5 * link.length
        table[i, dynamics.LINK_MASS_X] = link.mass
        table[i, dynamics.LINK_MASS_Y] = link.mass + hydro.added_mass_normal[i]
        # A box about the vertical axis, and the water's rotational added inertia.
        table[i, dynamics.LINK_INERTIA] = (
            link.mass * (link.length**2 + link.width**2) / 12 + hydro.added_inertia[i]
        )
        table[i, dynamics.LINK_DRAG_N] = hydro.normal_drag[i]
        table[i, dynamics.LINK_DRAG_T] = hydro.tangential_drag[i]
        table[i, dynamics.LINK_REACTIVE] = hydro.reactive_mass[i]
    return table


def pack_joints(
    robot: Robot,
    joint_damping: float = 0.0,
    limits: JointLimits | None = None,
    motor_armature: float = 0.0,
) -> np.ndarray:
    """Joint table of the engine (n_joints_all, `JOINT_COLUMNS`), its values checked;
    ``motor_armature`` (kg*m^2) is on the actuated joints only."""
    limits = JointLimits() if limits is None else limits
    n_links = len(links(robot))
    table = np.zeros((n_links - 1, forces.JOINT_COLUMNS))
    table[:, forces.JOINT_DAMPING] = float(
        validation.at_least("joint_damping", joint_damping, 0.0, " N*m*s/rad")
    )
    table[: robot.n_joints, forces.JOINT_ARMATURE] = float(
        validation.at_least("motor armature", motor_armature, 0.0, " kg*m^2")
    )
    table[: robot.n_joints, forces.JOINT_REST_LENGTH] = robot.segment_lengths
    if robot.tail is not None:
        table[robot.n_joints :, forces.JOINT_STIFFNESS] = robot.tail.stiffness
    table[:, forces.JOINT_LIMIT] = limits.angle
    table[:, forces.JOINT_LIMIT_STIFFNESS] = limits.stiffness
    table[:, forces.JOINT_LIMIT_DAMPING] = limits.damping
    return table


def _per_set(name: str, value, n_sets: int, width: int, unit: str) -> np.ndarray:
    arr = np.atleast_2d(validation.finite(name, value, unit))
    if arr.shape[-1] != width or arr.shape[0] not in (1, n_sets):
        raise InputError(
            f"{name} needs {width} values per set (for {n_sets} sets), got shape {arr.shape}."
        )
    return np.ascontiguousarray(np.broadcast_to(arr, (n_sets, width)), dtype=float)


def default_step(robot: Robot) -> float:
    """The integration step (s) a swim of ``robot`` takes unless told: the robot's own
    (`Robot.step`, where the engine's default is too coarse for its body), else
    `DEFAULT_DT`."""
    return DEFAULT_DT if robot.step is None else robot.step


def simulate(
    robot: Robot,
    params: MuscleParameters | None = None,
    stimulation: ReconstructedEMG | RecordedEMG | Stimulation | CPG | list[CPG] | None = None,
    duration: float = 10.0,
    dt: float | None = None,
    *,
    mode: str = "muscle",
    water: Water | None = None,
    wave: JointWave | None = None,
    pd_gains: tuple[float, float] = (20.0, 0.5),
    initial_angles: ArrayLike | None = None,
    initial_velocities: ArrayLike | None = None,
    initial_head_velocity: ArrayLike | None = None,
    initial_head_pose: ArrayLike | None = None,
    joint_torques: ArrayLike | None = None,
    initial_activation: float = 0.0,
    record_interval: float = DEFAULT_RECORD_INTERVAL,
    record_muscles: bool = True,
    record_torques: bool = True,
    w: float | None = None,
    velocity: str = "analytic",
    activation: str = "exact",
    energy_model: str | None = "umberger2010",
    clamp_energy: bool = True,
    joint_damping: float = 0.0,
    joint_limits: JointLimits | None = None,
    motor_armature: float = 0.0,
    integrator: str = DEFAULT_INTEGRATOR,
    moment_arm: str = "thesis",
) -> Trajectory:
    """Simulate ``robot`` swimming for ``duration`` s with steps of ``dt`` s (default:
    `default_step`, 2 ms unless the robot needs its own).

    ``mode``: ``"muscle"`` (stimulation -> muscles -> torques; default stimulation the
    reconstructed EMG at 1 Hz; a `CPG`, or one per set, makes it the oscillators' bursts,
    integrated with the body, its stretch fed back), ``"passive"`` (muscles present but
    never stimulated),
    ``"prescribed"`` (actuated joints follow ``wave`` exactly; only the head's free motion
    and the passive tail are solved; torques are the ones that motion takes) or ``"pd"``
    (a PD position controller with gains ``pd_gains`` = (N*m/rad, N*m*s/rad) tracks ``wave``,
    as the robot's motors do) or ``"torque"`` (every actuated joint driven by its torque of
    ``joint_torques``, N*m, (n_actuated,) or (P, n_actuated), held over the run: what
    `salamuscle.Plant` steps with). ``params`` holds P sets of muscle parameters (default: the
    thesis' robot test values); every set is simulated in one compiled call, its muscles
    driven by the stimulation delayed by its own ``time_lag``: u(t - time_lag) (the only
    place a lag is applied; the trajectory records the delayed stimulation). Initial joint
    angles/velocities: (n_joints_all,) or (P, n_joints_all), rad and rad/s; the body starts
    with its snout at ``initial_head_pose`` (x, y in m, heading in rad; default the origin,
    heading along +x), its head moving at
    ``initial_head_velocity`` (x', y' in m/s, heading rate in rad/s); by default the head
    moves so that the whole body has no momentum, as one set moving in still water.
    ``w`` defaults to the robot's rescaled w (thesis eq. 3.4). ``velocity``: ``"analytic"``
    or ``"finite-difference"`` (the thesis'); ``activation``: ``"exact"`` or ``"euler"``;
    ``energy_model``: a name of `salamuscle.model.energy.MODELS` or None. ``joint_limits``: the
    mechanical stops (`JointLimits`, default +-90 degrees). ``motor_armature`` (kg*m^2,
    default 0 as in the thesis' Webots model): the rotor inertia of a motor seen through its
    gearbox, added to each actuated joint's inertia (the robot's modules have one).
    ``integrator``:
    ``"bdf2"`` (the linearly implicit BDF2: second order, one articulated-body solve per
    step; the default), ``"extrapolated"`` (Richardson-extrapolated Euler: second order,
    three solves per step) or ``"euler"`` (first order, one solve per step).
    ``moment_arm``: ``"thesis"`` (the muscles' forces act through r/2, thesis eq. 3.2) or
    ``"consistent"`` (r/2 sec^2(theta/2), so that muscle power equals joint power;
    `salamuscle.model.joint.moment_arm`).
    Every ``record_interval`` s the state is recorded, with the muscles' quantities where
    ``record_muscles`` and the joint torques where ``record_torques`` (or the muscles are
    recorded). Without either, BDF2 skips the force evaluation each record otherwise makes
    at the recorded state, for callers that score kinematics only, as fits do.
    """
    if mode not in MODES:
        raise InputError(f"mode must be one of {', '.join(MODES)}, got {mode!r}.")
    water = Water() if water is None else water
    duration = float(validation.positive("duration", duration, " s"))
    dt = float(validation.positive("dt", default_step(robot) if dt is None else dt, " s"))
    if dt > duration:
        raise InputError(f"dt ({dt:g} s) must not exceed the duration ({duration:g} s).")
    n_steps = round(duration / dt)
    record_every = max(
        1, round(float(validation.positive("record_interval", record_interval, " s")) / dt)
    )
    na = robot.n_joints
    params = MuscleParameters.uniform(na) if params is None else params
    if params.n_joints != na:
        raise InputError(
            f"the muscle parameters are for {params.n_joints} joints, "
            f"but robot {robot.name!r} has {na}."
        )
    n_sets = params.n_sets
    link_table = pack_links(robot, water)
    joint_table = pack_joints(robot, joint_damping, joint_limits, motor_armature)
    w = rescaled_w() if w is None else float(validation.positive("w", w))
    if velocity not in ("analytic", "finite-difference"):
        raise InputError(f"velocity must be 'analytic' or 'finite-difference', got {velocity!r}.")
    if integrator not in INTEGRATORS:
        raise InputError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}.")
    if velocity == "finite-difference" and integrator != "euler":
        raise InputError("the finite-difference muscle velocity needs integrator='euler'.")
    tendons = params.has_tendons and mode in ("muscle", "passive")
    if tendons and (integrator == "extrapolated" or velocity == "finite-difference"):
        raise InputError(
            "muscles with tendons need integrator='bdf2' or 'euler' and the analytic velocity."
        )
    types = params.has_fibre_types and mode in ("muscle", "passive")
    if activation not in ("exact", "euler"):
        raise InputError(f"activation must be 'exact' or 'euler', got {activation!r}.")
    check_moment_arm(moment_arm)
    if energy_model is not None and energy_model not in MODELS:
        raise InputError(
            f"energy model must be one of {', '.join(MODELS)} or None, got {energy_model!r}."
        )

    if mode == "muscle" and stimulation is None:
        stimulation = ReconstructedEMG.for_robot(robot)
    if mode == "muscle" and isinstance(stimulation, list | tuple):
        stimulation = tuple(stimulation)
    oscillators = pack_cpg(stimulation if mode == "muscle" else None, n_sets, na)
    stim_kind, onsets, duty, amplitude, frequency, table, table_t0 = _pack_stimulation(
        mode, stimulation, robot, n_steps, dt, float(params.time_lag.max())
    )
    torque_in = np.zeros((n_sets, na, 4))
    torque_in[:, :, batch.TORQUE_SWITCH] = np.inf
    if mode == "torque":
        if joint_torques is None:
            raise InputError("mode 'torque' needs joint_torques (N*m, one per actuated joint).")
        held = _per_set("joint torques", joint_torques, n_sets, na, " N*m")
        torque_in[:, :, batch.TORQUE_CMD] = held
        torque_in[:, :, batch.TORQUE_APPLIED] = held
    if mode in ("prescribed", "pd"):
        if wave is None:
            raise InputError(f"mode {mode!r} needs a joint wave (wave=JointWave(...)).")
        wave_arr = np.stack(
            [
                _per_set("wave amplitude", wave.amplitude, n_sets, na, " rad"),
                _per_set("wave phase", wave.phase, n_sets, na, " rad"),
            ],
            axis=2,
        )
        wave_frequency = wave.frequency
    else:
        wave_arr, wave_frequency = np.zeros((n_sets, na, 2)), 1.0
    kp, kd = (
        float(validation.at_least(name, g, 0.0))
        for name, g in zip(("PD stiffness", "PD damping"), pd_gains, strict=True)
    )
    gains = np.tile([kp, kd], (na, 1))

    q0, v0 = _initial_state(
        link_table,
        na,
        n_sets,
        initial_head_pose,
        initial_angles,
        initial_velocities,
        initial_head_velocity,
        wave if mode == "prescribed" else None,
    )
    a0 = np.full(
        (n_sets, na, 2),
        float(validation.in_closed("initial activation", initial_activation, 0.0, 1.0)),
    )

    call = EngineCall(
        links=link_table,
        joints=joint_table,
        muscles=pack_muscles(params),
        time_lag=params.time_lag,
        wave=wave_arr,
        onsets=onsets,
        duty=duty,
        table=table,
        gains=gains,
        iset=_int_settings(
            mode,
            stim_kind,
            integrator,
            activation,
            velocity,
            energy_model,
            clamp_energy,
            moment_arm,
        ),
        fset=_float_settings(
            dt, w, amplitude, frequency, wave_frequency, table_t0, cpg_convergence=oscillators.a
        ),
        tendons=bool(tendons),
        types=bool(types),
        cpg=oscillators.on,
        cpg_pairs=oscillators.pairs,
        cpg_nodes=oscillators.nodes,
        cpg_edges=oscillators.edges,
    )
    out = call.run(
        q0,
        v0,
        a0,
        torque_in,
        n_steps,
        record_every,
        record_muscles,
        record_torques,
        cpg_state=oscillators.state,
    )
    # A set that blew up went on from rest and may have blown up again: its extremes mean
    # nothing.
    out["stop_time"][~out["ok"]] = np.nan
    out["angle_range"][~out["ok"]] = np.nan
    inputs = SimulationInputs(
        robot,
        params,
        stimulation if mode == "muscle" else None,
        mode,
        wave if mode in ("prescribed", "pd") else None,
        water,
        duration,
        dt,
        integrator,
        w,
        velocity,
        activation,
        energy_model,
        JointLimits() if joint_limits is None else joint_limits,
        moment_arm,
    )
    return Trajectory(
        time=out["time"],
        head_pose=out["base"],
        head_velocity=out["base_vel"],
        joint_angles=out["theta"],
        joint_velocities=out["thetad"],
        points=out["points"],
        stimulation=out["stim"],
        activation=out["act"],
        muscle_length=out["len"],
        muscle_velocity=out["vel"],
        muscle_force=out["force"],
        joint_torque=out["torque"],
        energy_rate=out["erate"],
        energy=out["energy"],
        stop_time=out["stop_time"],
        angle_range=out["angle_range"],
        ok=out["ok"],
        step_oscillation=out["step_oscillation"],
        inputs=inputs,
        oscillators=out["osc"] if oscillators.on else None,
    )


@dataclass(frozen=True)
class PackedCPG:
    """A swim's oscillators for the engine: ``on``; ``pairs`` (E, 2), ``nodes`` (P, N, 4),
    ``edges`` (P, E, 2), ``state`` (P, N, 3) as `engine.rollout` takes them; ``a`` the
    amplitudes' convergence (1/s)."""

    on: bool
    pairs: np.ndarray
    nodes: np.ndarray
    edges: np.ndarray
    state: np.ndarray
    a: float


def pack_cpg(stimulation, n_sets: int, n_joints: int) -> PackedCPG:
    """The engine's CPG inputs for ``stimulation``: a `CPG` (every set the same) or a tuple of
    one per set, sharing duty cycles, convergence and coupling pattern; empty for any
    other stimulation."""
    if not isinstance(stimulation, CPG | tuple):
        return PackedCPG(
            False,
            np.zeros((0, 2), dtype=np.int64),
            np.zeros((n_sets, 0, NODE_COLUMNS)),
            np.zeros((n_sets, 0, 2)),
            np.zeros((n_sets, 0, 3)),
            0.0,
        )
    cpgs = (stimulation,) * n_sets if isinstance(stimulation, CPG) else stimulation
    if len(cpgs) != n_sets or not all(isinstance(c, CPG) for c in cpgs):
        raise InputError(
            f"give one CPG, or one per parameter set ({n_sets}), got {len(cpgs)} stimulations."
        )
    first = cpgs[0]
    if first.n_joints != n_joints:
        raise InputError(f"the CPG has {first.n_joints} joints, the robot {n_joints}.")
    pairs, _ = first.edges()
    edges = []
    for c in cpgs:
        same = (
            np.array_equal(c.weights != 0, first.weights != 0)
            and np.array_equal(c.duty, first.duty)
            and c.convergence == first.convergence
        )
        if not same:
            raise InputError(
                "the sets' CPGs must share their duty cycles, convergence and which "
                "oscillators are coupled; their drives, weights, biases and gains may differ."
            )
        edges.append(c.edges()[1])
    return PackedCPG(
        True,
        pairs,
        np.ascontiguousarray([c.node_table() for c in cpgs]),
        np.ascontiguousarray(edges),
        np.ascontiguousarray([c.initial_state() for c in cpgs]),
        float(first.convergence),
    )


@dataclass(frozen=True)
class EngineCall:
    """Everything one `engine.rollout` takes but the state and the record's length: the
    packed robot, parameters, stimulation, wave and settings. `simulate` makes one and runs
    it once; `salamuscle.Plant` makes one and runs it step after step. ``tendons`` and
    ``types`` (fibre types) choose the compiled rollout: one per pair, so that a feature
    that is off costs nothing."""

    links: np.ndarray
    joints: np.ndarray
    muscles: np.ndarray
    time_lag: np.ndarray
    wave: np.ndarray
    onsets: np.ndarray
    duty: np.ndarray
    table: np.ndarray
    gains: np.ndarray
    iset: np.ndarray
    fset: np.ndarray
    tendons: bool = False
    types: bool = False
    cpg: bool = False
    cpg_pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    cpg_nodes: np.ndarray | None = None
    cpg_edges: np.ndarray | None = None

    def run(
        self,
        q0: np.ndarray,
        v0: np.ndarray,
        a0: np.ndarray,
        torque_in: np.ndarray,
        n_steps: int,
        record_every: int,
        record_muscles: bool,
        record_torques: bool = True,
        cpg_state: np.ndarray | None = None,
        held_stimulation: np.ndarray | None = None,
        out: dict[str, np.ndarray] | None = None,
    ) -> dict[str, np.ndarray]:
        """The engine's records of ``n_steps`` steps from the state (``q0``, ``v0``, ``a0``;
        the activations ``a0`` are left at their values at the end) with the torque mode's
        motors ``torque_in`` (P, n_actuated, 4: command, next command, its switch time,
        applied torque; the command and the applied torque are updated in place to their
        values at the end): every ``record_every`` steps and the
        last, by name (``time`` in s from the start). The muscles' records, and without
        ``record_torques`` the torques', have zero time length. With a CPG, its
        oscillators start from ``cpg_state`` (P, N, 3), left there at the end; their phase
        and amplitude are recorded (``osc``) at every record. With the held stimulation,
        ``held_stimulation`` (P, n_actuated, 2) stimulates the muscles over the call.
        ``out``, the records an earlier call with the same settings returned, is written
        over instead of allocating new ones (a call made over and over, as an env's step);
        the engine writes every element of them."""
        n_sets, na = self.muscles.shape[:2]
        nj = self.joints.shape[0]
        recorded_steps = np.arange(0, n_steps + 1, record_every)
        if recorded_steps[-1] != n_steps:
            recorded_steps = np.append(recorded_steps, n_steps)
        n_rec = recorded_steps.size
        tm = n_rec if record_muscles else 0
        tt = n_rec if record_torques or record_muscles else 0
        n_osc = 0 if self.cpg_nodes is None else self.cpg_nodes.shape[1]
        shapes = {
            "base": (n_sets, n_rec, 3),
            "base_vel": (n_sets, n_rec, 3),
            "theta": (n_sets, n_rec, nj),
            "thetad": (n_sets, n_rec, nj),
            "points": (n_sets, n_rec, self.links.shape[0] + 1, 2),
            "stim": (n_sets, tm, na, 2),
            "act": (n_sets, tm, na, 2),
            "len": (n_sets, tm, na, 2),
            "vel": (n_sets, tm, na, 2),
            "force": (n_sets, tm, na, 2),
            "torque": (n_sets, tt, nj),
            "erate": (n_sets, tm, na, 2),
            "energy": (n_sets, na, 2),
            "stop_time": (n_sets, nj),
            "angle_range": (n_sets, nj, 2),
            "step_oscillation": (n_sets,),
            "osc": (n_sets, n_rec if self.cpg else 0, n_osc, 2),
        }
        if out is None:
            out = {name: np.zeros(shape) for name, shape in shapes.items()}
            out["ok"] = np.zeros(n_sets, dtype=np.bool_)
        else:
            # numba checks no bounds: a record of the wrong shape would be written past
            for name, shape in shapes.items():
                given = out.get(name)
                if given is None or given.shape != shape or given.dtype != np.float64:
                    raise InputError(
                        f"the records to write over do not fit this call: {name!r} is "
                        f"{None if given is None else given.shape}, the call needs {shape}."
                    )
            ok = out.get("ok")
            if ok is None or ok.shape != (n_sets,) or ok.dtype != np.bool_:
                raise InputError("the records to write over do not fit this call: 'ok'.")
        out["time"] = recorded_steps * self.fset[batch.F_DT]
        if self.cpg and cpg_state is None:
            raise InputError("an engine call with a CPG needs its oscillators' state.")
        out["cpg_state"] = np.zeros((n_sets, 0, 3)) if cpg_state is None else cpg_state
        held = self.iset[batch.I_STIM] == engine.STIM_HELD
        if held and held_stimulation is None:
            raise InputError("an engine call with a held stimulation needs the stimulation.")
        out["held"] = np.zeros((n_sets, na, 2)) if held_stimulation is None else held_stimulation
        iset = self.iset.copy()
        iset[batch.I_N_STEPS] = n_steps
        iset[batch.I_RECORD_EVERY] = record_every
        # No more threads than blocks: waking an idle thread costs a one-block call (the
        # plant's step, a robot's cycle) as much as the step itself.
        threads = numba.get_num_threads()
        numba.set_num_threads(max(1, min(threads, -(-n_sets // batch.BLOCK))))
        try:
            self._rollout(q0, v0, a0, torque_in, iset, out)
        finally:
            numba.set_num_threads(threads)
        return out

    def _rollout(self, q0, v0, a0, torque_in, iset, out) -> None:
        no_nodes = np.zeros((self.muscles.shape[0], 0, NODE_COLUMNS))
        no_edges = np.zeros((self.muscles.shape[0], 0, 2))
        engine.specialised_rollout(self.tendons, self.types, self.cpg)(
            self.links,
            self.joints,
            self.muscles,
            self.time_lag,
            self.wave,
            torque_in,
            self.onsets,
            self.duty,
            self.table,
            self.gains,
            q0,
            v0,
            a0,
            iset,
            self.fset,
            out["base"],
            out["base_vel"],
            out["theta"],
            out["thetad"],
            out["points"],
            out["stim"],
            out["act"],
            out["len"],
            out["vel"],
            out["force"],
            out["torque"],
            out["erate"],
            out["energy"],
            out["stop_time"],
            out["angle_range"],
            out["ok"],
            out["step_oscillation"],
            self.cpg_pairs,
            no_nodes if self.cpg_nodes is None else self.cpg_nodes,
            no_edges if self.cpg_edges is None else self.cpg_edges,
            out["cpg_state"],
            out["osc"],
            out["held"],
        )


def _int_settings(
    mode,
    stim_kind,
    integrator,
    activation,
    velocity,
    energy_model,
    clamp_energy,
    moment_arm,
) -> np.ndarray:
    iset = np.zeros(batch.I_COUNT, dtype=np.int64)
    iset[batch.I_MODE] = MODES[mode]
    iset[batch.I_STIM] = stim_kind
    iset[batch.I_INTEGRATOR] = INTEGRATORS[integrator]
    iset[batch.I_EULER_ACTIVATION] = activation == "euler"
    iset[batch.I_VELOCITY_FD] = velocity == "finite-difference"
    iset[batch.I_ENERGY_MODEL] = -1 if energy_model is None else MODELS[energy_model]
    iset[batch.I_CLAMP] = bool(clamp_energy)
    iset[batch.I_CONSISTENT_ARM] = moment_arm == "consistent"
    return iset


def _float_settings(
    dt,
    w,
    amplitude,
    frequency,
    wave_frequency,
    table_t0,
    motor_time_constant=0.0,
    cpg_convergence=0.0,
) -> np.ndarray:
    fset = np.zeros(batch.F_COUNT)
    fset[batch.F_CPG_CONVERGENCE] = cpg_convergence
    if motor_time_constant > 0:
        decay = math.exp(-dt / motor_time_constant)
        fset[batch.F_MOTOR_DECAY] = decay
        fset[batch.F_MOTOR_MEAN] = motor_time_constant / dt * (1.0 - decay)
    fset[batch.F_DT] = dt
    fset[batch.F_W] = w
    fset[batch.F_V_REL] = V_MAX_PER_L_OPT
    fset[batch.F_AMPLITUDE] = amplitude
    fset[batch.F_FREQUENCY] = frequency
    fset[batch.F_WAVE_FREQUENCY] = wave_frequency
    fset[batch.F_SLOW_FRACTION] = SLOW_FIBRE_FRACTION
    fset[batch.F_TABLE_T0] = table_t0
    fset[batch.F_TABLE_DT] = dt
    return fset


def _initial_state(
    link_table, na, n_sets, head_pose, angles, velocities, head_velocity, wave
) -> tuple[np.ndarray, np.ndarray]:
    """(q0, v0), each (P, 3 + n_joints_all): head pose and joint angles, head velocity (in
    the world) and joint rates, checked; with a prescribed ``wave`` its start. Without a
    head velocity, the one that leaves the body without momentum (still water)."""
    nj = link_table.shape[0] - 1
    q0 = np.zeros((n_sets, 3 + nj))
    v0 = np.zeros((n_sets, 3 + nj))
    if head_pose is not None:
        q0[:, :3] = _per_set("initial head pose", head_pose, n_sets, 3, " (m, m, rad)")
    if angles is not None:
        q0[:, 3:] = _per_set("initial joint angles", angles, n_sets, nj, " rad")
        if np.any(np.abs(q0[:, 3:]) >= math.pi / 2):
            raise InputError("initial joint angles must lie within (-pi/2, pi/2) rad.")
    if velocities is not None:
        v0[:, 3:] = _per_set("initial joint velocities", velocities, n_sets, nj, " rad/s")
    if wave is not None:
        q0[:, 3 : 3 + na], v0[:, 3 : 3 + na] = wave.angles_and_rates(0.0)
    if head_velocity is not None:
        v0[:, :3] = _per_set(
            "initial head velocity", head_velocity, n_sets, 3, " (m/s, m/s, rad/s)"
        )
    else:
        # Solved once per distinct initial state: a fit's sets all start from rest, and 200
        # solves in Python took 4 % of a 10 s swim of 200 sets.
        _, first, which = np.unique(
            np.concatenate([q0, v0[:, 3:]], axis=1), axis=0, return_index=True, return_inverse=True
        )
        head = np.array([_still_water_head_velocity(link_table, q0[p], v0[p, 3:]) for p in first])
        v0[:, :3] = head[which.reshape(-1)]
    return q0, v0


def simulate_inputs_for_torque(
    robot: Robot,
    n_sets: int,
    *,
    water: Water | None,
    dt: float,
    integrator: str,
    joint_damping: float,
    joint_limits: JointLimits | None,
    motor_armature: float,
    motor_time_constant: float,
    initial_angles: ArrayLike | None,
    initial_velocities: ArrayLike | None,
) -> tuple[EngineCall, np.ndarray, np.ndarray]:
    """The engine call of the torque mode for ``n_sets`` copies of ``robot``, motors of
    ``motor_time_constant`` s (what `salamuscle.Plant` steps with), and its initial state
    (q0, v0), checked as `simulate` checks them."""
    if integrator not in INTEGRATORS:
        raise InputError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}.")
    water = Water() if water is None else water
    na = robot.n_joints
    link_table = pack_links(robot, water)
    joint_table = pack_joints(robot, joint_damping, joint_limits, motor_armature)
    stim_kind, onsets, duty, amplitude, frequency, table, table_t0 = _pack_stimulation(
        "torque", None, robot, 0, dt, 0.0
    )
    params = MuscleParameters.uniform(na, n_sets=n_sets)  # no muscles act in this mode
    call = EngineCall(
        links=link_table,
        joints=joint_table,
        muscles=pack_muscles(params),
        time_lag=params.time_lag,
        wave=np.zeros((n_sets, na, 2)),
        onsets=onsets,
        duty=duty,
        table=table,
        gains=np.zeros((na, 2)),
        iset=_int_settings(
            "torque", stim_kind, integrator, "exact", "analytic", None, True, "thesis"
        ),
        fset=_float_settings(
            dt,
            rescaled_w(),
            amplitude,
            frequency,
            1.0,
            table_t0,
            float(validation.at_least("motor time constant", motor_time_constant, 0.0, " s")),
        ),
    )
    q0, v0 = _initial_state(
        link_table, na, n_sets, None, initial_angles, initial_velocities, None, None
    )
    return call, q0, v0


def simulate_inputs_for_muscles(
    robot: Robot,
    params: MuscleParameters,
    cpg: CPG | None,
    *,
    water: Water | None,
    dt: float,
    energy_model: str | None = "umberger2010",
    initial_angles: ArrayLike | None = None,
) -> tuple[EngineCall, np.ndarray, np.ndarray, PackedCPG]:
    """The engine call of the muscle mode that a stepping controller drives, for the P sets
    of ``params`` on ``robot`` at BDF2 steps of ``dt`` s: with a ``cpg``, its oscillators
    stimulate the muscles (their drive and state set between calls); without, each call's
    held stimulation does (`EngineCall.run`'s ``held_stimulation``, applied at once: a set's
    time lag delays only the CPG's bursts, as a phase). Returns it, the initial
    state (q0, v0) and the packed CPG. The muscles are the thesis' (rigid, one fibre type)
    with the sets' tissue: tendons and fibre types carry state the call does not hand back,
    and are refused."""
    if params.has_tendons or params.has_fibre_types:
        raise InputError(
            "a stepped swim takes rigid muscles of one fibre type (with or without tissue): "
            "tendons and fibre types keep state that is not carried from step to step."
        )
    if energy_model is not None and energy_model not in MODELS:
        raise InputError(
            f"energy model must be one of {', '.join(MODELS)} or None, got {energy_model!r}."
        )
    water = Water() if water is None else water
    na, n_sets = robot.n_joints, params.n_sets
    if params.n_joints != na:
        raise InputError(
            f"the muscle parameters are for {params.n_joints} joints, "
            f"but robot {robot.name!r} has {na}."
        )
    link_table = pack_links(robot, water)
    oscillators = pack_cpg(cpg, n_sets, na)
    duty = cpg.duty.copy() if cpg is not None else np.full(na, 0.5)
    call = EngineCall(
        links=link_table,
        joints=pack_joints(robot, 0.0, None, 0.0),
        muscles=pack_muscles(params),
        time_lag=params.time_lag,
        wave=np.zeros((n_sets, na, 2)),
        onsets=np.zeros((na, 2)),
        duty=duty,
        table=np.zeros((1, na, 2)),
        gains=np.zeros((na, 2)),
        iset=_int_settings(
            "muscle",
            engine.STIM_CPG if cpg is not None else engine.STIM_HELD,
            "bdf2",
            "exact",
            "analytic",
            energy_model,
            True,
            "thesis",
        ),
        fset=_float_settings(
            float(validation.positive("dt", dt, " s")),
            rescaled_w(),
            0.0,
            1.0,
            1.0,
            0.0,
            cpg_convergence=oscillators.a,
        ),
        cpg=oscillators.on,
        cpg_pairs=oscillators.pairs,
        cpg_nodes=oscillators.nodes,
        cpg_edges=oscillators.edges,
    )
    q0, v0 = _initial_state(link_table, na, n_sets, None, initial_angles, None, None, None)
    return call, q0, v0, oscillators


def still_start(links: np.ndarray, n_actuated: int, angles: ArrayLike) -> tuple:
    """(q0, v0) of one body of packed ``links`` at joint ``angles`` (n_joints_all,) rad, at
    rest in still water: its head moving so that the body has no momentum, as `simulate`
    starts one."""
    return _initial_state(links, n_actuated, 1, None, angles, None, None, None)


def _still_water_head_velocity(links: np.ndarray, q: np.ndarray, thetad: np.ndarray):
    """The head velocity (x', y', phi0') that gives the whole body, water's added mass
    included, zero linear and angular momentum: a body set moving in still water."""

    def momentum(qd):
        _, linear, angular = engine.energy_momentum(links, q, qd)
        return np.array([linear[0], linear[1], angular])

    joints_only = np.concatenate([np.zeros(3), thetad])
    columns = np.stack(
        [momentum(np.concatenate([np.eye(3)[k], np.zeros_like(thetad)])) for k in range(3)], axis=1
    )
    return np.linalg.solve(columns, -momentum(joints_only))


def _pack_stimulation(mode, stimulation, robot: Robot, n_steps: int, dt: float, max_lag: float):
    """(kind, onsets, duty, amplitude, frequency, table, table_t0) for the engine. A table
    (recorded or sampled stimulation) is sampled on the step grid from ``table_t0`` =
    -``max_lag`` (rounded up to a step) to the end, so that every set's delayed time
    t - time_lag falls inside it: a recorded EMG repeats (its first sample at t = 0, its
    period t_last - t_first), a sampled stimulation plays its first sample at t = 0 and is
    zero before it."""
    na = robot.n_joints
    empty = np.zeros((1, na, 2))
    if mode != "muscle":  # passive muscles, or joints driven without them
        return engine.STIM_TABLE, np.zeros((na, 2)), np.full(na, 0.5), 0.0, 1.0, empty, 0.0
    if isinstance(stimulation, CPG | tuple):
        first = stimulation if isinstance(stimulation, CPG) else stimulation[0]
        return engine.STIM_CPG, np.zeros((na, 2)), first.duty.copy(), 0.0, 1.0, empty, 0.0
    if isinstance(stimulation, ReconstructedEMG):
        if stimulation.n_joints != na:
            raise InputError(f"the EMG has {stimulation.n_joints} joints, the robot {na}.")
        onsets = np.ascontiguousarray(stimulation.onset_cycles)
        return (
            engine.STIM_BURSTS,
            onsets,
            np.ascontiguousarray(stimulation.duty_cycles),
            float(stimulation.amplitude),
            float(stimulation.frequency),
            empty,
            0.0,
        )
    n_before = math.ceil(max_lag / dt - 1e-9)
    time = (np.arange(n_before + n_steps + 1) - n_before) * dt
    if isinstance(stimulation, RecordedEMG):
        u = stimulation.at(stimulation.time[0] + time, periodic=True)
    elif isinstance(stimulation, Stimulation):
        sampled = RecordedEMG(stimulation.time, stimulation.u, "the stimulation")
        u = np.zeros((time.size, *stimulation.u.shape[1:]))
        u[n_before:] = sampled.at(stimulation.time[0] + time[n_before:])
    else:
        raise InputError(
            f"stimulation must be a ReconstructedEMG, RecordedEMG or Stimulation, "
            f"got {type(stimulation).__name__}."
        )
    if u.shape[1] != na:
        raise InputError(f"the stimulation has {u.shape[1]} joints, the robot {na}.")
    validation.in_closed("stimulation", u, 0.0, 1.0)
    return (
        engine.STIM_TABLE,
        np.zeros((na, 2)),
        np.full(na, 0.5),
        0.0,
        1.0,
        np.ascontiguousarray(u),
        float(time[0]),
    )
