"""Commands over the model's inputs: `info`, `emg`, `muscle-curves`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from salamuscle import reference
from salamuscle.cli.app import (
    NoTailOption,
    OutOption,
    RobotOption,
    app,
    clean_errors,
    console,
)
from salamuscle.model import emg, joint, morphology


@app.command()
@clean_errors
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
@clean_errors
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
            body, frequency=frequency, amplitude=amplitude, phase_lag=lag, duty_cycle=duty
        )
        stimulation = pattern.sample(duration, dt, emg.check_time_lag(time_lag, frequency))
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
@clean_errors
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
    from salamuscle.base import validation
    from salamuscle.report.curves import muscle_curve_figures

    if w is not None:
        validation.positive("w", w)
    validation.at_least("f_max", f_max, 0.0, " N")
    validation.positive("l_opt", l_opt, " m")
    for path in muscle_curve_figures(out, w, f_max=f_max, l_opt=l_opt):
        console.print(f"wrote {path}")
