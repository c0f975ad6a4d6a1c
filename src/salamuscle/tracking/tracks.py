"""Tracked points of one trial, as every importer returns them.

Pixel convention after import: origin at the image's bottom-left corner, x to the right,
y upwards (importers flip files whose origin is top-left, given the image height).
Missing points are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from salamuscle.base.errors import InputError

VIEWS = ("top", "side")


class TrackingWarning(UserWarning):
    """Something in the tracks the pipeline worked around (a trial trimmed at its edges, a
    distortion table smaller than the image): the result stands, but look at the input."""


@dataclass(frozen=True)
class Tracks:
    """``frames`` (F,) the tracked frame numbers, increasing; ``labels`` the tracked points'
    names as the file gives them; ``views`` maps a view name (``top``, ``side``) to pixel
    positions (F, len(labels), 2), NaN where a point was not tracked; ``source`` names the
    file(s)."""

    frames: np.ndarray
    labels: tuple[str, ...]
    views: dict[str, np.ndarray]
    source: str = ""

    def __post_init__(self) -> None:
        frames = np.asarray(self.frames)
        if frames.ndim != 1 or frames.size == 0:
            raise InputError(f"{self.source}: no tracked frames.")
        if np.any(np.diff(frames) <= 0):
            raise InputError(f"{self.source}: frame numbers must increase.")
        if len(set(self.labels)) != len(self.labels):
            raise InputError(f"{self.source}: a point label appears twice.")
        for view, xy in self.views.items():
            if view not in VIEWS:
                raise InputError(f"{self.source}: unknown view {view!r}; use top or side.")
            if np.shape(xy) != (frames.size, len(self.labels), 2):
                raise InputError(
                    f"{self.source}: view {view} has shape {np.shape(xy)}, expected "
                    f"({frames.size}, {len(self.labels)}, 2)."
                )

    def point(self, view: str, label: str) -> np.ndarray:
        """Pixel track (F, 2) of one point in one view."""
        if view not in self.views:
            raise InputError(f"{self.source}: there is no {view} view.")
        if label not in self.labels:
            raise InputError(f"{self.source}: there is no tracked point {label!r}.")
        return self.views[view][:, self.labels.index(label)]
