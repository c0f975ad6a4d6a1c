"""`salamuscle study timing`, `study inverse` and `study cpg`: studies, each into one report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from salamuscle.cli.app import (
    EmgWaveSpeedOption,
    MomentArmOption,
    NoTailOption,
    OverwriteOption,
    RobotOption,
    WaterOption,
    app,
    clean_errors,
    console,
    water_options,
)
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


@study_app.command("inverse")
@clean_errors
def study_inverse(
    params: Annotated[
        list[str] | None,
        typer.Option(
            "--params",
            help="Muscle parameters: a TOML file or a packaged set (repeatable; the first is "
            "the baseline the sweep varies; default: fitted).",
        ),
    ] = None,
    robot: RobotOption = "salamander",
    no_tail: NoTailOption = False,
    target: Annotated[
        Path | None,
        typer.Option(
            help="Target kinematics CSV (default: thesis table 2.1); its sines are imposed."
        ),
    ] = None,
    frequency: Annotated[float, typer.Option(help="Swimming frequency (Hz).")] = 1.0,
    water: WaterOption = None,
    moment_arm: MomentArmOption = "thesis",
    emg_wave_speed: EmgWaveSpeedOption = 1.0,
    sweep: Annotated[
        bool,
        typer.Option("--sweep/--no-sweep", help="Vary the water and the moment arm."),
    ] = True,
    out: Annotated[Path, typer.Option("--out", help="Report folder.")] = Path("inverse-study"),
    overwrite: OverwriteOption = False,
) -> None:
    """The activation the body needs to swim the target (static optimisation), its timing
    against the muscles' length beside the animal's and the fits' EMG; writes report.html
    and study.json."""
    from salamuscle.io.parameter_file import load_parameters
    from salamuscle.model.emg import check_emg_wave_speed
    from salamuscle.model.morphology import load_robot
    from salamuscle.model.target import target_from_csv, thesis_target
    from salamuscle.model.water import Water
    from salamuscle.studies.inverse import run_inverse_study, write_inverse_study

    check_emg_wave_speed(emg_wave_speed)
    body = load_robot(robot, not no_tail)
    sets = [(spec, load_parameters(spec, body)[0]) for spec in (params or ["fitted"])]
    kinematics = target_from_csv(target, frequency) if target else thesis_target()
    study = run_inverse_study(
        body,
        sets,
        kinematics,
        frequency,
        Water().with_options(**water_options(water)),
        moment_arm,
        emg_wave_speed,
        sweep,
        progress=lambda text: console.print(text, highlight=False),
    )
    write_inverse_study(study, out, overwrite)
    console.print(study.verdict, highlight=False)
    console.print(f"wrote {out / 'report.html'} and {out / 'study.json'}")


@study_app.command("cpg")
@clean_errors
def study_cpg(
    quick: Annotated[
        bool, typer.Option(help="Fewer frequencies, turnings and gains, shorter swims.")
    ] = False,
    out: Annotated[Path, typer.Option("--out", help="Report folder.")] = Path("cpg-study"),
    overwrite: OverwriteOption = False,
) -> None:
    """The CPG with and without stretch feedback: recovery after a push, twice the drag,
    the timing of activation against bending, turning radius against drive difference,
    and the gait across 0.5-2 Hz against the axolotl's; writes report.html and
    study.json."""
    from salamuscle.studies.cpg import CPGPlan, run_cpg_study

    study = run_cpg_study(
        out,
        CPGPlan.quick() if quick else CPGPlan(),
        overwrite,
        progress=lambda text: console.print(text, highlight=False),
    )
    fit = study["frequency"]["cpg_fit"]
    console.print(
        f"CPG: speed = {fit['slope_bl_per_cycle']:.3g} BL/cycle x frequency "
        f"+ {fit['intercept_bl_per_s']:.3g} BL/s (r^2 {fit['r2']:.3g}); stride varies "
        f"{fit['stride_spread']:.0%} across the frequencies",
        highlight=False,
    )
    console.print(f"wrote {out / 'report.html'} and {out / 'study.json'}")
