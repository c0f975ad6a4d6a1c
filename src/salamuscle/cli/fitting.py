"""Fitting commands: `fit`, `runs list|show|export`, `report`, `campaign`."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from salamuscle.cli.app import (
    NoTailOption,
    RobotOption,
    app,
    clean_errors,
    console,
    errors,
)
from salamuscle.errors import InputError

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
@clean_errors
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
    integrator: Annotated[
        str, typer.Option(help="Search integrator: euler, bdf2 or extrapolated.")
    ] = "euler",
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
@clean_errors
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
@clean_errors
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
@clean_errors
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
@clean_errors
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
@clean_errors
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
