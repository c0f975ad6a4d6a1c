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
