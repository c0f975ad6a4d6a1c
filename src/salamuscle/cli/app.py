"""The typer app, its consoles, shared options and the error handling every command uses."""

from __future__ import annotations

import functools
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from salamuscle.base.errors import InputError
from salamuscle.base.version import __version__
from salamuscle.model import morphology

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
AnimationOption = Annotated[
    bool, typer.Option("--animation/--no-animation", help="Write the animation.")
]
OverwriteOption = Annotated[
    bool, typer.Option("--overwrite", help="Replace an earlier result in the folder.")
]
WaterOption = Annotated[
    list[str] | None,
    typer.Option(
        "--water",
        help="A water coefficient NAME=VALUE, repeatable: density, reactive (the share of "
        "Lighthill's tail-tip reactive force, 0-1) or "
        "<head|body|tail>_<normal_drag|tangential_drag|added_mass>.",
    ),
]
MomentArmOption = Annotated[
    str,
    typer.Option(
        help="The muscles' moment arm: thesis (r/2) or consistent (r/2 sec^2(theta/2), "
        "muscle power = joint power)."
    ),
]

MotorArmatureOption = Annotated[
    float,
    typer.Option(
        help="Rotor inertia of a motor through its gearbox at each actuated joint (kg*m^2; "
        "0: the thesis' Webots body; the robot's modules: 0.005, docs/robot.md)."
    ),
]

EmgWaveSpeedOption = Annotated[
    float,
    typer.Option(
        help="Speed of the reconstructed EMG's wave from head to tail, BL per cycle "
        "(1: the thesis' assumed one cycle of lag per body length; allowed 0.2-20, "
        "plausible about 0.7-2, docs/timing.md)."
    ),
]


def water_options(options: list[str] | None) -> dict[str, float]:
    """``--water NAME=NUMBER`` options as a dict, each checked by `Water.with_options`."""
    from salamuscle.model.water import Water

    changes = {}
    for option in options or []:
        key, sep, value = option.partition("=")
        try:
            if not sep:
                raise ValueError
            changes[key.strip()] = float(value)
        except ValueError:
            raise InputError(
                f"--water takes NAME=NUMBER (e.g. body_normal_drag=3.1), got {option!r}."
            ) from None
    Water().with_options(**changes)
    return changes


class StopFlag:
    """A stop asked for by a signal (Ctrl-C, and ``signals`` beside it): the first sets the
    flag (a loop that asks it each round ends cleanly) and prints ``notice``; a second
    raises KeyboardInterrupt. Its handlers replace whatever the process inherited, ignored
    included, and the previous ones come back on exit."""

    def __init__(self, notice: str, signals: tuple[int, ...] = (signal.SIGINT,)) -> None:
        self.notice, self.signals = notice, signals
        self.received: int | None = None  # the first signal's number

    def __enter__(self) -> StopFlag:
        self._previous = {s: signal.signal(s, self._handle) for s in self.signals}
        return self

    def __exit__(self, *exc) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)

    def _handle(self, signum, frame) -> None:
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = signum
        errors.print(self.notice, highlight=False)

    @property
    def requested(self) -> bool:
        return self.received is not None

    def __call__(self) -> bool:
        return self.requested

    @property
    def exit_status(self) -> int:
        """The shell's status for a process ended by the signal received: 128 + its number."""
        return 128 + int(self.received)


# What a command interrupted by the user says: it writes its files only once complete.
INTERRUPTED = "interrupted; the output folder was left as it was."


def clean_errors(command):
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
            errors.print(INTERRUPTED, highlight=False)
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
