"""The `salamuscle` command line: a thin typer app over the public API."""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from salamuscle import __version__, emg, joint, morphology, reference, water
from salamuscle.errors import InputError
from salamuscle.simulate import DEFAULT_DT

app = typer.Typer(
    help="Neuromechanics of salamander swimming with virtual Hill muscles.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
# Piped output (CI logs, files) gets room for the tables instead of rich's 80 columns.
console = Console(width=None if sys.stdout.isatty() else 120)
errors = Console(stderr=True, soft_wrap=True)

RobotOption = Annotated[
    str,
    typer.Option(help=f"Robot preset ({', '.join(morphology.PRESETS)}) or a robot .toml file."),
]
NoTailOption = Annotated[bool, typer.Option("--no-tail", help="Take the plastic tail off.")]
OutOption = Annotated[Path, typer.Option("--out", help="Output folder (created if needed).")]


def _clean_errors(command):
    """Print an `InputError` as one sentence and exit 2, without a traceback; Ctrl-C exits
    130 (commands write their files only once complete)."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except InputError as exc:
            errors.print(f"[bold red]error:[/] {exc}", highlight=False)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            errors.print("interrupted; the output folder was left as it was.", highlight=False)
            raise typer.Exit(130) from None

    return wrapper


def _version(value: bool) -> None:
    if value:
        console.print(f"salamuscle {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """Neuromechanics of salamander swimming with virtual Hill muscles."""


@app.command()
@_clean_errors
def info() -> None:
    """Print the robot presets and the reference tables of the thesis."""
    presets = Table(title="Robot presets")
    for col in (
        "preset",
        "modules",
        "joints",
        "length m",
        "mass kg",
        "tail springs",
        "joints at BL",
    ):
        presets.add_column(col, no_wrap=True)
    for name in morphology.PRESETS:
        robot = morphology.preset(name)
        tail = str(len(robot.tail.segments)) if robot.tail else "none"
        bl = robot.joint_positions_bl
        positions = f"{bl[0]:.3f} .. {bl[-1]:.3f}"
        presets.add_row(
            name,
            str(len(robot.modules)),
            str(robot.n_joints),
            f"{robot.length:.3f}",
            f"{robot.mass:.3f}",
            tail,
            positions,
        )
    console.print(presets)

    target = reference.target_kinematics()
    kin = Table(title="Target kinematics at 1 Hz", caption=target.source)
    kin.add_column("rad", no_wrap=True)
    for j in target.joint:
        kin.add_column(f"j{j}", justify="right")
    for label, values in (
        ("amplitude (max-min)/2", target.amplitude_max_rad),
        ("amplitude, sine fit", target.amplitude_sinefit_rad),
        ("lag to previous joint", target.phase_lag_rad),
    ):
        kin.add_row(label, *("-" if np.isnan(v) else f"{v:.3f}" for v in values))
    console.print(kin)

    duty = reference.delvolve_duty_cycles()
    positions, mean = duty.mean_by_position()
    svl_per_bl = reference.morphometrics().svl_per_bl
    dc = Table(title="EMG duty cycles (mean of the three tables)", caption=duty.source)
    for col in ("position (SVL)", "position (BL)", "tables", "duty cycle"):
        dc.add_column(col, justify="right")
    for p, m in zip(positions, mean, strict=True):
        count = int(np.sum(duty.position_svl == p))
        dc.add_row(f"{p:g}", f"{p * svl_per_bl:.3f}", str(count), f"{m:.3f}")
    console.print(dc)

    profiles = Table(title="Joint profiles")
    profiles.add_column("profile", no_wrap=True)
    for j in range(1, 11):
        profiles.add_column(str(j), justify="right", no_wrap=True)
    tail = reference.tail_spring_constants()
    profiles.add_row("tail k, N*m/rad", *(f"{v:.2f}" for v in tail.value))
    profiles.add_row("width (r)", *(f"{v:.3f}" for v in reference.width_profile().value))
    profiles.add_row("weight (F_max)", *(f"{v:.3f}" for v in reference.weight_profile().value))
    console.print(profiles)
    widths = reference.shaped_widths()
    console.print(
        "shaped robot widths (cm), "
        + ", ".join(
            f"{seg}: {v * 100:.1f}" for seg, v in zip(widths.segment, widths.width_m, strict=True)
        )
    )
    console.print(
        f"SVL/BL = {svl_per_bl:.4f}; robot w = {joint.rescaled_w():.3f} "
        f"(thesis eq. 3.4 over {joint.REAL_ANGLE_RANGE[0]}-{joint.REAL_ANGLE_RANGE[1]} rad)"
    )


@app.command("emg")
@_clean_errors
def emg_command(
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    frequency: Annotated[float, typer.Option(help="Swimming frequency (Hz).")] = 1.0,
    duration: Annotated[float, typer.Option(help="Length of the plot (s).")] = 2.0,
    dt: Annotated[float, typer.Option(help="Sampling step (s).")] = 0.001,
    time_lag: Annotated[float, typer.Option(help="Global delay of every channel (s).")] = 0.0,
    amplitude: Annotated[float, typer.Option(help="Burst amplitude, 0..1.")] = emg.BURST_AMPLITUDE,
    phase_lags: Annotated[
        Path | None, typer.Option(help="CSV of position_bl, lag_cycles (default: 1 cycle/BL).")
    ] = None,
    duty_cycles: Annotated[
        Path | None,
        typer.Option(help="CSV of position_bl, duty_cycle (default: Delvolve's, thesis A.4)."),
    ] = None,
    recorded: Annotated[
        Path | None,
        typer.Option(help="Plot this recorded EMG CSV instead (time, left_j, right_j)."),
    ] = None,
    out: OutOption = Path("out"),
) -> None:
    """Write the stimulation of every joint as emg.png and emg.csv (thesis fig 2.16)."""
    from salamuscle.report.curves import emg_figure

    body = morphology.load_robot(robot, tail=not no_tail)
    if recorded is not None:
        record = emg.RecordedEMG.from_csv(recorded, n_joints=body.n_joints)
        stimulation = record.resample(dt, duration=min(duration, record.time[-1] - record.time[0]))
        title = f"Recorded EMG: {recorded.name}"
    else:
        lag = (
            emg.phase_lag_profile_from_csv(phase_lags)
            if phase_lags
            else emg.default_phase_lag_profile()
        )
        duty = (
            emg.duty_cycle_profile_from_csv(duty_cycles)
            if duty_cycles
            else emg.duty_cycle_profile()
        )
        pattern = emg.ReconstructedEMG.for_robot(
            body,
            frequency=frequency,
            amplitude=amplitude,
            time_lag=time_lag,
            phase_lag=lag,
            duty_cycle=duty,
        )
        stimulation = pattern.sample(duration, dt)
        title = f"Reconstructed EMG, {body.name}, {frequency:g} Hz"
    figure = emg_figure(stimulation, out / "emg.png", title)
    table = out / "emg.csv"
    header = ["time"] + [
        f"{side}_{j}" for j in range(1, stimulation.n_joints + 1) for side in ("left", "right")
    ]
    data = np.column_stack([stimulation.time, stimulation.u.reshape(stimulation.time.size, -1)])
    np.savetxt(table, data, delimiter=",", header=",".join(header), comments="", fmt="%.6g")
    console.print(f"wrote {figure} and {table}")


@app.command("muscle-curves")
@_clean_errors
def muscle_curves(
    w: Annotated[
        float | None, typer.Option(help="Force-length width w (default: the robot's, eq. 3.4).")
    ] = None,
    f_max: Annotated[
        float, typer.Option(help="Maximal force F_max (N); 1 reads as F/F_max.")
    ] = 1.0,
    l_opt: Annotated[float, typer.Option(help="Optimal length l_opt (m).")] = 0.095,
    out: OutOption = Path("out"),
) -> None:
    """Write the muscle properties and the w rescaling as PNG (thesis figs 3.20, 3.27, 3.28)."""
    from salamuscle import validation
    from salamuscle.report.curves import muscle_curve_figures

    if w is not None:
        validation.positive("w", w)
    validation.at_least("f_max", f_max, 0.0, " N")
    validation.positive("l_opt", l_opt, " m")
    for path in muscle_curve_figures(out, w, f_max=f_max, l_opt=l_opt):
        console.print(f"wrote {path}")


def _water(options: list[str]) -> water.Water:
    changes = {}
    for option in options:
        key, sep, value = option.partition("=")
        try:
            if not sep:
                raise ValueError
            changes[key.strip()] = float(value)
        except ValueError:
            raise InputError(
                f"--water takes NAME=NUMBER (e.g. body_normal_drag=3.1), got {option!r}."
            ) from None
    return water.Water().with_options(**changes)


@app.command()
@_clean_errors
def swim(
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    frequency: Annotated[float, typer.Option(help="Swimming (EMG) frequency (Hz).")] = 1.0,
    duration: Annotated[float, typer.Option(help="Simulated time (s).")] = 10.0,
    dt: Annotated[float, typer.Option(help="Integration step (s).")] = DEFAULT_DT,
    params: Annotated[
        Path | None,
        typer.Option(
            help="Muscle parameter TOML (f_max, l_opt, r, time_lag); default: the "
            "thesis' robot test, 30 N, 0.090 m, 0.095 m."
        ),
    ] = None,
    target: Annotated[
        Path | None,
        typer.Option(
            help="Target kinematics CSV (joint, amplitude_rad, phase_lag_rad); "
            "default: thesis table 2.1."
        ),
    ] = None,
    transient: Annotated[float, typer.Option(help="Time left out of the analysis (s).")] = 5.0,
    water_option: Annotated[
        list[str] | None,
        typer.Option(
            "--water",
            help="A water coefficient NAME=VALUE, repeatable: density or "
            "<head|body|tail>_<normal_drag|tangential_drag|added_mass>.",
        ),
    ] = None,
    animation: Annotated[
        bool, typer.Option("--animation/--no-animation", help="Write the animation.")
    ] = True,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an earlier result in the folder.")
    ] = False,
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("swim"),
) -> None:
    """Swim the robot with virtual muscles and compare its gait with the salamander's."""
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from salamuscle.parameter_file import read_parameters
    from salamuscle.swim import check_output_folder, prepare_swim, run_swim
    from salamuscle.target import target_from_csv

    body = morphology.load_robot(robot, tail=not no_tail)
    setup = prepare_swim(
        body,
        read_parameters(params, body.n_joints) if params else None,
        frequency,
        duration,
        dt,
        _water(water_option or []),
        target_from_csv(target, frequency) if target else None,
        transient,
        animation,
    )
    check_output_folder(out, overwrite)
    columns = (SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=not console.is_terminal) as bar:
        task = bar.add_task("starting (the first run compiles the engine, about a minute)")

        def progress(stage: str) -> None:
            bar.update(task, description=stage)

        result = run_swim(setup, out, overwrite, progress)
    console.print(_swim_table(result))
    console.print(f"wrote {len(result.files)} files into {result.out}/ (report.html)")


def _swim_table(result) -> Table:
    r, target = result.result, result.setup.target
    table = Table(
        title=f"Swimming of robot {result.setup.robot.name!r} against the salamander",
        caption="salamander: thesis table 2.1; lateral displacement: the robot with the "
        "target angles imposed (the thesis gives no salamander numbers)",
    )
    for col in (
        "point",
        "amplitude rad",
        "salamander",
        "lag rad",
        "salamander",
        "lateral BL",
        "target angles",
    ):
        table.add_column(col, justify="right")
    n = r.amplitude_rad.size
    lag = np.concatenate([[np.nan], r.phase_lag_rad])
    ref = result.reference.lateral_displacement_bl
    for i in range(n + 2):
        j = i - 1  # points 1..n are the joints
        joint_cells = ["", "", "", ""]
        if 0 <= j < n:
            joint_cells = [
                f"{r.amplitude_rad[j]:.3f}",
                f"{target.amplitude_rad[j]:.3f}",
                "-" if j == 0 else f"{lag[j]:.2f}",
                "-" if j == 0 else f"{target.phase_lag_rad[j]:.2f}",
            ]
        label = {0: "0 snout tip", n + 1: f"{n + 1} tail tip"}.get(i, f"{i} joint")
        table.add_row(label, *joint_cells, f"{r.lateral_displacement_bl[i]:.3f}", f"{ref[i]:.3f}")
    table.add_section()
    ref_r = result.reference
    for label, ours, theirs in (
        ("speed U BL/s", r.speed_bl_per_s, ref_r.speed_bl_per_s),
        ("wave speed V BL/s", r.wave_speed_bl_per_s, ref_r.wave_speed_bl_per_s),
        ("U/V", r.efficiency, ref_r.efficiency),
        ("Froude efficiency", r.froude_efficiency, ref_r.froude_efficiency),
        ("error", r.error, ref_r.error),
    ):
        table.add_row(label, f"{ours:.3f}", "", "", "", "", f"{theirs:.3f}")
    return table
