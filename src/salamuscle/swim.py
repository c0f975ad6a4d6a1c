"""The main job: swim one robot with one set of muscle parameters, analyse the gait against
the salamander, and write the results folder (metrics, time series, figures, animation,
report). `salamuscle swim` is a thin layer over `prepare_swim` and `run_swim`."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salamuscle import __version__, analysis, validation
from salamuscle.emg import ReconstructedEMG
from salamuscle.errors import InputError
from salamuscle.joint import rescaled_w
from salamuscle.morphology import Robot
from salamuscle.output_folder import check_replaceable, write_staged
from salamuscle.parameter_file import write_parameters
from salamuscle.simulate import DEFAULT_DT, JointWave, MuscleParameters, Trajectory, simulate
from salamuscle.target import Target, thesis_target
from salamuscle.water import Water

RESULT_MARKER = "metrics.json"  # a folder holding it holds a swim result


@dataclass(frozen=True)
class SwimSetup:
    """Everything one swim needs, validated: the robot, one set of muscle parameters, the
    stimulation (reconstructed EMG at ``frequency`` Hz, delayed by the set's time lag),
    ``duration`` and ``dt`` (s), the water, the target and the analysis transient (s)."""

    robot: Robot
    params: MuscleParameters
    stimulation: ReconstructedEMG
    duration: float = 10.0
    dt: float = DEFAULT_DT
    water: Water = field(default_factory=Water)
    target: Target = field(default_factory=thesis_target)
    transient: float = analysis.DEFAULT_TRANSIENT
    animation: bool = True
    w: float | None = None

    @property
    def frequency(self) -> float:
        return self.stimulation.frequency


def prepare_swim(
    robot: Robot,
    params: MuscleParameters | None = None,
    frequency: float = 1.0,
    duration: float = 10.0,
    dt: float = DEFAULT_DT,
    water: Water | None = None,
    target: Target | None = None,
    transient: float = analysis.DEFAULT_TRANSIENT,
    animation: bool = True,
    w: float | None = None,
) -> SwimSetup:
    """Check every input before anything runs or is written; defaults are the thesis'
    robot test (F_max 30 N, l_opt 0.090 m, r 0.095 m on every joint, no time lag) and the
    robot's rescaled force-length width w (thesis eq. 3.4) unless ``w`` is given."""
    params = MuscleParameters.uniform(robot.n_joints) if params is None else params
    if params.n_sets != 1:
        raise InputError(f"a swim takes one parameter set, got {params.n_sets}.")
    if params.n_joints != robot.n_joints:
        raise InputError(
            f"the muscle parameters are for {params.n_joints} joints, "
            f"but robot {robot.name!r} has {robot.n_joints}."
        )
    duration = float(validation.positive("duration", duration, " s"))
    dt = float(validation.positive("dt", dt, " s"))
    transient = float(validation.at_least("transient", transient, 0.0, " s"))
    stimulation = ReconstructedEMG.for_robot(
        robot, frequency=frequency, time_lag=float(params.time_lag[0])
    )
    if duration - transient < 1.0 / frequency - 1e-9:
        raise InputError(
            f"the duration ({duration:g} s) must exceed the {transient:g} s transient by at "
            f"least one cycle ({1 / frequency:g} s at {frequency:g} Hz)."
        )
    if dt > 0.1 / frequency:
        raise InputError(f"dt ({dt:g} s) must be at most a tenth of a cycle.")
    target = thesis_target() if target is None else target
    if target.n_joints != robot.n_joints:
        raise InputError(
            f"the target has {target.n_joints} joints, robot {robot.name!r} {robot.n_joints}."
        )
    return SwimSetup(
        robot,
        params,
        stimulation,
        duration,
        dt,
        Water() if water is None else water,
        target,
        transient,
        animation,
        None if w is None else float(validation.positive("w", w)),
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
    extra_sections: tuple = (),
) -> SwimResult:
    """Simulate, analyse and write everything into ``out``. The files are written into a
    staging folder beside ``out`` and moved in only once all exist, so an interruption or
    an error leaves ``out`` as it was. ``progress`` is called with each stage's name;
    ``extra_sections`` (`salamuscle.report.html.Section`) go into the report after its
    first section (a fitting run's history, for instance)."""
    out = Path(out)
    check_replaceable(out, RESULT_MARKER, overwrite, "a swim result")
    robot, f = setup.robot, setup.frequency
    progress("simulating")
    traj = simulate(
        robot,
        setup.params,
        setup.stimulation,
        setup.duration,
        setup.dt,
        water=setup.water,
        w=setup.w,
    )
    if not traj.ok[0]:
        raise InputError("the simulation did not stay finite; try a smaller --dt.")
    progress("simulating the target angles")
    wave = JointWave(setup.target.amplitude_rad, setup.target.cumulative_phase_rad, f)
    ref_traj = simulate(
        robot,
        duration=setup.duration,
        dt=setup.dt,
        mode="prescribed",
        wave=wave,
        water=setup.water,
        record_muscles=False,
    )
    progress("analysing")
    u = setup.stimulation.at(traj.time)
    result = analysis.analyse(
        traj,
        robot,
        f,
        l_opt=setup.params.l_opt[0],
        target=setup.target,
        stimulation=u,
        transient=setup.transient,
    )
    reference = analysis.analyse(ref_traj, robot, f, target=setup.target, transient=setup.transient)

    moved = write_staged(
        out,
        lambda staging: _write_results(
            setup, traj, result, reference, staging, progress, list(extra_sections)
        ),
    )
    return SwimResult(setup, traj, result, reference, out, moved)


def _write_results(
    setup, traj, result, reference, folder: Path, progress, extra_sections
) -> list[Path]:
    from salamuscle.report import figures
    from salamuscle.report.animation import ffmpeg_available, write_animation
    from salamuscle.report.swim_page import write_swim_report

    robot, target = setup.robot, setup.target
    files = [
        _write_metrics(setup, result, reference, folder / "metrics.json"),
        write_parameters(setup.params, folder / "parameters.toml", comment="swim parameters"),
        _write_timeseries(setup, traj, folder / "timeseries.csv"),
    ]
    np.savez_compressed(
        folder / "trajectory.npz",
        **{k: getattr(traj, k) for k in traj.__dataclass_fields__ if k not in ("n_actuated", "dt")},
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
        "timing": figures.timing_figure(positions, result, fig_dir / "timing.png"),
        "working_zone": figures.working_zone_figure(
            result, rescaled_w() if setup.w is None else setup.w, fig_dir / "working_zones.png"
        ),
        "energy": figures.energy_figure(result, fig_dir / "energy.png"),
    }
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
    progress("writing the report")
    files.append(
        write_swim_report(
            setup, result, reference, figs, movies, folder / "report.html", extra_sections
        )
    )
    return files


def _lateral_positions_bl(robot: Robot) -> np.ndarray:
    """Positions (BL) of the lateral-displacement points: snout tip, joints, tail tip."""
    return np.concatenate(
        [[0.0], robot.joint_positions_bl, [robot.length / robot.reference_length]]
    )


def _write_metrics(setup: SwimSetup, result, reference, path: Path) -> Path:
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
        "target": setup.target.source,
        "parameters": {
            "f_max": p.f_max[0].tolist(),
            "l_opt": p.l_opt[0].tolist(),
            "r": p.r[0].tolist(),
            "time_lag": float(p.time_lag[0]),
        },
    }
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def _write_timeseries(setup: SwimSetup, traj: Trajectory, path: Path) -> Path:
    """One row per recorded instant (docs/formats.md)."""
    n = traj.n_actuated
    desired = setup.target.desired_angles(traj.time, setup.frequency)
    columns = {
        "time_s": traj.time,
        "head_x_m": traj.head_pose[0, :, 0],
        "head_y_m": traj.head_pose[0, :, 1],
        "heading_rad": traj.head_pose[0, :, 2],
    }
    for j in range(traj.joint_angles.shape[2]):
        columns[f"theta_{j + 1}_rad"] = traj.joint_angles[0, :, j]
    for j in range(n):
        columns[f"desired_{j + 1}_rad"] = desired[:, j]
    for name, array, unit in (
        ("activation", traj.activation, ""),
        ("force", traj.muscle_force, "_n"),
        ("length", traj.muscle_length, "_m"),
    ):
        for j in range(n):
            for side, label in ((0, "left"), (1, "right")):
                columns[f"{name}_{label}_{j + 1}{unit}"] = array[0, :, j, side]
    for j in range(n):
        columns[f"torque_{j + 1}_nm"] = traj.joint_torque[0, :, j]
    data = np.column_stack(list(columns.values()))
    np.savetxt(path, data, delimiter=",", header=",".join(columns), comments="", fmt="%.7g")
    return path
