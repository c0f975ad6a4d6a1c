"""The command line run in-process (typer's CliRunner): what `salamuscle ARGS` prints and
its exit status, without starting an interpreter each time. One test per command group
still runs the real `python -m salamuscle` in a subprocess."""

import contextlib
from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

from salamuscle.cli import app


@dataclass(frozen=True)
class Done:
    """The result in the shape of `subprocess.CompletedProcess`."""

    returncode: int
    stdout: str
    stderr: str


def cli(*args, cwd: Path | None = None) -> Done:
    """Run ``salamuscle ARGS`` in ``cwd`` (default: where the test runs)."""
    with contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext():
        result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception  # a crash is a crash, not an exit status to compare
    return Done(result.exit_code, result.stdout, result.stderr)


@dataclass(frozen=True)
class FitSwum:
    """A small fit's export and its swim: the exported parameter file, the swim's
    metrics.json, the fit's own best error and the store's summary of its best set."""

    exported: Path
    metrics: dict
    fitted_error: float
    best_evaluation: dict


def fit_export_swim(folder: Path, space, name: str, *fit_args) -> FitSwum:
    """`fit` on ``space`` (6 x 2 CMA-ES, 6 s swims at BDF2 2 ms; ``fit_args`` added),
    `runs export` of its best set, then `swim` of the export, all under ``folder``; each
    command must exit 0."""
    import json

    from salamuscle.fitting.store import RunStore

    store, exported = folder / "runs.sqlite", folder / "best.toml"
    fitted = cli(
        "fit", "--space", space, "--population", "6", "--iterations", "2",
        "--duration", "6", "--transient", "3", "--dt", "0.002", "--integrator", "bdf2",
        "--store", store, "--name", name, *fit_args,
    )  # fmt: skip
    assert fitted.returncode == 0, fitted.stderr
    done = cli("runs", "export", name, "--store", store, "--out", exported)
    assert done.returncode == 0, done.stderr
    swum = cli(
        "swim", "--params", exported, "--duration", "6", "--transient", "3",
        "--no-animation", "--no-step-check", "--out", folder / "swim",
    )  # fmt: skip
    assert swum.returncode == 0, swum.stderr
    metrics = json.loads((folder / "swim" / "metrics.json").read_text())
    best = RunStore(store).run(name).best_evaluation
    return FitSwum(exported, metrics, best["error"], best)
