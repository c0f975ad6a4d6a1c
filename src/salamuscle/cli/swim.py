"""`salamuscle swim`: the main job."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from salamuscle.cli.app import (
    AnimationOption,
    MomentArmOption,
    MotorArmatureOption,
    NoTailOption,
    OverwriteOption,
    RobotOption,
    WaterOption,
    app,
    clean_errors,
    console,
    water_options,
)
from salamuscle.model import morphology, water
from salamuscle.simulate import DEFAULT_DT


@app.command()
@clean_errors
def swim(
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    frequency: Annotated[float, typer.Option(help="Swimming (EMG) frequency (Hz).")] = 1.0,
    duration: Annotated[float, typer.Option(help="Simulated time (s).")] = 10.0,
    dt: Annotated[
        float | None,
        typer.Option(
            help=f"Integration step (s); default {DEFAULT_DT:g}, or the robot's own where its "
            "body needs a finer one (realistic-30: 0.00025, fish: 0.001; docs/engine.md)."
        ),
    ] = None,
    params: Annotated[
        str | None,
        typer.Option(
            help="Muscle parameters: a TOML file (f_max, l_opt, r, time_lag) or a named "
            "set, fitted, fitted-robot (fitted with the robot's motors: swim it with "
            "--motor-armature 0.005), fitted-realistic-30 (for --robot realistic-30) or "
            "robot-test (the thesis' 30 N, 0.090 m, 0.095 m); default: "
            "fitted for the salamander with its tail at 1 Hz, robot-test elsewhere."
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
    water_option: WaterOption = None,
    moment_arm: MomentArmOption = "thesis",
    emg_wave_speed: Annotated[
        float | None,
        typer.Option(
            help="Speed of the reconstructed EMG's wave from head to tail, BL per cycle "
            "(allowed 0.2-20, docs/timing.md). Default: the one the parameter set was fitted "
            "with (its file's emg_wave_speed), else 1, the thesis' assumed one cycle of lag "
            "per body length."
        ),
    ] = None,
    w: Annotated[
        float | None,
        typer.Option(help="Force-length width w (default: the robot's, thesis eq. 3.4)."),
    ] = None,
    animation: AnimationOption = True,
    step_check: Annotated[
        bool,
        typer.Option(
            help="Swim again at half the step and refuse numbers that move by more than 3 %."
        ),
    ] = True,
    motor_armature: MotorArmatureOption = 0.0,
    cpg: Annotated[
        str | None,
        typer.Option(
            help="Stimulate the muscles with a CPG of coupled oscillators instead of the "
            "reconstructed EMG: 'chain' (locked to that EMG at --frequency, no feedback) or a "
            "CPG file (TOML: drive or frequency, turning, couplings, feedback gains; "
            "docs/formats.md)."
        ),
    ] = None,
    overwrite: OverwriteOption = False,
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("swim"),
) -> None:
    """Swim the robot with virtual muscles and compare its gait with the salamander's."""
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from salamuscle.io.cpg_file import cpg_from_table, load_cpg
    from salamuscle.io.parameter_file import fitted_cpg, fitted_emg_wave_speed, load_parameters
    from salamuscle.model.emg import DEFAULT_EMG_WAVE_SPEED
    from salamuscle.model.target import target_from_csv
    from salamuscle.swim import prepare_swim, run_swim

    body = morphology.load_robot(robot, tail=not no_tail)
    muscles, source = load_parameters(params, body) if params else (None, "given")
    if emg_wave_speed is None:
        fitted_with = fitted_emg_wave_speed(params) if params else None
        emg_wave_speed = DEFAULT_EMG_WAVE_SPEED if fitted_with is None else fitted_with
    fitted = fitted_cpg(params) if params and cpg is None else None
    if fitted is not None:  # the set was fitted on a CPG: swim it on that one
        oscillators = cpg_from_table(fitted, body, frequency, emg_wave_speed, f"{params} [cpg]")
    else:
        oscillators = None if cpg is None else load_cpg(cpg, body, frequency, emg_wave_speed)
    setup = prepare_swim(
        body,
        muscles,
        frequency,
        duration,
        dt,
        water.Water().with_options(**water_options(water_option)),
        target_from_csv(target, frequency) if target else None,
        transient,
        animation,
        w,
        source,
        moment_arm,
        emg_wave_speed,
        step_check,
        motor_armature,
        oscillators,
    )
    if dt is None and body.step is not None:
        console.print(
            f"robot {body.name!r} swims at its own step, {body.step * 1e3:g} ms: the engine's "
            f"{DEFAULT_DT * 1e3:g} ms is too coarse for its body (docs/engine.md, "
            "'Steps per preset').",
            highlight=False,
        )
    columns = (SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=not console.is_terminal) as bar:
        task = bar.add_task("starting (the first run compiles the engine, a minute or two)")

        def progress(stage: str) -> None:
            bar.update(task, description=stage)

        result = run_swim(setup, out, overwrite, progress)
    console.print(swim_table(result))
    console.print(f"muscle parameters: {setup.params_source}", highlight=False)
    for note in result.result.limit_warnings():
        console.print(f"[bold yellow]warning:[/] {note}", highlight=False)
    console.print(f"wrote {len(result.files)} files into {result.out}/ (report.html)")


def swim_table(result) -> Table:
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
