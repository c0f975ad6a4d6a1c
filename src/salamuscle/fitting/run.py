"""A fitting run: its configuration, and the loop ask -> evaluate -> tell -> store.

Every iteration is stored with the optimiser's checkpoint before the next starts, so a run
stopped (Ctrl-C, after the current iteration) or killed (at any moment) resumes from its
last stored iteration and ends exactly where an uninterrupted run with the same seed ends:
the optimisers' state includes their random generators, and the engine is deterministic.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.base.version import __version__
from salamuscle.fitting import defaults
from salamuscle.fitting.executors import LocalExecutor
from salamuscle.fitting.objective import FITNESS, Objective
from salamuscle.fitting.optimizers import KINDS as OPTIMIZERS
from salamuscle.fitting.optimizers import make_optimizer, restore
from salamuscle.fitting.spaces import ParameterSpace, carried_parameters, load_space
from salamuscle.fitting.store import RunStore
from salamuscle.fitting.timing_objective import load_reference, pareto_front
from salamuscle.io.parameter_file import NAMED_SETS, load_parameters
from salamuscle.model import morphology
from salamuscle.model.emg import DEFAULT_EMG_WAVE_SPEED
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import Target, target_from_csv, thesis_target
from salamuscle.model.water import Water
from salamuscle.simulate import INTEGRATORS, default_step
from salamuscle.swim import SwimSetup, prepare_swim


@dataclass(frozen=True)
class FitConfig:
    """Everything that defines a run; stored with it as JSON. ``robot`` is a preset name or
    a robot TOML path, ``space`` a thesis space name or a space TOML path, ``target`` a
    target CSV path (None: thesis table 2.1). ``optimizer_options`` pass to the optimiser
    (PSO: topology, inertia, cognitive, social, max_velocity; CMA-ES: sigma0). ``w`` is the
    force-length width (None: the robot's rescaled w, thesis eq. 3.4). ``water`` holds
    `Water.with_options` changes to the default water, ``moment_arm`` the muscles' arm
    (`salamuscle.model.joint.moment_arm`), ``emg_wave_speed`` the speed of the reconstructed EMG's
    wave in BL per cycle (`salamuscle.model.emg.wave_speed_phase_lag_profile`; a store written
    before it existed reads as the default, 1). ``dt`` None is the robot's own swim step
    (`salamuscle.simulate.default_step`), resolved when the configuration is made, so the
    store keeps the step searched. ``timing_weight`` and ``timing_reference`` (a reference
    CSV, or None for the published fish onsets) add the timing term to the fitness
    (`salamuscle.fitting.timing_objective`); with a timing term the run also keeps the
    front of error against timing distance over every set it evaluated. ``motor_armature``
    (kg*m^2) fits the body with the robot's motors (docs/robot.md), and its report swims
    it so. ``frequencies`` (Hz; a CPG space) scores each set at each of them, its drive
    setting each, with the mean of the errors (`Objective.frequencies`); ``frequency`` must
    then be one of them (the one the report swims and the exported time lag is for).
    Empty: ``frequency`` alone. ``start`` (a named set or a parameter file; CMA-ES) is
    where the search starts (`start_point`)."""

    robot: str = "salamander"
    tail: bool = True
    space: str = "full"
    frequency: float = 1.0
    population: int = defaults.POPULATION
    iterations: int = defaults.ITERATIONS
    optimizer: str = defaults.OPTIMIZER
    seed: int = 0
    duration: float = analysis.DEFAULT_DURATION
    transient: float = analysis.DEFAULT_TRANSIENT
    dt: float | None = defaults.SEARCH_DT
    integrator: str = defaults.SEARCH_INTEGRATOR
    fitness: str = "inverse-error"
    target: str | None = None
    optimizer_options: dict = field(default_factory=dict)
    w: float | None = None
    limit_penalty: float = defaults.LIMIT_PENALTY
    water: dict = field(default_factory=dict)
    moment_arm: str = "thesis"
    emg_wave_speed: float = DEFAULT_EMG_WAVE_SPEED
    timing_weight: float = 0.0
    timing_reference: str | None = None
    motor_armature: float = 0.0
    frequencies: list[float] = field(default_factory=list)
    start: str | None = None

    def __post_init__(self) -> None:
        if self.start is not None and self.optimizer != "cmaes":
            raise InputError(
                f"a start sets CMA-ES's initial mean; optimizer {self.optimizer!r} has none."
            )
        if self.start is not None and "x0" in self.optimizer_options:
            raise InputError("give a start or optimizer option x0, not both.")
        if not isinstance(self.frequencies, list | tuple) or not all(
            isinstance(f, int | float) and not isinstance(f, bool) for f in self.frequencies
        ):
            raise InputError(
                f"frequencies must be a list of numbers (Hz), got {self.frequencies!r}."
            )
        object.__setattr__(self, "frequencies", [float(f) for f in self.frequencies])
        if self.frequencies and self.frequency not in self.frequencies:
            raise InputError(
                f"the frequency ({self.frequency:g} Hz, the one the report swims) must be one "
                f"of the scored frequencies {self.frequencies}."
            )
        if self.optimizer not in OPTIMIZERS:
            raise InputError(
                f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}."
            )
        if self.fitness not in FITNESS:
            raise InputError(f"fitness must be one of {', '.join(FITNESS)}, got {self.fitness!r}.")
        if self.integrator not in INTEGRATORS:
            raise InputError(
                f"integrator must be one of {', '.join(INTEGRATORS)}, got {self.integrator!r}."
            )
        for name in ("population", "iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{name} must be a whole number >= 1, got {value!r}.")
        if self.population < 2:
            raise InputError(f"population must be at least 2, got {self.population}.")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed must be a whole number >= 0, got {self.seed!r}.")
        if not (isinstance(self.timing_weight, int | float) and self.timing_weight >= 0):
            raise InputError(f"timing_weight must be a number >= 0, got {self.timing_weight!r}.")
        if self.timing_reference is not None and not self.timing_weight:
            raise InputError("a timing reference needs a timing weight above 0.")
        if self.dt is None:
            step = default_step(morphology.load_robot(self.robot, self.tail))
            object.__setattr__(self, "dt", step)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> FitConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(
                f"unknown run setting {unknown[0]!r}; allowed: {', '.join(sorted(known))}."
            )
        return cls(**data)

    def build(self) -> tuple[ParameterSpace, Objective]:
        """The space and objective this configuration describes (files are read here)."""
        robot = morphology.load_robot(self.robot, self.tail)
        space = load_space(self.space, robot, self.frequency)
        target: Target = (
            target_from_csv(self.target, self.frequency) if self.target else thesis_target()
        )
        objective = Objective(
            robot,
            space,
            target,
            duration=self.duration,
            transient=self.transient,
            dt=self.dt,
            integrator=self.integrator,
            fitness=self.fitness,
            w=self.w,
            limit_penalty=self.limit_penalty,
            water=Water().with_options(**self.water),
            moment_arm=self.moment_arm,
            emg_wave_speed=self.emg_wave_speed,
            timing_weight=self.timing_weight,
            timing_reference=load_reference(self.timing_reference) if self.timing_weight else None,
            motor_armature=self.motor_armature,
            frequencies=tuple(self.frequencies),
        )
        return space, objective

    def start_point(self, space: ParameterSpace, robot) -> np.ndarray | None:
        """The unit-box point (D,) of the ``start`` set (None: the box's centre): a parameter
        file for the robot, or a named set, carried along the body where it was made for
        another robot (`salamuscle.fitting.spaces.carried_parameters`); the CPG's
        dimensions at their centres."""
        if self.start is None:
            return None
        named = NAMED_SETS.get(self.start)
        if named is not None and named.robot is not None:
            source = morphology.preset(named.robot, named.tail)
            params = carried_parameters(named.parameters(source), source, robot)
        else:
            params = load_parameters(self.start, robot)[0]
        return space.encode(params)[0]

    def swim_setup(
        self,
        best_unit,
        *,
        animation: bool = False,
        params_source: str = "given",
        built: tuple[ParameterSpace, Objective] | None = None,
    ) -> SwimSetup:
        """The `salamuscle.swim.SwimSetup` of the unit-box point ``best_unit`` under this
        configuration: its robot, water, target, moment arm, w and EMG, over the run's
        duration and transient, at the default step (what `salamuscle report` and the
        timing study swim). ``built`` is this configuration's `build`, if the caller has
        it already."""
        space, objective = self.build() if built is None else built
        unit = np.asarray(best_unit, dtype=float)[None]
        tables = space.cpg_tables(unit)
        return prepare_swim(
            objective.robot,
            space.decode(unit),
            self.frequency,
            self.duration,
            water=objective.water,
            target=objective.target,
            transient=self.transient,
            animation=animation,
            w=self.w,
            params_source=params_source,
            moment_arm=objective.moment_arm,
            emg_wave_speed=objective.emg_wave_speed,
            motor_armature=objective.motor_armature,
            cpg=None if tables is None else objective.cpgs(tables, [self.frequency])[0],
        )


class UnstableSwarmWarning(UserWarning):
    """Most of an iteration's sets stopped being finite: the search step is too coarse for
    the robot, and the fit learns little."""


def swarm_failure(evaluation, iteration: int, config: FitConfig) -> str | None:
    """What to say of an iteration whose sets stopped being finite or oscillated at the
    step rate (error inf) in most of the swarm, None where most swam. ``iteration`` is
    1-based."""
    blown = int(np.count_nonzero(~np.isfinite(evaluation.error)))
    size = evaluation.error.size
    if 2 * blown <= size:
        return None
    return (
        f"{'all' if blown == size else blown} of the {size} sets of iteration {iteration} "
        "stopped being finite or oscillated at the step rate: robot "
        f"{config.robot!r}{'' if config.tail else ' without tail'} "
        f"does not swim stably at the search step of {config.dt * 1e3:g} ms with "
        f"{config.integrator}; a smaller --dt or --integrator bdf2 may (docs/fitting.md, "
        "'A fit that cannot swim')"
    )


@dataclass(frozen=True)
class IterationReport:
    """What the loop tells its progress callback after each iteration."""

    iteration: int  # 1-based
    iterations: int
    best_fitness: float
    mean_fitness: float
    wall_s: float
    best_error: float | None = None  # the best set's error (None: not known, resumed)


@dataclass(frozen=True)
class FitResult:
    """How a call to `run_fit` ended: ``status`` done or stopped, the best parameters."""

    name: str
    status: str
    iterations_done: int
    best_fitness: float
    best_unit: np.ndarray
    best_params: MuscleParameters


def _params_dict(params: MuscleParameters) -> dict:
    return {
        "f_max": params.f_max[0].tolist(),
        "l_opt": params.l_opt[0].tolist(),
        "r": params.r[0].tolist(),
        "time_lag": float(params.time_lag[0]),
    }


def best_parameters(config: FitConfig, best_unit) -> MuscleParameters:
    """The physical parameters of a stored unit-box point."""
    space, _ = config.build()
    return space.decode(np.asarray(best_unit, dtype=float)[None])


def run_fit(
    config: FitConfig | None,
    store: RunStore,
    name: str,
    *,
    resume: bool = False,
    executor=None,
    progress: Callable[[IterationReport], None] = lambda report: None,
    should_stop: Callable[[], bool] = lambda: False,
) -> FitResult:
    """Run (or, with ``resume``, continue) the run ``name`` in ``store``. A resumed run
    takes its stored configuration (``config`` is ignored). ``should_stop`` is asked after
    each stored iteration; when it says yes the run is marked stopped and returns.

    The first iteration in which most of the swarm stops being finite gives an
    `UnstableSwarmWarning`; one in which every set does is an InputError, after the run
    is marked stopped with the iterations before it kept (`swarm_failure`)."""
    executor = LocalExecutor() if executor is None else executor
    if resume:
        record = store.run(name)
        config = FitConfig.from_dict(record.config)
        if record.status == "done":
            raise InputError(f"run {name!r} is already done ({record.iterations} iterations).")
    elif config is None:
        raise InputError("a new run needs a configuration.")
    space, objective = config.build()
    saved = store.checkpoint(name) if resume else None
    if saved is not None:
        start, state = saved[0] + 1, saved[1]
        optimizer = restore(state)
    else:
        start = 0
        start_at = config.start_point(space, objective.robot)
        optimizer = make_optimizer(  # before the store: bad options leave no trace
            config.optimizer,
            space.dimension,
            config.population,
            config.seed,
            **config.optimizer_options,
            **({} if start_at is None else {"x0": start_at}),
        )
        if not resume:
            store.create_run(name, config.to_dict(), __version__, config.seed)
    store.set_status(name, "running")
    best_evaluation = store.run(name).best_evaluation if resume else None
    front = [] if best_evaluation is None else best_evaluation.get("front", [])
    warned = False
    for iteration in range(start, config.iterations):
        began = time.perf_counter()
        unit = optimizer.ask()
        evaluation = executor.evaluate(objective, unit)
        failure = swarm_failure(evaluation, iteration + 1, config)
        if failure is not None and not np.isfinite(evaluation.error).any():
            store.set_status(name, "stopped")
            raise InputError(
                f"run {name!r} stopped: {failure}; the store keeps its {iteration} finished "
                "iterations."
            )
        if failure is not None and not warned:
            warnings.warn(failure + ".", UnstableSwarmWarning, stacklevel=2)
            warned = True
        optimizer.tell(unit, -evaluation.fitness)
        leader = int(np.argmax(evaluation.fitness))
        if -evaluation.fitness[leader] == optimizer.best_cost:  # the best is of this swarm
            best_evaluation = evaluation.summary(leader, objective.frequencies)
        if config.timing_weight > 0:
            front = update_front(front, evaluation, unit)
            best_evaluation = {**(best_evaluation or {}), "front": front}
        best_params = space.decode(optimizer.best_x[None])
        mean_fitness = float(np.mean(evaluation.fitness))
        wall = time.perf_counter() - began
        store.save_iteration(
            name,
            iteration,
            -optimizer.best_cost,
            mean_fitness,
            optimizer.best_x,
            _params_dict(best_params),
            wall,
            optimizer.checkpoint(),
            best_evaluation,
        )
        progress(
            IterationReport(
                iteration + 1,
                config.iterations,
                -optimizer.best_cost,
                mean_fitness,
                wall,
                None if best_evaluation is None else best_evaluation["error"],
            )
        )
        if iteration + 1 < config.iterations and should_stop():
            store.set_status(name, "stopped")
            return _result(name, "stopped", iteration + 1, optimizer, space)
    store.set_status(name, "done")
    return _result(name, "done", config.iterations, optimizer, space)


def update_front(front: list[dict], evaluation, unit: np.ndarray) -> list[dict]:
    """The sets no other evaluated set beats in both the kinematic error and the timing
    distance: ``front`` (each ``error``, ``timing_distance``, ``unit``) and this swarm's,
    by error."""
    error = np.concatenate([[f["error"] for f in front], evaluation.error])
    timing = np.concatenate([[f["timing_distance"] for f in front], evaluation.timing_distance])
    units = [f["unit"] for f in front] + [u.tolist() for u in np.asarray(unit)]
    return [
        {"error": float(error[i]), "timing_distance": float(timing[i]), "unit": units[i]}
        for i in pareto_front(error, timing)
    ]


def _result(name, status, done, optimizer, space) -> FitResult:
    best = np.asarray(optimizer.best_x, dtype=float)
    return FitResult(name, status, done, -optimizer.best_cost, best, space.decode(best[None]))


def export_parameters(store: RunStore, name: str, path: str | Path) -> Path:
    """Write run ``name``'s best parameters as a `swim --params` file."""
    from salamuscle.io.parameter_file import write_parameters

    record = store.run(name)
    if record.best_unit is None:
        raise InputError(f"run {name!r} has no finished iteration yet.")
    config = FitConfig.from_dict(record.config)
    params = best_parameters(config, record.best_unit)
    space, _ = config.build()
    tables = space.cpg_tables(np.asarray(record.best_unit, dtype=float)[None])
    comment = (
        f"best parameters of run {name} after {record.iterations} iterations "
        f"(fitness {record.best_fitness:.6g}); robot {config.robot}"
        f"{'' if config.tail else ' without tail'}, space {config.space}, "
        f"{config.frequency:g} Hz, EMG wave {config.emg_wave_speed:g} BL/cycle"
        + (f"; scored at {config.frequencies} Hz" if config.frequencies else "")
    )
    return write_parameters(
        params,
        path,
        comment=comment,
        emg_wave_speed=config.emg_wave_speed,
        cpg=None if tables is None else tables[0],
    )
