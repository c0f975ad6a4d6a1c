"""Fitting commands: `fit`, `runs list|show|export`, `report`, `campaign`."""

from __future__ import annotations

import contextlib
import warnings
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from salamuscle import analysis
from salamuscle.base.errors import InputError
from salamuscle.cli.app import (
    EmgWaveSpeedOption,
    MomentArmOption,
    MotorArmatureOption,
    NoTailOption,
    RobotOption,
    StopFlag,
    WaterOption,
    app,
    clean_errors,
    console,
    water_options,
)
from salamuscle.fitting import defaults

StoreOption = Annotated[
    Path, typer.Option("--store", help="The run store (SQLite file), created if needed.")
]
STORE = Path(defaults.STORE)
SchedulerOption = Annotated[
    str | None,
    typer.Option("--scheduler", help="Spread evaluations over this Dask scheduler (tcp://...)."),
]


def _stop_after_iteration() -> StopFlag:
    """Ctrl-C asks a run to stop after the current iteration; a second one stops now."""
    return StopFlag("stopping after the current iteration (Ctrl-C again to stop now)")


def _executor(scheduler: str | None):
    from salamuscle.fitting.executors import DaskExecutor, LocalExecutor

    return DaskExecutor(scheduler) if scheduler else LocalExecutor()


@contextlib.contextmanager
def _fit_progress():
    """The fits' progress bar; while it shows, a fit's `UnstableSwarmWarning` is printed
    above it as one line."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from salamuscle.fitting.run import UnstableSwarmWarning

    def show(message, category, *args, **kwargs) -> None:
        console.print(f"[bold yellow]warning:[/] {escape(str(message))}", highlight=False)

    with (
        Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("best fitness {task.fields[best]}"),
            TimeRemainingColumn(),
            console=console,
        ) as bar,
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("always", UnstableSwarmWarning)
        warnings.showwarning = show
        yield bar


def _fit_loop(bar, label: str, total: int, done: int):
    """The progress callback of one run: the bar on a terminal; otherwise (a log file, CI)
    one line about every twentieth of the run, and at its first and last iteration."""
    task = bar.add_task(label, total=total, completed=done, best="-")
    every = max(1, total // 20)

    def progress(report) -> None:
        bar.update(task, completed=report.iteration, best=f"{report.best_fitness:.4g}")
        if not bar.console.is_terminal and (
            report.iteration % every == 0 or report.iteration in (done + 1, total)
        ):
            error = "" if report.best_error is None else f" (error {report.best_error:.4g})"
            bar.console.print(
                f"{label}: iteration {report.iteration}/{total}, best fitness "
                f"{report.best_fitness:.6g}{error}, swarm mean {report.mean_fitness:.4g}, "
                f"{report.wall_s:.1f} s",
                highlight=False,
            )

    return progress


def _optimizer_options(optimizer: str, topology: str | None, sigma0: float | None) -> dict:
    """``--topology`` (PSO) and ``--sigma0`` (CMA-ES) as the optimiser's options."""
    if sigma0 is not None and optimizer != "cmaes":
        raise InputError(f"--sigma0 is a CMA-ES setting; optimizer {optimizer!r} has none.")
    options = {} if topology is None else {"topology": topology}
    return options | ({} if sigma0 is None else {"sigma0": sigma0})


def _frequency_list(text: str | None) -> list[float]:
    """``--frequencies``' comma-separated numbers (Hz)."""
    if text is None:
        return []
    try:
        return [float(part) for part in text.split(",")]
    except ValueError:
        raise InputError(
            f"--frequencies must be numbers (Hz) separated by commas, got {text!r}."
        ) from None


def _warn_start_emg(start: str | None, emg_wave_speed: float) -> None:
    """Say so where the start set was fitted with another EMG wave than this fit's: a start
    is only where the search begins, and its error under this fit's EMG differs."""
    from salamuscle.io.parameter_file import fitted_emg_wave_speed

    fitted_with = None if start is None else fitted_emg_wave_speed(start)
    if fitted_with is not None and fitted_with != emg_wave_speed:
        console.print(
            f"[bold yellow]warning:[/] {escape(start)} was fitted with the EMG wave at "
            f"{fitted_with:g} BL per cycle; this fit's travels at {emg_wave_speed:g} "
            f"(--emg-wave-speed {fitted_with:g} keeps the set's).",
            highlight=False,
        )


@app.command()
@clean_errors
def fit(
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    space: Annotated[
        str,
        typer.Option(
            help="Parameter space: full, full-restrain, profile (each also with +tissue, "
            "e.g. full+tissue) or a .toml file."
        ),
    ] = "full",
    frequency: Annotated[float, typer.Option(help="Swimming (EMG) frequency (Hz).")] = 1.0,
    frequencies: Annotated[
        str | None,
        typer.Option(
            help="Score each set at each of these frequencies (Hz, comma-separated, "
            "--frequency among them; a CPG space, whose drive sets each): the error is their "
            "mean (docs/fitting.md)."
        ),
    ] = None,
    population: Annotated[
        int, typer.Option(help="Sets (particles) per iteration.")
    ] = defaults.POPULATION,
    iterations: Annotated[int, typer.Option(help="Iterations.")] = defaults.ITERATIONS,
    optimizer: Annotated[
        str, typer.Option(help="cmaes or pso (the thesis': --population 200 --iterations 200).")
    ] = defaults.OPTIMIZER,
    seed: Annotated[int, typer.Option(help="Random seed (same seed, same result).")] = 0,
    duration: Annotated[
        float, typer.Option(help="Simulated time per particle (s).")
    ] = analysis.DEFAULT_DURATION,
    transient: Annotated[
        float, typer.Option(help="Time before the error counts (s).")
    ] = analysis.DEFAULT_TRANSIENT,
    dt: Annotated[
        float | None, typer.Option(help="Search step (s); default: the robot's swim step.")
    ] = defaults.SEARCH_DT,
    integrator: Annotated[
        str, typer.Option(help="Search integrator: euler, bdf2 or extrapolated.")
    ] = defaults.SEARCH_INTEGRATOR,
    fitness: Annotated[
        str, typer.Option(help="inverse-error (the thesis') or distance-per-error-energy.")
    ] = "inverse-error",
    topology: Annotated[
        str | None, typer.Option(help="PSO neighbourhood: global (default) or ring.")
    ] = None,
    limit_penalty: Annotated[
        float,
        typer.Option(
            help="Added to a particle's error per fraction of the run a joint spends on its "
            "stop, and once if a muscle's length reaches zero (0: the thesis' error)."
        ),
    ] = defaults.LIMIT_PENALTY,
    w: Annotated[
        float | None,
        typer.Option(help="Force-length width w (default: the robot's, thesis eq. 3.4)."),
    ] = None,
    target: Annotated[
        Path | None,
        typer.Option(
            help="Target kinematics CSV (default: thesis table 2.1); an 8-joint target is "
            "carried along the body to a robot with other joints (docs/fitting.md)."
        ),
    ] = None,
    store: StoreOption = STORE,
    name: Annotated[str | None, typer.Option(help="Run name (default: made from settings).")] = (
        None
    ),
    resume: Annotated[
        str | None,
        typer.Option(
            help="Continue the stored run of this name (other settings come from the store)."
        ),
    ] = None,
    water: WaterOption = None,
    moment_arm: MomentArmOption = "thesis",
    emg_wave_speed: EmgWaveSpeedOption = 1.0,
    timing_weight: Annotated[
        float,
        typer.Option(
            help="Add this many times the timing distance (cycles) of the swim's onsets from "
            "--timing-reference to the error (0: the thesis' fitness); the run keeps the front "
            "of error against timing distance."
        ),
    ] = 0.0,
    timing_reference: Annotated[
        str | None,
        typer.Option(
            help="Reference onsets: 'published' (the fish onsets, default) or a CSV with "
            "position_bl, onset_after_longest_cycles (study inverse writes needed_timing.csv)."
        ),
    ] = None,
    motor_armature: MotorArmatureOption = 0.0,
    start: Annotated[
        str | None,
        typer.Option(
            help="Start CMA-ES's search at this set: a parameter file for the robot, or a "
            "named set (one made for another robot is carried along the body; "
            "docs/fitting.md, 'Where the search starts')."
        ),
    ] = None,
    sigma0: Annotated[
        float | None,
        typer.Option(help="CMA-ES's initial step size (box widths; default 0.3)."),
    ] = None,
    scheduler: SchedulerOption = None,
) -> None:
    """Fit the muscle parameters so that the robot swims like the salamander."""
    from salamuscle.fitting.run import FitConfig, run_fit
    from salamuscle.fitting.store import RunStore

    config = None
    if topology is not None and optimizer != "pso":
        raise InputError(f"--topology is a PSO setting; optimizer {optimizer!r} has none.")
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
            optimizer_options=_optimizer_options(optimizer, topology, sigma0),
            w=w,
            limit_penalty=limit_penalty,
            water=water_options(water),
            moment_arm=moment_arm,
            emg_wave_speed=emg_wave_speed,
            timing_weight=timing_weight,
            timing_reference=timing_reference,
            motor_armature=motor_armature,
            frequencies=_frequency_list(frequencies),
            start=start,
        )
        built_space, built = config.build()  # every input is checked before the store is touched
        config.start_point(built_space, built.robot)
        _warn_start_emg(start, config.emg_wave_speed)
        name = name or (
            f"{Path(robot).stem}{'' if not no_tail else '-notail'}_{Path(space).stem}_"
            f"{'+'.join(f'{f:g}' for f in config.frequencies) or f'{frequency:g}'}Hz_"
            f"{optimizer}_seed{seed}"
            f"{'' if config.emg_wave_speed == 1.0 else f'_emg{config.emg_wave_speed:g}'}"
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
            with _stop_after_iteration() as stop, _fit_progress() as bar:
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
@clean_errors
def runs_list(store: StoreOption = STORE) -> None:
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
@clean_errors
def runs_show(name: str, store: StoreOption = STORE) -> None:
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
        _print_limits(r.best_evaluation)
        at_hz = (r.best_evaluation or {}).get("error_at_hz")
        if at_hz:
            each = ", ".join(f"{e:.4g} at {f} Hz" for f, e in at_hz.items())
            console.print(f"error of the best set at each scored frequency: {each}")
        _print_front(r.best_evaluation)


def _print_front(evaluation: dict | None) -> None:
    """A timing run's front: the evaluated sets no other beats in error and timing."""
    front = (evaluation or {}).get("front")
    if not front:
        return
    table = Table(title="Front: error against timing distance")
    for col in ("error", "timing distance (cycles)"):
        table.add_column(col, justify="right")
    for point in front:
        table.add_row(f"{point['error']:.4g}", f"{point['timing_distance']:.4g}")
    console.print(table)


def _print_limits(evaluation: dict | None) -> None:
    """What the best set met of the joints' stops and the muscles' geometry in the search."""
    from salamuscle.analysis import limit_warnings

    if evaluation is None:
        console.print("limits of the best set: not recorded (a store from an older salamuscle)")
        return
    notes = limit_warnings(evaluation["stop_time_s"], evaluation["shortest_muscle_length_m"])
    for note in notes or ["the best set met no joint stop and no slack muscle in the search"]:
        console.print(f"limits of the best set: {note}", highlight=False)


@runs_app.command("export")
@clean_errors
def runs_export(
    name: str,
    store: StoreOption = STORE,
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
@clean_errors
def report(
    names: Annotated[list[str], typer.Argument(help="Runs to report.")],
    store: StoreOption = STORE,
    out: Annotated[Path, typer.Option("--out", help="Report folder.")] = Path("reports"),
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace earlier reports of these runs.")
    ] = False,
    animation: Annotated[
        bool, typer.Option("--animation/--no-animation", help="Animate each run's best set.")
    ] = True,
) -> None:
    """Write each run's HTML report and an index page over them ("Appendix: All
    Optimization")."""
    from salamuscle.fitting.report import write_run_reports
    from salamuscle.fitting.store import RunStore

    _require_store(store)
    with RunStore(store) as runs:
        index = write_run_reports(runs, names, out, overwrite, animation, console.print)
    console.print(f"wrote {index}")


def campaign_callbacks(bar, plan):
    """``on_run`` and ``progress`` of `run_campaign` for ``plan``: a line naming each run
    and what is done with it, and a progress bar (or lines) per run started or resumed."""
    current = {}

    def on_run(name: str, action: str) -> None:
        bar.console.print(f"{action}: {name}")
        if action != "skip":
            current["progress"] = _fit_loop(bar, name, dict(plan.runs)[name].iterations, 0)

    def progress(report) -> None:
        current["progress"](report)

    return on_run, progress


@app.command()
@clean_errors
def campaign(
    file: Annotated[Path, typer.Argument(help="Campaign TOML (examples/thesis_campaign.toml).")],
    store: StoreOption = STORE,
    scheduler: SchedulerOption = None,
) -> None:
    """Do a list of runs one after another; running it again resumes where it stopped."""
    from salamuscle.fitting.campaign import load_campaign, run_campaign
    from salamuscle.fitting.store import RunStore

    plan = load_campaign(file)
    with RunStore(store) as runs:
        executor = _executor(scheduler)
        try:
            with _stop_after_iteration() as stop, _fit_progress() as bar:
                on_run, progress = campaign_callbacks(bar, plan)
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
