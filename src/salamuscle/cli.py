"""The `salamuscle` command line: a thin typer app over the public API."""

from __future__ import annotations

import functools
import signal
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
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
            errors.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False)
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
    w: Annotated[
        float | None,
        typer.Option(help="Force-length width w (default: the robot's, thesis eq. 3.4)."),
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
        w,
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


StoreOption = Annotated[
    Path, typer.Option("--store", help="The run store (SQLite file), created if needed.")
]
SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", help="Spread evaluations over this Dask scheduler (tcp://...)."),
]


class _StopFlag:
    """Ctrl-C asks a run to stop after the current iteration; a second one stops now."""

    def __init__(self) -> None:
        self.requested = False

    def __enter__(self) -> _StopFlag:
        self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        signal.signal(signal.SIGINT, self._previous)

    def _handle(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        errors.print("stopping after the current iteration (Ctrl-C again to stop now)")

    def __call__(self) -> bool:
        return self.requested


def _executor(scheduler: str | None):
    from salamuscle.fitting.executors import DaskExecutor, LocalExecutor

    return DaskExecutor(scheduler) if scheduler else LocalExecutor()


def _fit_progress():
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("best fitness {task.fields[best]}"),
        TimeRemainingColumn(),
        console=console,
    )


def _fit_loop(bar, label: str, total: int, done: int):
    task = bar.add_task(label, total=total, completed=done, best="-")

    def progress(report) -> None:
        bar.update(task, completed=report.iteration, best=f"{report.best_fitness:.4g}")

    return progress


@app.command()
@_clean_errors
def fit(
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    space: Annotated[
        str, typer.Option(help="Parameter space: full, full-restrain, profile or a .toml file.")
    ] = "full",
    frequency: Annotated[float, typer.Option(help="Swimming (EMG) frequency (Hz).")] = 1.0,
    population: Annotated[int, typer.Option(help="Particles per iteration.")] = 200,
    iterations: Annotated[int, typer.Option(help="Iterations.")] = 200,
    optimizer: Annotated[str, typer.Option(help="pso or cmaes.")] = "pso",
    seed: Annotated[int, typer.Option(help="Random seed (same seed, same result).")] = 0,
    duration: Annotated[float, typer.Option(help="Simulated time per particle (s).")] = 10.0,
    transient: Annotated[float, typer.Option(help="Time before the error counts (s).")] = 5.0,
    dt: Annotated[float, typer.Option(help="Search step (s).")] = 4e-3,
    integrator: Annotated[str, typer.Option(help="Search integrator: euler or extrapolated.")] = (
        "euler"
    ),
    fitness: Annotated[
        str, typer.Option(help="inverse-error (the thesis') or distance-per-error-energy.")
    ] = "inverse-error",
    topology: Annotated[str, typer.Option(help="PSO neighbourhood: global or ring.")] = "global",
    w: Annotated[
        float | None,
        typer.Option(help="Force-length width w (default: the robot's, thesis eq. 3.4)."),
    ] = None,
    target: Annotated[
        Path | None, typer.Option(help="Target kinematics CSV (default: thesis table 2.1).")
    ] = None,
    store: StoreOption = Path("salamuscle-runs.sqlite"),
    name: Annotated[str | None, typer.Option(help="Run name (default: made from settings).")] = (
        None
    ),
    resume: Annotated[
        str | None,
        typer.Option(
            help="Continue the stored run of this name (other settings come from the store)."
        ),
    ] = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Fit the muscle parameters so that the robot swims like the salamander."""
    from salamuscle.fitting.run import FitConfig, run_fit
    from salamuscle.fitting.store import RunStore

    config = None
    if resume is None:
        config = FitConfig(
            robot=robot,
            tail=not no_tail,
            space=space,
            frequency=frequency,
            population=population,
            iterations=iterations,
            optimizer=optimizer,
            seed=seed,
            duration=duration,
            transient=transient,
            dt=dt,
            integrator=integrator,
            fitness=fitness,
            target=str(target) if target else None,
            optimizer_options={"topology": topology} if optimizer == "pso" else {},
            w=w,
        )
        config.build()  # every input is checked before the store is touched
        name = name or (
            f"{Path(robot).stem}{'' if not no_tail else '-notail'}_{Path(space).stem}_"
            f"{frequency:g}Hz_{optimizer}_seed{seed}"
        )
    if resume:
        _require_store(store)
    with RunStore(store) as runs:
        run_name = resume or name
        done, total = 0, iterations
        if resume:
            record = runs.run(resume)
            done, total = record.iterations, record.config["iterations"]
        executor = _executor(scheduler)
        try:
            with _StopFlag() as stop, _fit_progress() as bar:
                progress = _fit_loop(bar, run_name, total, done)
                result = run_fit(
                    config,
                    runs,
                    run_name,
                    resume=resume is not None,
                    executor=executor,
                    progress=progress,
                    should_stop=stop,
                )
        finally:
            executor.close()
    console.print(
        f"run {result.name}: {result.status} after {result.iterations_done} iterations, "
        f"best fitness {result.best_fitness:.6g} (store {store})"
    )
    if result.status == "stopped":
        console.print(f"continue with: salamuscle fit --resume {result.name} --store {store}")


runs_app = typer.Typer(help="List, show and export the stored fitting runs.", no_args_is_help=True)
app.add_typer(runs_app, name="runs")


@runs_app.command("list")
@_clean_errors
def runs_list(store: StoreOption = Path("salamuscle-runs.sqlite")) -> None:
    """One line per stored run."""
    from salamuscle.fitting.store import RunStore

    _require_store(store)
    table = Table(title=f"Runs in {store}")
    for col in (
        "run",
        "status",
        "iterations",
        "best fitness",
        "robot",
        "space",
        "Hz",
        "optimizer",
        "seed",
    ):
        table.add_column(col, justify="left" if col in ("run", "status") else "right")
    with RunStore(store) as runs:
        for r in runs.runs():
            c = r.config
            table.add_row(
                r.name,
                r.status,
                f"{r.iterations}/{c['iterations']}",
                "-" if r.best_fitness is None else f"{r.best_fitness:.5g}",
                c["robot"] + ("" if c["tail"] else " (no tail)"),
                str(c["space"]),
                f"{c['frequency']:g}",
                c["optimizer"],
                str(r.seed),
            )
    console.print(table)


@runs_app.command("show")
@_clean_errors
def runs_show(name: str, store: StoreOption = Path("salamuscle-runs.sqlite")) -> None:
    """A run's settings, progress and best parameters."""
    from salamuscle.fitting.store import RunStore

    _require_store(store)
    with RunStore(store) as runs:
        r = runs.run(name)
        history = runs.history(name)
    settings = Table(title=f"Run {r.name}: {r.status}, {r.iterations} iterations")
    settings.add_column("setting")
    settings.add_column("value")
    for key, value in sorted(r.config.items()):
        settings.add_row(key, str(value))
    settings.add_row("salamuscle version", r.version)
    console.print(settings)
    if r.best_params is not None:
        best = Table(title=f"Best parameters (fitness {r.best_fitness:.6g})")
        for col in ("joint", "F_max N", "l_opt m", "r m"):
            best.add_column(col, justify="right")
        p = r.best_params
        for j, (f, lo, rr) in enumerate(zip(p["f_max"], p["l_opt"], p["r"], strict=True)):
            best.add_row(str(j + 1), f"{f:.4g}", f"{lo:.4g}", f"{rr:.4g}")
        console.print(best)
        console.print(
            f"time lag {p['time_lag']:.4g} s; {history.wall_s.sum():.0f} s of computing so far"
        )


@runs_app.command("export")
@_clean_errors
def runs_export(
    name: str,
    store: StoreOption = Path("salamuscle-runs.sqlite"),
    out: Annotated[
        Path | None, typer.Option("--out", help="Parameter file (default: NAME.toml).")
    ] = None,
) -> None:
    """Write a run's best parameters as a `swim --params` file."""
    from salamuscle.fitting.run import export_parameters
    from salamuscle.fitting.store import RunStore

    _require_store(store)
    path = out or Path(f"{name}.toml")
    if path.exists():
        raise InputError(f"{path} exists; choose another --out.")
    with RunStore(store) as runs:
        written = export_parameters(runs, name, path)
    console.print(f"wrote {written}")


def _require_store(store: Path) -> None:
    if not store.is_file():
        raise InputError(f"no run store at {store}; run `salamuscle fit` first or pass --store.")


@app.command()
@_clean_errors
def report(
    names: Annotated[list[str], typer.Argument(help="Runs to report.")],
    store: StoreOption = Path("salamuscle-runs.sqlite"),
    out: Annotated[Path, typer.Option("--out", help="Report folder.")] = Path("reports"),
) -> None:
    """Write each run's HTML report and an index page over them ("Appendix: All
    Optimization")."""
    from salamuscle.fitting.store import RunStore
    from salamuscle.report.fit_page import write_run_reports

    _require_store(store)
    with RunStore(store) as runs:
        index = write_run_reports(runs, names, out, progress=console.print)
    console.print(f"wrote {index}")


@app.command()
@_clean_errors
def campaign(
    file: Annotated[Path, typer.Argument(help="Campaign TOML (examples/thesis_campaign.toml).")],
    store: StoreOption = Path("salamuscle-runs.sqlite"),
    scheduler: SchedulerOption = None,
) -> None:
    """Do a list of runs one after another; running it again resumes where it stopped."""
    from salamuscle.fitting.campaign import load_campaign, run_campaign
    from salamuscle.fitting.store import RunStore

    plan = load_campaign(file)
    with RunStore(store) as runs:
        executor = _executor(scheduler)
        try:
            with _StopFlag() as stop, _fit_progress() as bar:
                current = {}

                def on_run(name: str, action: str) -> None:
                    bar.console.print(f"{action}: {name}")
                    if action != "skip":
                        record_total = dict(plan.runs)[name].iterations
                        current["progress"] = _fit_loop(bar, name, record_total, 0)

                def progress(report) -> None:
                    current["progress"](report)

                results = run_campaign(
                    plan,
                    runs,
                    executor=executor,
                    on_run=on_run,
                    progress=progress,
                    should_stop=stop,
                )
        finally:
            executor.close()
    done = sum(r.status == "done" for r in results)
    console.print(f"{done} run(s) finished now; {len(plan.runs)} in the campaign (store {store})")


@app.command()
@_clean_errors
def kinematics(
    sheet: Annotated[Path, typer.Argument(help="Trial sheet CSV (docs/formats.md).")],
    calibration: Annotated[Path, typer.Option(help="Calibration TOML (docs/calibration.md).")],
    point_map: Annotated[Path, typer.Option(help="Point map CSV: label,role.")],
    fps: Annotated[
        float | None, typer.Option(help="Video frame rate for trials whose row gives none.")
    ] = None,
    smoothing: Annotated[
        float | None,
        typer.Option(help="csaps smoothing p in [0, 1], time in s (default: csaps' own)."),
    ] = None,
    max_gap: Annotated[int, typer.Option(help="Longest run of missing frames filled.")] = 3,
    curve: Annotated[str, typer.Option(help="Spine curve: cubic or linear.")] = "cubic",
    origin: Annotated[
        str | None, typer.Option(help="Pixel origin of the track files: top-left or bottom-left.")
    ] = None,
    image_height: Annotated[
        float | None, typer.Option(help="Image height (px), to flip top-left files.")
    ] = None,
    likelihood: Annotated[
        float | None, typer.Option(help="DeepLabCut likelihood threshold.")
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace earlier results in the folder.")
    ] = False,
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("kinematics"),
) -> None:
    """Tracked X-ray points to the salamander's median kinematics (the fitting target)."""
    from salamuscle.tracking.pipeline import run_kinematics

    options = {}
    if origin is not None:
        options["origin"] = origin
    if image_height is not None:
        options["image_height"] = image_height
    if likelihood is not None:
        options["likelihood_threshold"] = likelihood
    with console.status("reading the trial sheet") as status:
        result = run_kinematics(
            sheet,
            calibration,
            point_map,
            out,
            fps=fps,
            smoothing=smoothing,
            max_gap=max_gap,
            curve=curve,
            read_options=options,
            overwrite=overwrite,
            progress=lambda text: (status.update(text), console.print(text)),
        )
    summary = result.summary
    table = Table(title=f"Median kinematics at 1 Hz over {summary.n_trials} trials")
    for col in ("joint", "amplitude rad", "sd", "phase lag rad", "sd"):
        table.add_column(col, justify="right")
    lag = np.concatenate([[np.nan], summary.lag_median])
    lag_sd = np.concatenate([[np.nan], summary.lag_sd])
    for j in range(summary.amplitude_median.size):
        table.add_row(
            str(j + 1),
            f"{summary.amplitude_median[j]:.3f}",
            f"{summary.amplitude_sd[j]:.3f}",
            "-" if j == 0 else f"{lag[j]:.2f}",
            "-" if j == 0 else f"{lag_sd[j]:.2f}",
        )
    console.print(table)
    rejected = [e for e in result.entries if e.rejected]
    for e in rejected:
        console.print(f"video {e.video} left out: {e.rejected}")
    console.print(f"wrote {len(result.files)} files into {result.out}/ (target.csv, summary.html)")
