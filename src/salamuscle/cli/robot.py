"""`salamuscle robot run|emulate|study|log`: the virtual muscles on the modular robot over
its CAN bus, or on the robot emulated behind the same bus (thesis chapter 5)."""

from __future__ import annotations

import csv
import signal
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from salamuscle.base.errors import InputError
from salamuscle.cli.app import (
    INTERRUPTED,
    AnimationOption,
    NoTailOption,
    OverwriteOption,
    RobotOption,
    StopFlag,
    app,
    clean_errors,
    console,
    errors,
)
from salamuscle.robot import defaults

robot_app = typer.Typer(
    help="The muscles on the modular robot over CAN, or on the robot emulated.",
    no_args_is_help=True,
)
app.add_typer(robot_app, name="robot")

ConfigOption = Annotated[
    Path | None, typer.Option("--config", help="Robot bus TOML (docs/robot-protocol.md).")
]
InterfaceOption = Annotated[
    str | None, typer.Option("--interface", help="python-can interface (socketcan, pcan, ...).")
]
ChannelOption = Annotated[str | None, typer.Option("--channel", help="The interface's channel.")]
BitrateOption = Annotated[int | None, typer.Option("--bitrate", help="Bus bit rate (bit/s).")]
DbcOption = Annotated[Path | None, typer.Option("--dbc", help="The modules' DBC file.")]
ModeOption = Annotated[str, typer.Option(help="muscle, pd (joint wave tracking) or passive.")]
ParamsOption = Annotated[
    str,
    typer.Option(
        help="Muscle parameters: robot-test, fitted, fitted-robot (fitted with the motors' "
        "armature) or a TOML file."
    ),
]
FrequencyOption = Annotated[float, typer.Option(help="Swimming (EMG) frequency (Hz).")]
LagOption = Annotated[
    float | None,
    typer.Option(
        help="Drive the thesis' robot-test EMG, with this lag from joint to joint (degrees; "
        "54 in the thesis). Default: the EMG the parameter set was fitted with where it says "
        "(fitted, an exported fit), else the robot test's 54."
    ),
]
PeriodOption = Annotated[float, typer.Option(help="Control period (s).")]
DurationOption = Annotated[float, typer.Option(help="Length of the run (s).")]
ReadOption = Annotated[str, typer.Option(help="broadcast (one request) or poll (each module).")]
SpeedTorqueOption = Annotated[
    bool, typer.Option("--read-speed-torque", help="Also poll speed and torque (the old loop).")
]
AckOption = Annotated[bool, typer.Option("--ack", help="Acknowledge every torque command.")]
ActivationOption = Annotated[str, typer.Option(help="Activation update: exact or euler.")]
HeadLawOption = Annotated[
    str,
    typer.Option(
        help="How the muscles' torque is held over a period: implicit (stable at any period, "
        "docs/robot.md) or explicit (the thesis', unstable once c T / I exceeds 2)."
    ),
]
ArchitectureOption = Annotated[
    str,
    typer.Option(
        help="head (the head computes the muscles, sends torques) or modules (it sends the "
        "stimulation phase, or a CPG's drive; each module computes its own muscles, and its "
        "joint's oscillators with its neighbours', docs/robot.md)."
    ),
]
TorqueLimitOption = Annotated[float, typer.Option(help="Torque clamp of every joint (N*m).")]
GuardOption = Annotated[float, typer.Option(help="Joint-angle guard (rad).")]
FilterOption = Annotated[
    float, typer.Option(help="Velocity low-pass filter time constant (s; 0: none).")
]
RecordedOption = Annotated[
    Path | None,
    typer.Option("--recorded", help="Drive the muscles by this recorded EMG CSV instead."),
]
CPGOption = Annotated[
    str | None,
    typer.Option(
        "--cpg",
        help="Stimulate the muscles with a CPG fed back the measured angles, run by the head "
        "or, with --architecture modules, in the modules: 'chain' or a CPG file (as swim "
        "--cpg; docs/formats.md).",
    ),
]
LogOption = Annotated[Path | None, typer.Option("--log", help="Cycle log file (.parquet or .csv).")]


def _config(config, interface, channel, bitrate, dbc):
    from salamuscle.robot.config import load_robot_config

    loaded = load_robot_config(config)
    loaded = loaded.with_bus(interface=interface, channel=channel, bitrate=bitrate)
    return loaded.with_protocol(dbc=dbc) if dbc is not None else loaded


def _drive(
    robot,
    mode,
    params,
    frequency,
    lag_deg,
    activation,
    recorded=None,
    law="implicit",
    motor_armature=defaults.MOTOR_ARMATURE,
    cpg=None,
):
    """The head's law: the muscles of ``params`` on the EMG they were fitted with (the
    reconstructed EMG at their `fitted_emg_wave_speed`, as a swim builds it), on the
    robot-test EMG where the set says none or ``lag_deg`` is given, or on a recorded EMG; or
    the PD law tracking the salamander's joint wave (thesis table 2.1) at ``frequency``.
    ``law`` and the joints' inertia (``motor_armature`` and the modules) as `Drive` takes
    them. A ``cpg`` (`CHAIN` or a CPG file) replaces the EMG, built with the set's EMG wave
    speed."""
    from salamuscle.io.cpg_file import cpg_from_table, load_cpg
    from salamuscle.io.parameter_file import fitted_cpg, fitted_emg_wave_speed, load_parameters
    from salamuscle.model.emg import ReconstructedEMG, RecordedEMG
    from salamuscle.model.target import thesis_target
    from salamuscle.robot.drive import Drive, joint_inertia
    from salamuscle.robot.session import robot_test_stimulation

    muscles, _ = load_parameters(params, robot)
    fitted_with = None if lag_deg is not None else fitted_emg_wave_speed(params)
    if cpg is not None and recorded is not None:
        raise InputError("give --cpg or --recorded, not both.")
    fitted = fitted_cpg(params) if cpg is None and recorded is None and lag_deg is None else None
    if cpg is not None:
        stimulation = load_cpg(cpg, robot, frequency, fitted_emg_wave_speed(params))
    elif fitted is not None:  # the set was fitted on a CPG: the head runs that one
        speed = fitted_emg_wave_speed(params)
        stimulation = cpg_from_table(fitted, robot, frequency, speed, f"{params} [cpg]")
    elif recorded is not None:
        stimulation = RecordedEMG.from_csv(recorded, n_joints=robot.n_joints)
    elif fitted_with is not None:
        stimulation = ReconstructedEMG.for_robot(robot, fitted_with, frequency=frequency)
    else:
        lag = defaults.LAG_PER_JOINT_DEG if lag_deg is None else lag_deg
        stimulation = robot_test_stimulation(robot, frequency, lag)
    wave = None
    if mode == "pd":
        target = thesis_target()
        if target.n_joints != robot.n_joints:
            raise InputError(
                f"the PD mode tracks the salamander's {target.n_joints} joints; robot "
                f"{robot.name!r} has {robot.n_joints}."
            )
        wave = target.joint_wave(frequency)
    return Drive(
        robot,
        mode,
        muscles,
        stimulation,
        wave=wave,
        activation=activation,
        law=law,
        inertia=joint_inertia(robot, motor_armature),
    )


def _loop(
    period, duration, read, read_speed_torque, ack, torque_limit, guard, velocity_filter, where
):
    from salamuscle.robot.controller import LoopSettings
    from salamuscle.robot.safety import SafetySettings

    return LoopSettings(
        period_s=period,
        duration_s=duration,
        read=read,
        read_speed_torque=read_speed_torque,
        ack=ack,
        velocity_filter_s=velocity_filter,
        safety=SafetySettings(torque_limit=torque_limit, angle_guard=guard),
        architecture=where,
    )


def _summary_table(summary, frame) -> Table:
    from salamuscle.robot.cyclelog import timing

    t = timing(frame) if len(frame) else None
    table = Table(title=f"Control loop: {summary.cycles} cycles")
    for col in ("phase", "mean ms", "max ms"):
        table.add_column(col, justify="right")
    if t is not None:
        for phase in ("read_s", "compute_s", "write_s", "cycle_s"):
            table.add_row(phase[:-2], f"{t.mean_s[phase] * 1e3:.3f}", f"{t.max_s[phase] * 1e3:.3f}")
        table.add_section()
        table.add_row("overruns", str(t.overruns), "")
        table.add_row("jitter of the cycle starts", f"{t.jitter_s * 1e3:.3f}", "")
    for reason, count in sorted(summary.rejected.items()):
        table.add_row(f"rejected frames: {reason}", str(count), "")
    if summary.stale_replies:
        table.add_row("late replies dropped (an earlier cycle's)", str(summary.stale_replies), "")
    return table


# Exit statuses of `robot run` and `robot emulate` beside 0 (done), 2 (bad input) and 130
# (Ctrl-C): the watchdog stopped the run; some module never acknowledged its exit zero.
EXIT_WATCHDOG = 3
EXIT_UNCONFIRMED_ZERO = 4


def _report(summary, frame) -> None:
    console.print(_summary_table(summary, frame))
    for note in summary.warnings:
        console.print(f"[bold yellow]warning:[/] {note}", highlight=False)
    if summary.stop_reason is not None:
        console.print(f"run stopped: {summary.stop_reason}", highlight=False)
    if summary.unconfirmed_zeros:
        names = ", ".join(str(m) for m in summary.unconfirmed_zeros)
        errors.print(
            f"[bold red]modules {names} did not acknowledge their zero torque[/]: they may "
            "still hold a torque; check them before touching the robot.",
            highlight=False,
        )


def _exit_status(summary) -> int:
    """The command's exit status for a finished run (see `EXIT_WATCHDOG`)."""
    if summary.unconfirmed_zeros:
        return EXIT_UNCONFIRMED_ZERO
    if summary.stop_reason not in (None, "stopped"):
        return EXIT_WATCHDOG
    return 0


def _robot_stop() -> StopFlag:
    """Ctrl-C or SIGTERM end the robot's loop at the next cycle, with zero torque to every
    module; whatever disposition the process inherited (a SIGINT ignored by a parent
    included), and without an exception raised wherever the loop happens to be."""
    return StopFlag(
        "stopping: zero torque to every module (Ctrl-C again to stop at once)",
        (signal.SIGINT, signal.SIGTERM),
    )


def _exit_if_stopped(stop: StopFlag) -> None:
    """After a run a signal ended: nothing more is written, and the status is the signal's
    (130 for Ctrl-C, 143 for SIGTERM)."""
    if stop.requested:
        errors.print(INTERRUPTED, highlight=False)
        raise typer.Exit(stop.exit_status)


def _notify(line: str) -> None:
    console.print(f"[bold yellow]{escape(line)}[/]", highlight=False)


@robot_app.command("run")
@clean_errors
def robot_run(
    config: ConfigOption = None,
    interface: InterfaceOption = None,
    channel: ChannelOption = None,
    bitrate: BitrateOption = None,
    dbc: DbcOption = None,
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    mode: ModeOption = "muscle",
    params: ParamsOption = "robot-test",
    frequency: FrequencyOption = defaults.FREQUENCY,
    lag_per_joint: LagOption = None,
    period: PeriodOption = defaults.PERIOD_S,
    duration: DurationOption = 10.0,
    read: ReadOption = "broadcast",
    read_speed_torque: SpeedTorqueOption = False,
    ack: AckOption = False,
    activation: ActivationOption = "exact",
    head_law: HeadLawOption = "implicit",
    architecture: ArchitectureOption = "head",
    torque_limit: TorqueLimitOption = defaults.TORQUE_LIMIT_NM,
    angle_guard: GuardOption = defaults.ANGLE_GUARD_RAD,
    velocity_filter: FilterOption = defaults.VELOCITY_FILTER_S,
    recorded: RecordedOption = None,
    cpg: CPGOption = None,
    log: LogOption = Path("robot-run.parquet"),
) -> None:
    """Run the muscles on the real robot over a CAN adapter (every input checked first)."""
    from salamuscle.model import morphology
    from salamuscle.robot.session import run_robot

    body = morphology.load_robot(robot, tail=not no_tail)
    bus = _config(config, interface, channel, bitrate, dbc)
    drive = _drive(
        body, mode, params, frequency, lag_per_joint, activation, recorded, head_law, cpg=cpg
    )
    loop = _loop(
        period,
        duration,
        read,
        read_speed_torque,
        ack,
        torque_limit,
        angle_guard,
        velocity_filter,
        architecture,
    )
    if log is not None and log.suffix not in (".parquet", ".csv"):
        raise InputError(f"--log takes a .parquet or .csv file, got {log.name!r}.")
    with _robot_stop() as stop:
        summary = run_robot(bus, drive, loop, should_stop=stop, notify=_notify)
    frame = summary.log.frame()
    _report(summary, frame)
    _exit_if_stopped(stop)
    if log is not None:
        console.print(f"wrote {summary.log.write(log)}")
    if code := _exit_status(summary):
        raise typer.Exit(code)


@robot_app.command("emulate")
@clean_errors
def robot_emulate(
    config: ConfigOption = None,
    bitrate: BitrateOption = None,
    dbc: DbcOption = None,
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    mode: ModeOption = "muscle",
    params: ParamsOption = "robot-test",
    frequency: FrequencyOption = defaults.FREQUENCY,
    lag_per_joint: LagOption = None,
    period: PeriodOption = defaults.PERIOD_S,
    duration: DurationOption = 10.0,
    read: ReadOption = "broadcast",
    read_speed_torque: SpeedTorqueOption = False,
    ack: AckOption = False,
    activation: ActivationOption = "exact",
    head_law: HeadLawOption = "implicit",
    architecture: ArchitectureOption = "head",
    torque_limit: TorqueLimitOption = defaults.TORQUE_LIMIT_NM,
    angle_guard: GuardOption = defaults.ANGLE_GUARD_RAD,
    velocity_filter: FilterOption = defaults.VELOCITY_FILTER_S,
    recorded: RecordedOption = None,
    cpg: CPGOption = None,
    clock: Annotated[
        str, typer.Option(help="simulated (deterministic, fast) or real (the wall clock).")
    ] = "simulated",
    latency: Annotated[
        str, typer.Option(help="default (calibrated on the thesis) or ideal (none at all).")
    ] = "default",
    motor_armature: Annotated[
        float | None, typer.Option(help="Motor rotor inertia through the gearbox (kg*m^2).")
    ] = None,
    lost_replies: Annotated[float, typer.Option(help="Probability a reply is lost.")] = 0.0,
    lost_broadcasts: Annotated[
        float, typer.Option(help="Probability a module misses a stimulation or drive broadcast.")
    ] = 0.0,
    lost_states: Annotated[
        float,
        typer.Option(help="Probability a module misses a neighbour's oscillator frame (a CPG)."),
    ] = 0.0,
    state_period: Annotated[
        float,
        typer.Option(
            help="How often each module running a CPG sends its oscillators to its neighbours (s)."
        ),
    ] = defaults.STATE_PERIOD_S,
    late_replies: Annotated[float, typer.Option(help="Extra delay of every reply (s).")] = 0.0,
    dead_module: Annotated[
        list[str] | None, typer.Option(help="ID@SECONDS: that module dies then (repeatable).")
    ] = None,
    flood: Annotated[float, typer.Option(help="Another node's frames per second.")] = 0.0,
    record_frames: Annotated[
        Path | None,
        typer.Option("--record-frames", help="CSV of every frame the modules received."),
    ] = None,
    animation: AnimationOption = True,
    overwrite: OverwriteOption = False,
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("robot-emulated"),
) -> None:
    """Run the same controller against the robot emulated in water: its log, and a swim
    report of the emulated body."""
    from salamuscle.cli.swim import swim_table
    from salamuscle.io.output_folder import check_replaceable
    from salamuscle.model import morphology
    from salamuscle.robot.emulator import Faults, Timing
    from salamuscle.robot.session import emulate
    from salamuscle.swim import RESULT_MARKER, prepare_swim, write_swim

    body = morphology.load_robot(robot, tail=not no_tail)
    bus = _config(config, None, None, bitrate, dbc)
    armature = defaults.MOTOR_ARMATURE if motor_armature is None else motor_armature
    drive = _drive(
        body, mode, params, frequency, lag_per_joint, activation, recorded, head_law, armature, cpg
    )
    loop = _loop(
        period,
        duration,
        read,
        read_speed_torque,
        ack,
        torque_limit,
        angle_guard,
        velocity_filter,
        architecture,
    )
    if latency not in ("default", "ideal"):
        raise InputError(f"--latency must be 'default' or 'ideal', got {latency!r}.")
    faults = Faults(
        lost_reply_probability=lost_replies,
        lost_broadcast_probability=lost_broadcasts,
        lost_state_probability=lost_states,
        late_reply_s=late_replies,
        dead_modules=_dead_modules(dead_module or []),
        flood_frames_per_s=flood,
    )
    check_replaceable(out, RESULT_MARKER, overwrite, "a swim result")
    setup = prepare_swim(
        body,
        drive.params,
        frequency,
        duration,
        water=None,
        transient=min(5.0, max(0.0, duration - 1.0 / frequency)),
        animation=animation,
        params_source=f"{params}, on the emulated robot",
        cpg=drive.cpg.cpg if drive.cpg is not None else None,
    )
    holder = {"cycles": 0}

    def announce() -> bool:
        """Asked before every cycle: once one has run, say so (a test waits for it); then
        whether a signal asked the run to stop."""
        holder["cycles"] += 1
        if holder["cycles"] == 2:
            console.print("running the emulated robot (Ctrl-C stops it)")
        return stop()

    try:
        with (
            _robot_stop() as stop,
            console.status("emulating the robot (the first run compiles, a minute or so)"),
        ):
            run = emulate(
                body,
                drive,
                loop,
                bus,
                timing=Timing.ideal() if latency == "ideal" else Timing(),
                faults=faults,
                clock=clock,
                motor_armature=armature,
                state_period_s=state_period,
                should_stop=announce,
                on_start=lambda emulator: holder.update(emulator=emulator),
                notify=_notify,
            )
    finally:
        if record_frames is not None and "emulator" in holder:
            _write_frames(holder["emulator"], record_frames)
    _report(run.summary, run.log)
    _exit_if_stopped(stop)
    dropped = sum(run.emulator.dropped.values())
    if dropped:
        console.print(f"frames dropped: {dict(run.emulator.dropped)}")
    lasted = float(run.trajectory.time[-1])
    if lasted < setup.transient + 1.0 / frequency:
        log = run.summary.log.write(out / "cycles.parquet")
        errors.print(
            f"the run stopped after {lasted:.2f} s, too short for a swim report (the "
            f"{setup.transient:g} s transient and one cycle); wrote {log}",
            highlight=False,
        )
        raise typer.Exit(_exit_status(run.summary) or 1)
    result = write_swim(
        setup, run.trajectory, out, overwrite, extra_sections=_loop_section(run, loop, latency)
    )
    console.print(swim_table(result))
    console.print(f"wrote {run.summary.log.write(out / 'cycles.parquet')}")
    for note in result.result.limit_warnings():
        console.print(f"[bold yellow]warning:[/] {note}", highlight=False)
    console.print(f"wrote {len(result.files)} files into {result.out}/ (report.html)")
    if code := _exit_status(run.summary):
        raise typer.Exit(code)


def _loop_section(run, loop, latency: str):
    """The report's section on the control loop of an emulated run."""

    def sections(folder: Path, analysis) -> list:
        from salamuscle.report.html import Figure, Section, Table
        from salamuscle.robot.cyclelog import timing
        from salamuscle.robot.figures import cycle_log_figures

        t = timing(run.log)
        cycle_png, joints_png = cycle_log_figures(run.log, folder / "figures")
        rows = [[p[:-2], t.mean_s[p] * 1e3, t.max_s[p] * 1e3] for p in t.mean_s]
        notes = [
            f"The controller over the CAN bus of the emulated robot ({latency} latencies, "
            f"simulated or real clock as asked), the muscles computed in the "
            f"{loop.architecture}: a {loop.period_s * 1e3:g} ms period, "
            f"{loop.read} reads, acknowledge {'on' if loop.ack else 'off'}; {t.cycles} "
            f"cycles, {t.overruns} overruns, mean period {t.mean_period_s * 1e3:.3f} ms, "
            f"jitter {t.jitter_s * 1e3:.3f} ms; frames dropped "
            f"{sum(run.emulator.dropped.values())}, rejected "
            f"{sum(run.summary.rejected.values())} (docs/robot.md).",
            *(f"Warning: {w}" for w in run.summary.warnings),
            *([f"The run stopped: {run.summary.stop_reason}."] if run.summary.stop_reason else []),
        ]
        return [
            Section(
                "Robot loop",
                notes=notes,
                tables=[Table("Time of each phase (ms)", ["phase", "mean", "max"], rows)],
                figures=[
                    Figure(cycle_png, "Each phase's time per cycle, and their spread."),
                    Figure(joints_png, "The angles measured and the torques sent."),
                ],
            )
        ]

    return sections


def _dead_modules(specs: list[str]) -> dict[int, float]:
    dead = {}
    for spec in specs:
        ident, sep, at = spec.partition("@")
        try:
            if not sep:
                raise ValueError
            dead[int(ident)] = float(at)
        except ValueError:
            raise InputError(
                f"--dead-module takes ID@SECONDS (e.g. 3@2.5), got {spec!r}."
            ) from None
    return dead


def _write_frames(emulator, path: Path) -> None:
    """Every frame the emulated modules took off the bus: time, module, kind, value."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(["time_s", "module", "kind", "value"])
        for r in emulator.received:
            writer.writerow([f"{r.time:.6f}", r.module, r.kind, "" if r.value is None else r.value])
    errors.print(f"wrote {path}", highlight=False)


@robot_app.command("log")
@clean_errors
def robot_log(
    file: Annotated[Path, typer.Argument(help="A cycle log (.parquet or .csv).")],
    out: Annotated[Path, typer.Option("--out", help="Folder for the figures.")] = Path("robot-log"),
) -> None:
    """Plot a cycle log: the time of each phase, its spread, and the joints."""
    from salamuscle.robot.cyclelog import read_log, timing
    from salamuscle.robot.figures import cycle_log_figures

    frame = read_log(file)
    t = timing(frame)
    console.print(
        f"{t.cycles} cycles, mean {t.mean_s['cycle_s'] * 1e3:.3f} ms (max "
        f"{t.max_s['cycle_s'] * 1e3:.3f} ms), {t.overruns} overruns, jitter "
        f"{t.jitter_s * 1e3:.3f} ms"
    )
    for path in cycle_log_figures(frame, out):
        console.print(f"wrote {path}")


@robot_app.command("study")
@clean_errors
def robot_study(
    out: Annotated[Path, typer.Option("--out", help="Report folder.")] = Path("robot-study"),
    quick: Annotated[
        bool, typer.Option("--quick", help="Shorter runs and fewer periods (a first look).")
    ] = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an earlier report in the folder.")
    ] = False,
) -> None:
    """The studies of thesis chapter 5 on the emulated robot, into one report: the
    loop-time ladder, stability against the control period, faults."""
    from salamuscle.studies.robot import Plan, write_studies

    plan = Plan.quick() if quick else Plan()
    with console.status("studying the emulated robot") as status:
        page = write_studies(out, plan, overwrite, progress=status.update)
    console.print(f"wrote {page}")
