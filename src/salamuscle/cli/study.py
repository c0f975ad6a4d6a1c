"""`salamuscle study timing`: studies over many fits, each into one report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from salamuscle.cli.app import OverwriteOption, app, clean_errors, console
from salamuscle.cli.fitting import (
    STORE,
    SchedulerOption,
    StoreOption,
    _executor,
    _fit_progress,
    _stop_after_iteration,
    campaign_callbacks,
)

study_app = typer.Typer(help="Studies over many fits, each into one report.", no_args_is_help=True)
app.add_typer(study_app, name="study")


@study_app.command("timing")
@clean_errors
def study_timing(
    campaign: Annotated[
        Path | None,
        typer.Argument(
            help="Campaign TOML of the models (examples/timing_campaign.toml); its missing "
            "runs are done first. Without it: the store's runs."
        ),
    ] = None,
    store: StoreOption = STORE,
    run: Annotated[
        list[str] | None,
        typer.Option("--run", help="Study only this run (repeatable; default: every run)."),
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="Report folder.")] = Path("timing-study"),
    overwrite: OverwriteOption = False,
    scheduler: SchedulerOption = None,
) -> None:
    """Does any model reproduce the animal's timing of activation against bending, at what
    kinematic error and energy? Fits what is missing, swims each best set, writes
    report.html and study.json."""
    from salamuscle.fitting.campaign import load_campaign
    from salamuscle.studies.timing import run_timing_study

    plan = load_campaign(campaign) if campaign is not None else None
    executor = _executor(scheduler)
    try:
        with _stop_after_iteration() as stop, _fit_progress() as bar:
            on_run, fit_progress = campaign_callbacks(bar, plan)  # called only with a plan
            result = run_timing_study(
                store,
                out,
                plan,
                run or None,
                overwrite,
                executor=executor,
                on_run=on_run,
                fit_progress=fit_progress,
                should_stop=stop,
                progress=lambda text: bar.console.print(text, highlight=False),
            )
    finally:
        executor.close()
    if result.status == "stopped":
        console.print(f"stopped; the same command resumes the campaign (store {store})")
        return
    console.print(result.study.verdict, highlight=False)
    console.print(f"wrote {out / 'report.html'} and {out / 'study.json'}")
