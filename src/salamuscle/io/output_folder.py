"""Result folders that bad input or an interruption cannot damage: a folder holding an
earlier result is only replaced when asked, and new files are written into a hidden
staging folder beside it and moved in only once all of them exist."""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from salamuscle.base.errors import InputError


def check_replaceable(out: Path, marker: str, overwrite: bool, holds: str) -> None:
    """Refuse ``out`` when it is not a folder, or when it holds ``marker`` (an earlier
    result, described as ``holds``) and ``overwrite`` is off."""
    if out.exists() and not out.is_dir():
        raise InputError(f"the output {out} exists and is not a folder.")
    if (out / marker).exists() and not overwrite:
        raise InputError(f"{out} already holds {holds}; choose another --out or pass --overwrite.")


def write_staged(out: Path, write: Callable[[Path], list[Path]]) -> list[Path]:
    """Call ``write(staging)``, which writes its files into the staging folder and returns
    their paths, then move them into ``out`` (created if needed) keeping their relative
    paths. Returns the paths in ``out``. The staging folder is removed whatever happens."""
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}-", dir=out.parent))
    try:
        files = write(staging)
        out.mkdir(exist_ok=True)
        moved = []
        for path in files:
            dest = out / path.relative_to(staging)
            dest.parent.mkdir(parents=True, exist_ok=True)
            path.replace(dest)
            moved.append(dest)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return moved


def write_study(
    out: Path,
    metrics: dict,
    pages: Callable[[Path], list[Path]],
    overwrite: bool,
    holds: str,
    marker: str = "study.json",
) -> list[Path]:
    """A study's folder: ``marker`` holding ``metrics`` as JSON (non-finite numbers
    refused) beside the files ``pages(folder)`` writes, staged (`write_staged`); a folder
    holding an earlier study (``marker``, described as ``holds``) is replaced only with
    ``overwrite``. Returns the files written."""
    out = Path(out)
    check_replaceable(out, marker, overwrite, holds)

    def write(folder: Path) -> list[Path]:
        path = folder / marker
        path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        return [path, *pages(folder)]

    return write_staged(out, write)
