"""Campaigns: a TOML list of runs done one after another, each resumable.

    [defaults]            # optional: any FitConfig setting, for every run
    population = 200
    iterations = 200

    [[runs]]
    name = "Opti_9seg_notail_w62_Full_1Hz_1"
    robot = "salamander"
    tail = false
    space = "full"
    seed = 1

A run already done in the store is skipped, one stopped or killed is resumed, a new one is
started; so running the same campaign again continues where it stopped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from salamuscle.base import tomlfile
from salamuscle.base.errors import InputError
from salamuscle.fitting.run import FitConfig, FitResult, IterationReport, run_fit
from salamuscle.fitting.store import RunStore


@dataclass(frozen=True)
class Campaign:
    """Named run configurations, in order."""

    runs: list[tuple[str, FitConfig]]


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a whole campaign file before any run starts."""
    where = str(path)
    data = tomlfile.load(path)
    tomlfile.check_keys(where, data, {"defaults", "runs"}, {"runs"})
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError(f"{where}: [defaults] must be a table.")
    runs = data["runs"]
    if not isinstance(runs, list) or not runs or not all(isinstance(r, dict) for r in runs):
        raise InputError(f"{where}: runs must be a non-empty list of [[runs]] tables.")
    built, seen = [], set()
    for i, entry in enumerate(runs, start=1):
        if "name" not in entry:
            raise InputError(f"{where}: run {i} has no name.")
        name = str(entry["name"])
        if name in seen:
            raise InputError(f"{where}: the run name {name!r} appears twice.")
        seen.add(name)
        settings = defaults | {k: v for k, v in entry.items() if k != "name"}
        try:
            config = FitConfig.from_dict(settings)
        except TypeError as exc:
            raise InputError(f"{where}: run {name!r}: {exc}.") from None
        except InputError as exc:
            raise InputError(f"{where}: run {name!r}: {exc}") from None
        config.build()  # files and spaces are checked now, not hours into the campaign
        built.append((name, config))
    return Campaign(built)


def run_campaign(
    campaign: Campaign,
    store: RunStore,
    *,
    executor=None,
    on_run: Callable[[str, str], None] = lambda name, action: None,
    progress: Callable[[IterationReport], None] = lambda report: None,
    should_stop: Callable[[], bool] = lambda: False,
) -> list[FitResult]:
    """Do every run in order: skip the done ones, resume the unfinished, start the new.
    ``on_run(name, action)`` is told which (``"skip"``, ``"resume"``, ``"start"``)."""
    known = set(store.names())
    results = []
    for name, config in campaign.runs:
        if name in known and store.run(name).status == "done":
            on_run(name, "skip")
            continue
        resume = name in known
        on_run(name, "resume" if resume else "start")
        result = run_fit(
            None if resume else config,
            store,
            name,
            resume=resume,
            executor=executor,
            progress=progress,
            should_stop=should_stop,
        )
        results.append(result)
        if result.status == "stopped":
            break
    return results
