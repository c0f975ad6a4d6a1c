"""The frame rule: which positions and frames of a trial its segmentation uses.

- Every point missing in a frame is first filled by a cubic spline in time, for runs of at
  most ``max_gap`` tracked frames inside the trial (`signals.fill_short_gaps`); never at
  the trial's edges, where that would extrapolate.
- A **spine point** still missing (a longer run, or at an edge) is left out of that
  frame's curve, which runs through the points the frame has
  (`segmentation.segment_frame`).
- The **reference points** (`REFERENCE_ROLES`: the snout tip, spine_1 at the head base and
  both hips) place the head and the reference length L, the frame of reference of every
  joint; a frame where one of them is still missing cannot be segmented.
- A frame is **used** when its reference points are there (tracked or filled) and its
  spine can be cut into the segments (its remaining points reach past the last segment,
  it crosses the hip line). A frame that is not used is **left out**: at the trial's edges
  it trims the trial, inside it is a hole the smoothing fits through.
- A trial is **refused** with fewer than `MIN_FRAMES` used frames between its edges, or
  fewer than `MIN_USED_SHARE` of them.

Positions are those `depth.horizontal_positions` gives: a point counts as tracked in a
frame where the top view saw it (the side view gives, or the fit estimates, its depth).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from salamuscle.base.errors import InputError

REFERENCE_ROLES = ("snout_tip", "spine_1", "hip_left", "hip_right")
MIN_FRAMES = 5  # fewer used frames cannot be smoothed or cut in cycles
# Below half of its frames used, a trial's holes are wider than what they hold: its
# tracking needs looking at rather than a number.
MIN_USED_SHARE = 0.5
MAX_LISTED = 3  # points or frames a sentence names before it counts the rest


@dataclass(frozen=True)
class Frames:
    """The frames of a trial the segmentation uses: ``start``, ``stop`` the rows kept
    (``start:stop``, trimmed at the edges); ``used`` (stop - start,) True for the frames
    kept that are used; ``trimmed`` the sentence saying why the trial was trimmed ("" if
    it was not); ``left_out`` the sentence naming the frames left out inside ("" if
    none)."""

    start: int
    stop: int
    used: np.ndarray
    trimmed: str
    left_out: str

    @property
    def n_left_out(self) -> int:
        return int((~self.used).sum())


def _span(frames: np.ndarray, rows: list[int]) -> str:
    """'frame 7', 'frames 7 to 19' or 'frames 7, 13 and 19' for the sorted ``rows``."""
    if len(rows) == 1:
        return f"frame {frames[rows[0]]}"
    if rows == list(range(rows[0], rows[-1] + 1)):
        return f"frames {frames[rows[0]]} to {frames[rows[-1]]}"
    shown = [str(frames[r]) for r in rows[:MAX_LISTED]]
    more = len(rows) - MAX_LISTED
    if more > 0:
        return f"frames {', '.join(shown)} and {more} more"
    return f"frames {', '.join(shown[:-1])} and {shown[-1]}"


def _views(top_seen: np.ndarray, side_seen: np.ndarray, rows, p: int) -> str:
    """Which view lacks point ``p`` in ``rows``: the top view alone decides a horizontal
    position, so 'the top view' or 'both views'."""
    both = not side_seen[rows, p].any()
    return "both views" if both else "the top view"


def _why_missing(missing, top_seen, side_seen, roles, frames, rows: list[int], edge: str) -> str:
    """The reference points missing in ``rows``, each with its frames: 'snout_tip is
    untracked in the top view up to frame 7'. ``edge``: 'start', 'end' or 'inside'."""
    parts = []
    for p in np.flatnonzero(missing[rows].any(axis=0)):
        gone = [r for r in rows if missing[r, p]]
        where = _views(top_seen, side_seen, gone, p)
        if edge == "start":
            when = f"up to frame {frames[max(gone)]}"
        elif edge == "end":
            when = f"from frame {frames[min(gone)]}"
        else:
            when = f"in {_span(frames, gone)}"
        nearest = max(gone) if edge == "start" else -min(gone)
        parts.append((nearest, f"{roles[p]} in {where} {when}"))
    # Nearest the kept frames first: the point that set the edge.
    parts = [text for _, text in sorted(parts, key=lambda item: -item[0])]
    if len(parts) > MAX_LISTED:
        parts = [*parts[: MAX_LISTED - 1], f"{len(parts) - MAX_LISTED + 1} more points"]
    return _join(parts, " is untracked in ")


def _join(parts: list[str], verb: str) -> str:
    if not parts:
        return ""
    parts = [parts[0].replace(" in ", verb, 1), *parts[1:]]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def _why_unsegmented(skipped: dict[int, str], frames, rows: list[int]) -> str:
    """The segmentation's reasons for ``rows``: 'frame 40 could not be segmented (the
    tracked spine is ...)'."""
    reasons: dict[str, list[int]] = {}
    for r in rows:
        if r in skipped:
            reasons.setdefault(skipped[r].rstrip("."), []).append(r)
    parts = [
        f"{_span(frames, listed)} could not be segmented ({reason})"
        for reason, listed in sorted(reasons.items(), key=lambda item: item[1][0])
    ]
    if len(parts) > MAX_LISTED:
        parts = [*parts[: MAX_LISTED - 1], f"{len(parts) - MAX_LISTED + 1} more reasons"]
    return ", ".join(parts)


def choose(
    plane: np.ndarray,
    top_seen: np.ndarray,
    side_seen: np.ndarray,
    roles: list[str],
    frames: np.ndarray,
    skipped: dict[int, str],
    max_gap: int,
) -> Frames:
    """The frames to use, by the rule of the module docstring. ``plane`` (F, P, 2) the
    positions (cm) after their short gaps were filled, NaN where missing, ``top_seen``
    and ``side_seen`` (F, P) which points each view tracked, ``frames`` (F,) the video
    frame numbers, ``skipped`` the frames the segmentation could not cut (index to reason,
    `segmentation.Segmented.skipped`). InputError when too few frames are left."""
    index = [roles.index(r) for r in REFERENCE_ROLES]
    missing = np.zeros(plane.shape[:2], dtype=bool)
    missing[:, index] = ~np.isfinite(plane[:, index]).all(axis=2)
    used = ~missing.any(axis=1)
    used[list(skipped)] = False
    # A frame without a reference point says so once: not again as a segmentation failure.
    skipped = {r: why for r, why in skipped.items() if not missing[r].any()}
    count = frames.size
    rows = np.flatnonzero(used)
    if rows.size == 0:
        raise InputError(_none_used(missing, top_seen, side_seen, roles, frames, skipped))
    start, stop = int(rows[0]), int(rows[-1]) + 1
    trimmed = ""
    if start > 0 or stop < count:
        why = []
        for span, edge in ((range(0, start), "start"), (range(stop, count), "end")):
            span = list(span)
            if span:
                reasons = [
                    _why_missing(missing, top_seen, side_seen, roles, frames, span, edge),
                    _why_unsegmented(skipped, frames, span),
                ]
                why.append(", and ".join(r for r in reasons if r))
        trimmed = (
            f"trimmed to frames {frames[start]} to {frames[stop - 1]} of {frames[0]} to "
            f"{frames[-1]}, as {'; and '.join(why)} (gaps are not extrapolated across the edges)"
        )
    inside = [r for r in range(start, stop) if not used[r]]
    left_out = ""
    if inside:
        reasons = [
            _why_missing(missing, top_seen, side_seen, roles, frames, inside, "inside"),
            _why_unsegmented(skipped, frames, inside),
        ]
        left_out = (
            f"{len(inside)} of the {stop - start} frames from {frames[start]} to "
            f"{frames[stop - 1]} are left out, as "
            + "; and ".join(r for r in reasons if r)
            + f" (a point is filled in time for at most {max_gap} tracked frames in a row, "
            "--max-gap)"
        )
    kept = int(used[start:stop].sum())
    if kept < MIN_FRAMES or kept < MIN_USED_SHARE * (stop - start):
        detail = left_out or trimmed
        raise InputError(
            f"only {kept} of its {count} frames can be segmented (at least {MIN_FRAMES} and "
            f"{MIN_USED_SHARE:.0%} of the frames between the first and the last are needed)"
            + (f": {detail}." if detail else ".")
        )
    return Frames(start, stop, used[start:stop], trimmed, left_out)


def _none_used(missing, top_seen, side_seen, roles, frames, skipped) -> str:
    """Why no frame of a trial can be used: a reference point never tracked, or the
    segmentation's first reason."""
    never = [roles[p] for p in np.flatnonzero(missing.all(axis=0))]
    if never:
        which = ", ".join(never)
        return (
            f"{which} {'is' if len(never) == 1 else 'are'} not tracked in the top view in any "
            "frame; the segments need the snout tip, spine_1 (the head base) and both hips."
        )
    if skipped:
        first = min(skipped)
        return f"no frame can be segmented; frame {frames[first]}: {skipped[first]}"
    return "no frame has the snout tip, spine_1 and both hips tracked at once."
