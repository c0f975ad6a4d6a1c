"""The main job: swim one robot with one set of muscle parameters, analyse the gait against
the salamander, and write the results folder (metrics, time series, figures, animation,
report). `salamuscle swim` is a thin layer over `prepare_swim` and `run_swim`."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.base.version import __version__
from salamuscle.io.output_folder import check_replaceable, write_staged
from salamuscle.io.parameter_file import default_set, write_parameters
from salamuscle.model.cpg import CPG
from salamuscle.model.emg import (
    DEFAULT_EMG_WAVE_SPEED,
    ReconstructedEMG,
    check_emg_wave_speed,
    check_time_lag,
)
from salamuscle.model.joint import check_moment_arm, rescaled_w
from salamuscle.model.morphology import Robot
from salamuscle.model.parameters import MuscleParameters
from salamuscle.model.target import Target, target_for_robot, thesis_target
from salamuscle.model.water import Water, link_hydrodynamics
from salamuscle.reference import published_emg_timing
from salamuscle.simulate import DEFAULT_DT, Trajectory, default_step, simulate

RESULT_MARKER = "metrics.json"  # a folder holding it holds a swim result
# A swim whose speed or amplitudes move by more than this (relative) when its step halves
# is refused: its numbers are the step's, not the model's. The default step moves the
# salamander's by 0.1 % or less (docs/engine.md), the realistic-30 robot's at BDF2 0.25 ms
# by tens of per cent.
STEP_CHECK_TOLERANCE = 0.03


@dataclass(frozen=True)
class SwimSetup:
    """Everything one swim needs, validated: the robot, one set of muscle parameters and
    where it came from (``params_source``: a named set, a file, ...), the stimulation
    (reconstructed EMG at ``frequency`` Hz, which the engine delays by the set's time lag),
    ``duration`` and ``dt`` (s), the water, the target, the analysis transient (s), the
    muscles' moment arm (`salamuscle.model.joint.moment_arm`), whether the swim is checked
    against the same swim at half the step (`check_step`), and the EMG wave speed (BL per
    cycle) the stimulation was built with, which the swim's parameters.toml records so that
    the set is swum again, or driven on the robot, with the same EMG; ``motor_armature``
    (kg*m^2) the motors' rotor inertia added at each actuated joint (0: the thesis' Webots
    body; the robot's modules have one, docs/robot.md). With a ``cpg``
    (`salamuscle.model.cpg`), its oscillators stimulate the muscles instead of the
    reconstructed EMG, and the swim is analysed at the frequency they beat at."""

    robot: Robot
    params: MuscleParameters
    stimulation: ReconstructedEMG
    duration: float = analysis.DEFAULT_DURATION
    dt: float = DEFAULT_DT
    water: Water = field(default_factory=Water)
    target: Target = field(default_factory=thesis_target)
    transient: float = analysis.DEFAULT_TRANSIENT
    animation: bool = True
    w: float | None = None
    params_source: str = "given"
    moment_arm: str = "thesis"
    step_check: bool = True
    emg_wave_speed: float = DEFAULT_EMG_WAVE_SPEED
    motor_armature: float = 0.0
    cpg: CPG | None = None

    @property
    def frequency(self) -> float:
        """The EMG's frequency, or the CPG's intrinsic one (Hz)."""
        return self.stimulation.frequency if self.cpg is None else self.cpg.frequency

    @property
    def drive(self) -> ReconstructedEMG | CPG:
        """What stimulates the muscles: the CPG if there is one, else the EMG."""
        return self.stimulation if self.cpg is None else self.cpg


def prepare_swim(
    robot: Robot,
    params: MuscleParameters | None = None,
    frequency: float = 1.0,
    duration: float = analysis.DEFAULT_DURATION,
    dt: float | None = None,
    water: Water | None = None,
    target: Target | None = None,
    transient: float = analysis.DEFAULT_TRANSIENT,
    animation: bool = True,
    w: float | None = None,
    params_source: str = "given",
    moment_arm: str = "thesis",
    emg_wave_speed: float = DEFAULT_EMG_WAVE_SPEED,
    step_check: bool = True,
    motor_armature: float = 0.0,
    cpg: CPG | None = None,
) -> SwimSetup:
    """Check every input before anything runs or is written. Without ``params``, the
    packaged set `salamuscle.io.parameter_file.default_set` picks: the ``fitted`` one for the
    salamander robot with its tail at 1 Hz, the thesis' robot-test muscles elsewhere. The
    force-length width w is the robot's rescaled one (thesis eq. 3.4) unless given. The
    reconstructed EMG's wave travels ``emg_wave_speed`` BL per cycle (built as the fitting
    objective builds it, `ReconstructedEMG.for_robot`). ``dt`` defaults to the robot's
    step (`salamuscle.simulate.default_step`). A ``cpg`` replaces the EMG; its intrinsic
    frequency is then the swim's ``frequency``."""
    if cpg is not None:
        if not isinstance(cpg, CPG):
            raise InputError(f"cpg must be a CPG, got {type(cpg).__name__}.")
        if cpg.n_joints != robot.n_joints:
            raise InputError(f"the CPG has {cpg.n_joints} joints, the robot {robot.n_joints}.")
        frequency = cpg.frequency
        if frequency <= 0.0:
            raise InputError(
                "the CPG's drive lies outside its mapping's range: its oscillators stand still."
            )
    if params is None:
        named = default_set(robot, float(validation.positive("frequency", frequency, " Hz")))
        params, params_source = named.parameters(robot), named.name
    if params.n_sets != 1:
        raise InputError(f"a swim takes one parameter set, got {params.n_sets}.")
    if params.n_joints != robot.n_joints:
        raise InputError(
            f"the muscle parameters are for {params.n_joints} joints, "
            f"but robot {robot.name!r} has {robot.n_joints}."
        )
    duration = float(validation.positive("duration", duration, " s"))
    dt = float(validation.positive("dt", default_step(robot) if dt is None else dt, " s"))
    transient = float(validation.at_least("transient", transient, 0.0, " s"))
    stimulation = ReconstructedEMG.for_robot(robot, emg_wave_speed, frequency=frequency)
    check_time_lag(params.time_lag[0], frequency)
    if duration - transient < 1.0 / frequency - 1e-9:
        raise InputError(
            f"the duration ({duration:g} s) must exceed the {transient:g} s transient by at "
            f"least one cycle ({1 / frequency:g} s at {frequency:g} Hz)."
        )
    if dt > 0.1 / frequency:
        raise InputError(f"dt ({dt:g} s) must be at most a tenth of a cycle.")
    # One rule with the fitting objective: table 2.1 (or an 8-joint CSV) is carried along
    # the body to a robot with other joints; a target that cannot be is refused.
    target = target_for_robot(robot, target)
    water = Water() if water is None else water
    link_hydrodynamics(robot, water)  # what the engine would refuse, refused before it runs
    check_moment_arm(moment_arm)
    return SwimSetup(
        robot,
        params,
        stimulation,
        duration,
        dt,
        water,
        target,
        transient,
        animation,
        None if w is None else float(validation.positive("w", w)),
        params_source,
        moment_arm,
        bool(step_check),
        check_emg_wave_speed(emg_wave_speed),
        float(validation.at_least("motor armature", motor_armature, 0.0, " kg*m^2")),
        cpg,
    )


@dataclass(frozen=True)
class SwimResult:
    """The run's trajectory and analysis, the same analysis of the robot with the target
    angles imposed (``reference``: what the body does if it swims exactly like the
    salamander), and the folder the results were written to."""

    setup: SwimSetup
    trajectory: Trajectory
    result: analysis.SwimAnalysis
    reference: analysis.SwimAnalysis
    out: Path
    files: list[Path]


def run_swim(
    setup: SwimSetup,
    out: Path,
    overwrite: bool = False,
    progress: Callable[[str], None] = lambda stage: None,
    extra_sections: Callable[[Path, analysis.SwimAnalysis], list] | None = None,
) -> SwimResult:
    """Simulate, analyse and write everything into ``out``. The files are written into a
    staging folder beside ``out`` and moved in only once all exist, so an interruption or
    an error leaves ``out`` as it was. ``progress`` is called with each stage's name;
    ``extra_sections(folder, analysis)``, given the staging folder and the swim's analysis,
    returns `salamuscle.report.html.Section` s for the report, after its first section (a
    fitting run's history, for instance; files it writes belong under ``folder``)."""
    out = Path(out)
    check_replaceable(out, RESULT_MARKER, overwrite, "a swim result")
    return write_swim(setup, _simulate(setup, progress), out, overwrite, progress, extra_sections)


def write_swim(
    setup: SwimSetup,
    traj: Trajectory,
    out: Path,
    overwrite: bool = False,
    progress: Callable[[str], None] = lambda stage: None,
    extra_sections: Callable[[Path, analysis.SwimAnalysis], list] | None = None,
) -> SwimResult:
    """Analyse a swim's trajectory ``traj`` (set 0; simulated, or emulated behind the
    robot's bus) and write its results into ``out``, as `run_swim` does."""
    out = Path(out)
    check_replaceable(out, RESULT_MARKER, overwrite, "a swim result")
    result, reference = analyse_swim(setup, traj, progress)
    moved = write_staged(
        out,
        lambda staging: _write_results(
            setup,
            traj,
            result,
            reference,
            staging,
            progress,
            [] if extra_sections is None else list(extra_sections(staging, result)),
        ),
    )
    return SwimResult(setup, traj, result, reference, out, moved)


def simulate_swim(
    setup: SwimSetup, progress: Callable[[str], None] = lambda stage: None
) -> tuple[Trajectory, analysis.SwimAnalysis, analysis.SwimAnalysis]:
    """The swim's trajectory and analysis, and the analysis of the robot with the target
    angles imposed; nothing is written."""
    traj = _simulate(setup, progress)
    return (traj, *analyse_swim(setup, traj, progress))


def _simulate(setup: SwimSetup, progress: Callable[[str], None]) -> Trajectory:
    progress("simulating")
    traj = _run(setup, setup.dt)
    if traj.ok[0] and traj.rang[0]:
        raise InputError(
            f"the swim oscillated at the step rate for {traj.step_oscillation[0]:.3g} s at dt "
            f"{setup.dt * 1e3:g} ms: its numbers would be the integrator's; try a smaller --dt."
        )
    if setup.step_check and traj.ok[0]:
        progress("checking the step")
        check_step(setup, traj)
    return traj


def _run(setup: SwimSetup, dt: float) -> Trajectory:
    return simulate(
        setup.robot,
        setup.params,
        setup.drive,
        setup.duration,
        dt,
        water=setup.water,
        w=setup.w,
        moment_arm=setup.moment_arm,
        motor_armature=setup.motor_armature,
    )


def check_step(setup: SwimSetup, traj: Trajectory) -> None:
    """Refuse ``traj`` (the swim of ``setup``) if its speed or joint amplitudes over the
    analysis window move by more than `STEP_CHECK_TOLERANCE` when the step halves: a
    stable step is not always an accurate one, and such numbers would be the step's."""
    finer = _run(setup, 0.5 * setup.dt)
    dt_ms = f"{setup.dt * 1e3:g} ms"
    if not finer.ok[0]:
        raise InputError(
            f"the swim stayed finite at dt {dt_ms} but not at half of it; its numbers are "
            "not to be trusted: try a smaller --dt."
        )
    options = {"transient": setup.transient, "frequency": swimming_frequency(setup, traj)}
    coarse, fine = analysis.analyse(traj, **options)[0], analysis.analyse(finer, **options)[0]
    speed_change = abs(coarse.speed_bl_per_s - fine.speed_bl_per_s) / max(
        abs(fine.speed_bl_per_s), 0.01
    )
    amplitude_change = np.max(np.abs(coarse.amplitude_rad - fine.amplitude_rad)) / max(
        np.max(fine.amplitude_rad), 0.01
    )
    if max(speed_change, amplitude_change) > STEP_CHECK_TOLERANCE:
        raise InputError(
            f"the swim depends on its step: at dt {dt_ms} and half of it the speed is "
            f"{coarse.speed_bl_per_s:.4g} and {fine.speed_bl_per_s:.4g} BL/s and the joint "
            f"amplitudes differ by up to {amplitude_change:.0%} of the largest; give a "
            "smaller --dt (or --no-step-check to keep the numbers anyway)."
        )


def analyse_swim(
    setup: SwimSetup, traj: Trajectory, progress: Callable[[str], None] = lambda stage: None
) -> tuple[analysis.SwimAnalysis, analysis.SwimAnalysis]:
    """The analysis of set 0 of ``traj`` and that of the robot with the target angles
    imposed (simulated here, in the same water)."""
    if not traj.ok[0]:
        raise InputError("the simulation did not stay finite; try a smaller --dt.")
    progress("simulating the target angles")
    ref_traj = simulate(
        setup.robot,
        duration=setup.duration,
        dt=setup.dt,
        mode="prescribed",
        wave=setup.target.joint_wave(setup.frequency),
        water=setup.water,
        record_muscles=False,
    )
    progress("analysing")
    frequency = swimming_frequency(setup, traj)
    result = analysis.analyse(
        traj, target=setup.target, transient=setup.transient, frequency=frequency
    )[0]
    reference = analysis.analyse(ref_traj, target=setup.target, transient=setup.transient)[0]
    return result, reference


def swimming_frequency(setup: SwimSetup, traj: Trajectory) -> float:
    """The frequency (Hz) the swim is analysed at: the EMG's, or the one set 0's CPG beat
    at over the run's second half (its intrinsic one unless feedback moved it)."""
    return setup.frequency if setup.cpg is None else traj.beat_frequency(setup.frequency)


def _write_results(
    setup, traj, result, reference, folder: Path, progress, extra_sections
) -> list[Path]:
    from salamuscle.report import figures
    from salamuscle.report.animation import ffmpeg_available, write_animation
    from salamuscle.report.swim_page import write_swim_report

    robot, target = setup.robot, setup.target
    frequency = swimming_frequency(setup, traj)
    files = [
        _write_metrics(setup, result, reference, frequency, folder / "metrics.json"),
        write_parameters(
            setup.params,
            folder / "parameters.toml",
            comment="swim parameters",
            emg_wave_speed=setup.emg_wave_speed,
        ),
        _write_timeseries(setup, traj, folder / "timeseries.csv"),
    ]
    np.savez_compressed(
        folder / "trajectory.npz",
        time=traj.time,
        **{name: getattr(traj, name) for name in Trajectory.SET_ARRAYS},
    )
    files.append(folder / "trajectory.npz")

    progress("drawing figures")
    positions = robot.joint_positions_bl
    lateral_x = _lateral_positions_bl(robot)
    fig_dir = folder / "figures"
    desired = target.desired_angles(traj.time, setup.frequency)
    figs = {
        "angles": figures.angles_figure(
            traj.time,
            traj.actuated_angles[0],
            desired,
            fig_dir / "angles.png",
            result.window_start_s,
        ),
        "amplitude": figures.amplitude_figure(positions, result, target, fig_dir / "amplitude.png"),
        "phase_lag": figures.phase_lag_figure(positions, result, target, fig_dir / "phase_lag.png"),
        "lateral": figures.lateral_displacement_figure(
            lateral_x,
            result,
            fig_dir / "lateral_displacement.png",
            reference.lateral_displacement_bl,
            "target angles imposed on this robot",
        ),
        "timing": figures.timing_figure(
            positions, result, fig_dir / "timing.png", published_emg_timing()
        ),
        "working_zone": figures.working_zone_figure(
            result, rescaled_w() if setup.w is None else setup.w, fig_dir / "working_zones.png"
        ),
        "energy": figures.energy_figure(result, fig_dir / "energy.png"),
    }
    if setup.cpg is not None and traj.oscillators is not None:
        from salamuscle.report.cpg_figures import oscillators_figure

        figs["cpg"] = oscillators_figure(
            traj.time, traj.oscillators[0], traj.stimulation[0], setup.cpg, fig_dir / "cpg.png"
        )
    files += list(figs.values())
    movies = []
    if setup.animation:
        progress("animating")
        start = result.window_start_s
        movies.append(
            write_animation(traj, robot, folder / "animation.gif", start=start, seconds=5)
        )
        if ffmpeg_available():
            movies.append(write_animation(traj, robot, folder / "animation.mp4", start=start))
        files += movies
    files += [figure.path for section in extra_sections for figure in section.figures]
    progress("writing the report")
    files.append(
        write_swim_report(
            setup,
            result,
            reference,
            figs,
            movies,
            folder / "report.html",
            extra_sections,
            frequency,
        )
    )
    return files


def _lateral_positions_bl(robot: Robot) -> np.ndarray:
    """Positions (BL) of the lateral-displacement points: snout tip, joints, tail tip."""
    return np.concatenate(
        [[0.0], robot.joint_positions_bl, [robot.length / robot.reference_length]]
    )


def _write_metrics(setup: SwimSetup, result, reference, frequency: float, path: Path) -> Path:
    data = result.metrics()
    data["reference_target_angles_imposed"] = {
        k: reference.metrics()[k]
        for k in (
            "lateral_displacement_bl",
            "speed_bl_per_s",
            "wave_speed_bl_per_s",
            "efficiency",
            "froude_efficiency",
        )
    }
    p = setup.params
    data["run"] = {
        "salamuscle_version": __version__,
        "robot": setup.robot.name,
        "frequency_hz": setup.frequency,
        "duration_s": setup.duration,
        "dt_s": setup.dt,
        "transient_s": setup.transient,
        "w": rescaled_w() if setup.w is None else setup.w,
        "moment_arm": setup.moment_arm,
        "motor_armature_kg_m2": setup.motor_armature,
        "water_reactive": setup.water.reactive,
        "target": setup.target.source,
        "parameters": {
            "source": setup.params_source,
            "f_max": p.f_max[0].tolist(),
            "l_opt": p.l_opt[0].tolist(),
            "r": p.r[0].tolist(),
            "time_lag": float(p.time_lag[0]),
        },
    }
    if setup.cpg is not None:
        data["run"]["cpg"] = setup.cpg.summary(frequency)
    if p.has_tissue:
        data["run"]["parameters"]["tissue_stiffness"] = p.tissue_stiffness[0].tolist()
        data["run"]["parameters"]["tissue_damping"] = p.tissue_damping[0].tolist()
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def _write_timeseries(setup: SwimSetup, traj: Trajectory, path: Path) -> Path:
    """One row per recorded instant (docs/formats.md): the trajectory's table, with the
    target's desired angle of every joint after the joint angles."""
    table = traj.table()
    desired = setup.target.desired_angles(traj.time, setup.frequency)
    at = table.columns.get_loc(f"theta_{traj.joint_angles.shape[2]}_rad") + 1
    for j in reversed(range(traj.n_actuated)):
        table.insert(at, f"desired_{j + 1}_rad", desired[:, j])
    table.to_csv(path, index=False, float_format="%.7g")
    return path
