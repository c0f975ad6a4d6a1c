"""`salamuscle kinematics`: tracked X-ray points to the target kinematics.

Exit status: 0 every accepted trial analysed (warnings, if any, on stderr); 3 done, but
some trials could not be analysed (the others' results are written, the failed ones listed
with their reason in trials.csv and summary.html); 2 bad input, nothing written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape
from rich.table import Table

from salamuscle.cli.app import (
    app,
    clean_errors,
    console,
    errors,
)

FAILED_TRIALS = 3  # exit status: done, but some trials could not be analysed


@app.command()
@clean_errors
def kinematics(
    sheet: Annotated[Path, typer.Argument(help="Trial sheet CSV (docs/formats.md).")],
    calibration: Annotated[Path, typer.Option(help="Calibration TOML (docs/calibration.md).")],
    point_map: Annotated[Path, typer.Option(help="Point map CSV: label,role.")],
    fps: Annotated[
        float | None, typer.Option(help="Video frame rate for trials whose row gives none.")
    ] = None,
    smoothing: Annotated[
        str,
        typer.Option(
            help="harmonics (periodic fit, harmonics by GCV), gcv (spline, lambda by GCV), "
            "csaps (the thesis' automatic p) or a csaps p in [0, 1] (time in s)."
        ),
    ] = "harmonics",
    max_gap: Annotated[int, typer.Option(help="Longest run of missing frames filled.")] = 3,
    curve: Annotated[str, typer.Option(help="Spine curve: cubic or linear.")] = "cubic",
    origin: Annotated[
        str | None, typer.Option(help="Pixel origin of the track files: top-left or bottom-left.")
    ] = None,
    image_height: Annotated[
        float | None,
        typer.Option(help="Image height (px), to flip top-left files (needs a top-left origin)."),
    ] = None,
    likelihood: Annotated[
        float | None,
        typer.Option(
            help="DeepLabCut likelihood threshold in [0, 1] (default 0.6): a point tracked "
            "with a lower likelihood is missing. DeepLabCut files (CSV or .h5) only."
        ),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace earlier results in the folder.")
    ] = False,
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path("kinematics"),
) -> None:
    """Tracked X-ray points to the salamander's median kinematics (the fitting target).

    Exits 0 when every trial was analysed, 3 when some could not be (the others' results
    are written), 2 on bad input (nothing written)."""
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
            warn=lambda text: errors.print(f"[yellow]warning:[/] {escape(text)}", highlight=False),
        )
    summary = result.summary
    table = Table(title=f"Median kinematics at 1 Hz over {summary.n_trials} trials")
    for col in ("joint", "amplitude rad", "sd", "sine fit rad", "phase lag rad", "sd"):
        table.add_column(col, justify="right")
    lag = np.concatenate([[np.nan], summary.lag_median])
    lag_sd = np.concatenate([[np.nan], summary.lag_sd])
    for j in range(summary.amplitude_median.size):
        table.add_row(
            str(j + 1),
            f"{summary.amplitude_median[j]:.3f}",
            f"{summary.amplitude_sd[j]:.3f}",
            f"{summary.sinefit_amplitude_median[j]:.3f}",
            "-" if j == 0 else f"{lag[j]:.2f}",
            "-" if j == 0 else f"{lag_sd[j]:.2f}",
        )
    console.print(table)
    rejected = [e for e in result.entries if e.rejected]
    for e in rejected:
        console.print(f"video {e.video} left out: {e.rejected}", highlight=False)
    console.print(
        f"wrote {len(result.files)} files into {result.out}/ (target.csv, target_sinefit.csv, "
        "trials.csv, summary.html)"
    )
    if result.failed:
        n = len(result.failed)
        errors.print(
            f"[yellow]warning:[/] {n} of {n + len(result.trials)} trials could not be analysed "
            f"({escape(', '.join(result.failed))}); the results are those of the others, and "
            "trials.csv says why (exit status 3).",
            highlight=False,
        )
        raise typer.Exit(FAILED_TRIALS)
