"""The timing term of the fitness (issue 24, docs/fitting.md "Fitting the timing too"): how
far a swim's activation onsets, after each muscle's longest length, lie from a reference
pattern along the body, and the front of kinematic error against that distance.

The reference is a CSV in the format of the packaged ``published_emg_timing.csv``: one row
per position, with the columns ``position_bl`` (BL behind the snout) and
``onset_after_longest_cycles`` (cycles; negative: while the muscle lengthens); other
columns are ignored. `salamuscle study inverse` writes its answer in this format
(``needed_timing.csv``), so a fit can be pulled towards the timing the body needs, or
towards the animal's.

The distance of a swim is the root mean square, over the reference's rows, of the circular
difference (in (-0.5, 0.5] cycle) between the reference onset and the swim's left-muscle
onset at that position. The swim's onsets are those of `salamuscle.analysis.Timing`
(circular means over the window's cycles), interpolated linearly between the joints and
held beyond the first and last. A swim without an onset at some joint (no burst) scores
the largest distance there, 0.5 cycle.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from salamuscle import analysis
from salamuscle.base import validation
from salamuscle.base.csvfile import read_numeric_csv
from salamuscle.base.errors import InputError
from salamuscle.reference import published_emg_timing

COLUMNS = ("position_bl", "onset_after_longest_cycles")
WORST = 0.5  # cycle: the largest circular difference


@dataclass(frozen=True)
class TimingReference:
    """Reference onsets (cycles after the longest length) at positions (BL)."""

    position_bl: np.ndarray
    onset_after_longest_cycles: np.ndarray
    source: str

    def __post_init__(self) -> None:
        pos = validation.finite(f"{self.source}: position_bl", self.position_bl, " BL")
        onset = validation.finite(
            f"{self.source}: onset_after_longest_cycles", self.onset_after_longest_cycles
        )
        if pos.ndim != 1 or pos.size == 0 or pos.shape != onset.shape:
            raise InputError(
                f"{self.source}: needs one onset per position, at least one; got "
                f"{pos.size} positions and {onset.size} onsets."
            )
        object.__setattr__(self, "position_bl", pos.copy())
        object.__setattr__(self, "onset_after_longest_cycles", onset.copy())


def published_reference() -> TimingReference:
    """The packaged published fish onsets (docs/timing.md, "Published onset and offset
    phases")."""
    table = published_emg_timing()
    return TimingReference(
        table.position_bl, table.onset_after_longest_cycles, "published_emg_timing.csv"
    )


def read_reference(path: str | Path) -> TimingReference:
    """A reference CSV (module docstring); lines starting with ``#`` are comments."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"cannot read the timing reference {path}: no such file.")
    values = read_numeric_csv(path, COLUMNS)
    return TimingReference(values["position_bl"], values["onset_after_longest_cycles"], str(path))


def load_reference(spec: str | None) -> TimingReference:
    """``spec`` None or ``"published"``: the packaged fish onsets; otherwise a CSV path."""
    return published_reference() if spec in (None, "published") else read_reference(spec)


def write_reference(path: Path, positions_bl, onsets, source: str) -> Path:
    """Write onsets (cycles) at positions (BL) as a reference CSV, ``source`` in its first
    (comment) line; NaN onsets are left out."""
    keep = np.isfinite(onsets)
    with open(path, "w", encoding="utf-8", newline="") as handle:
        handle.write(f"# source: {source}\n")
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        for x, onset in zip(np.asarray(positions_bl)[keep], np.asarray(onsets)[keep], strict=True):
            writer.writerow([f"{x:.6g}", f"{onset:.6g}"])
    return path


def timing_distance(
    onsets: np.ndarray, positions_bl: np.ndarray, reference: TimingReference
) -> np.ndarray:
    """Distance (cycles, module docstring) of each swim's left-muscle ``onsets`` (P, n)
    at the joints' ``positions_bl`` (n,) from ``reference``, (P,)."""
    onsets = np.atleast_2d(np.asarray(onsets, dtype=float))
    out = np.empty(onsets.shape[0])
    for p, row in enumerate(onsets):
        seen = np.isfinite(row)
        if not seen.any():
            out[p] = WORST
            continue
        # Unwrapped along the body before interpolating, so that a wave through a cycle's
        # boundary is not averaged across it.
        unwrapped = row[seen][0] + np.concatenate(
            [[0.0], np.cumsum(analysis.wrap_cycles(np.diff(row[seen])))]
        )
        at = np.interp(reference.position_bl, positions_bl[seen], unwrapped)
        gap = np.abs(analysis.wrap_cycles(at - reference.onset_after_longest_cycles))
        # A joint without a burst next to a reference position counts as the worst there.
        nearest = np.abs(positions_bl[:, None] - reference.position_bl[None, :]).argmin(axis=0)
        gap = np.where(seen[nearest], gap, WORST)
        out[p] = float(np.sqrt(np.mean(gap * gap)))
    return out


def pareto_front(error: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Indices of the points (error, distance) no other point beats in both (ties kept
    once), ordered by error; non-finite points are left out."""
    error, distance = np.asarray(error, dtype=float), np.asarray(distance, dtype=float)
    candidates = np.flatnonzero(np.isfinite(error) & np.isfinite(distance))
    order = candidates[np.lexsort((distance[candidates], error[candidates]))]
    front, best = [], np.inf
    for i in order:
        if distance[i] < best:
            front.append(int(i))
            best = distance[i]
    return np.array(front, dtype=int)
