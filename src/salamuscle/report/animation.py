"""Animation of a simulated swimmer seen from above, its muscles coloured by activation
(the thesis' "BodyMuscleActivity" video).

Geometry, in the engine's convention (`salamuscle.engine.dynamics`, `salamuscle.model.joint`):
each link's forward direction points from its back end towards the head, and its left is
that direction turned 90 degrees counter-clockwise. A joint angle theta > 0 bends the body
concave to the left, so the drawn left muscle is then the shorter one, as the model's.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import animation as mpl_animation
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import LinearSegmentedColormap, Normalize
from matplotlib.figure import Figure

from salamuscle.base import validation
from salamuscle.base.errors import InputError
from salamuscle.model.morphology import Robot
from salamuscle.simulate import Trajectory

VIEW_WIDTH_BL = 1.3  # width of the view box, in body lengths
FIGSIZE = (6.0, 4.0)  # inches
AXES_RECT = (0.12, 0.13, 0.7, 0.8)  # left, bottom, width, height (figure fractions)
COLORBAR_RECT = (0.86, 0.13, 0.03, 0.8)
SPINE_COLOR = "#222222"
UNRECORDED_COLOR = "#8c8c8c"  # muscles whose activation was not recorded
_TIME_TOLERANCE = 1e-9  # s, for comparing recorded instants with requested ones


def activation_colormap() -> LinearSegmentedColormap:
    """Light grey at activation 0 to red at 1 (the top of matplotlib's "Reds"); NaN (not
    recorded) maps to a darker grey."""
    reds = matplotlib.colormaps["Reds"]
    cmap = LinearSegmentedColormap.from_list(
        "activation", ["#d9d9d9", reds(0.45), reds(0.75), reds(0.95)]
    )
    return cmap.with_extremes(bad=UNRECORDED_COLOR)


@dataclass(frozen=True)
class MuscleFrames:
    """What each animation frame draws, F frames.

    ``time`` (F,) s, recorded instants; ``spine`` (F, n_points, 2) m, snout tip, joints,
    tail tip; ``muscles`` (F, n_actuated, 2, 2, 2) m: for each actuated joint and side
    (0 left, 1 right) a segment of two end points (x, y), from the middle of the link in
    front of the joint to the middle of the link behind it, each end offset sideways by half
    its link's width; ``activation`` (F, n_actuated, 2), 0..1, NaN where not recorded.
    """

    time: np.ndarray
    spine: np.ndarray
    muscles: np.ndarray
    activation: np.ndarray

    @property
    def n_frames(self) -> int:
        return self.time.shape[0]


def ffmpeg_available() -> bool:
    """Whether matplotlib's ffmpeg program (needed for .mp4) is on the PATH."""
    return shutil.which(matplotlib.rcParams["animation.ffmpeg_path"]) is not None


def _link_widths(robot: Robot) -> np.ndarray:
    """Width (m) of every rigid link from the head back, tail plates included."""
    widths = [m.width for m in robot.modules]
    if robot.tail is not None:
        widths += [s.width for s in robot.tail.segments]
    return np.array(widths, dtype=float)


def _frame_indices(
    time: np.ndarray, usable: np.ndarray, start: float, fps: float, seconds: float | None
) -> np.ndarray:
    """Indices of the recorded instants nearest to start, start + 1/fps, ... (at or after
    ``start``, among the ``usable`` ones), without repeats."""
    candidates = np.flatnonzero(usable & (time >= start - _TIME_TOLERANCE))
    if candidates.size == 0:
        raise InputError(
            f"no recorded instant with a finite state at or after start = {start:g} s "
            f"(the recording ends at {time[-1]:g} s)."
        )
    end = time[candidates[-1]]
    if seconds is not None:
        end = min(end, start + seconds)
    n = math.floor((end - start) * fps + 1e-6) + 1
    targets = start + np.arange(max(n, 1)) / fps
    t = time[candidates]
    after = np.searchsorted(t, targets)  # first candidate at or after each target
    lo, hi = np.clip(after - 1, 0, t.size - 1), np.clip(after, 0, t.size - 1)
    nearest = np.where(np.abs(t[lo] - targets) <= np.abs(t[hi] - targets), lo, hi)
    return np.unique(candidates[nearest])


def body_outline_frames(
    trajectory: Trajectory,
    robot: Robot,
    set_index: int = 0,
    start: float = 0.0,
    fps: float = 10.0,
    seconds: float | None = None,
) -> MuscleFrames:
    """Spine and muscle lines of parameter set ``set_index`` at about ``fps`` frames per
    simulated second, from the recorded instants at or after ``start`` (s), for at most
    ``seconds`` simulated seconds (default: to the end); nearest recorded instants, no
    interpolation. Instants where the state stopped being finite are left out."""
    points = np.asarray(trajectory.points, dtype=float)
    n_sets, n_time, n_points = points.shape[:3]
    if isinstance(set_index, bool) or not isinstance(set_index, int | np.integer):
        raise InputError(f"set_index must be a whole number, got {set_index!r}.")
    if not 0 <= set_index < n_sets:
        raise InputError(f"set_index must lie in 0..{n_sets - 1}, got {set_index}.")
    fps = float(validation.positive("fps", fps, " frames/s"))
    start = float(validation.finite("start", start, " s"))
    if seconds is not None:
        seconds = float(validation.positive("seconds", seconds, " s"))
    widths = _link_widths(robot)
    na = trajectory.n_actuated
    if widths.size != n_points - 1 or na != robot.n_joints:
        raise InputError(
            f"robot {robot.name!r} has {widths.size} links and {robot.n_joints} actuated joints, "
            f"but the trajectory has {n_points - 1} links and {na} actuated joints."
        )
    if n_time == 0:
        raise InputError("the trajectory has no recorded instants to animate.")
    time = np.asarray(trajectory.time, dtype=float)
    usable = np.isfinite(points[set_index]).all(axis=(1, 2))
    idx = _frame_indices(time, usable, start, fps, seconds)

    spine = points[set_index, idx]  # (F, N, 2)
    forward = spine[:, :-1] - spine[:, 1:]  # back end -> front end of each link
    forward /= np.linalg.norm(forward, axis=-1, keepdims=True)
    left = np.stack([-forward[..., 1], forward[..., 0]], axis=-1)  # forward turned +90 deg
    middle = 0.5 * (spine[:, :-1] + spine[:, 1:])
    # Joint j (1..na) sits at point j, between link j-1 (in front) and link j (behind).
    front, back = np.arange(na), np.arange(1, na + 1)
    sides = np.array([1.0, -1.0])[:, None]  # left, right
    muscles = np.empty((idx.size, na, 2, 2, 2))
    for end, links in ((0, front), (1, back)):
        offset = 0.5 * widths[links, None] * left[:, links]  # (F, na, 2)
        muscles[:, :, :, end] = middle[:, links, None] + sides * offset[:, :, None]

    act = np.asarray(trajectory.activation, dtype=float)
    if act.shape[1] == 0:
        activation = np.full((idx.size, na, 2), np.nan)
    elif act.shape[1] == n_time:
        activation = act[set_index, idx].copy()
    else:
        raise InputError(
            f"the trajectory records activation at {act.shape[1]} instants but its state at "
            f"{n_time}; expected the same count, or none."
        )
    return MuscleFrames(time[idx].copy(), spine, muscles, activation)


def _writer(path: Path, fps: float) -> mpl_animation.AbstractMovieWriter:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return mpl_animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not ffmpeg_available():
            raise InputError(
                f"writing {path.name} needs the ffmpeg program, which is not on the PATH; "
                "install ffmpeg or write a .gif instead."
            )
        return mpl_animation.FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])
    raise InputError(
        f"animation file must end in .gif or .mp4, got {path.name!r} (suffix {suffix or 'none'})."
    )


def _centroids(spine: np.ndarray) -> np.ndarray:
    """Centre (m) of the spine curve in each frame, links weighted by their length."""
    middle = 0.5 * (spine[:, :-1] + spine[:, 1:])
    length = np.linalg.norm(spine[:, :-1] - spine[:, 1:], axis=-1)
    return (middle * length[..., None]).sum(axis=1) / length.sum(axis=1)[:, None]


def write_animation(
    trajectory: Trajectory,
    robot: Robot,
    path: Path,
    set_index: int = 0,
    start: float = 0.0,
    fps: float = 10.0,
    seconds: float | None = None,
    dpi: float = 80.0,
) -> Path:
    """Animate parameter set ``set_index`` seen from above into ``path`` (.gif, or .mp4 when
    ffmpeg is installed): the spine with dots at the joints, the muscles coloured by
    activation, in a view box 1.3 body lengths wide that follows the body's centroid.

    Frames as `body_outline_frames` (``fps`` frames per simulated second from ``start`` s,
    at most ``seconds`` s); the clip plays in real time. Returns ``path``.
    """
    path = Path(path)
    dpi = float(validation.positive("dpi", dpi, " dots/inch"))
    frames = body_outline_frames(trajectory, robot, set_index, start, fps, seconds)
    # Real-time playback: the frames' own spacing (coarser than 1/fps when recorded so).
    play_fps = 1.0 / float(np.median(np.diff(frames.time))) if frames.n_frames > 1 else fps
    writer = _writer(path, play_fps)
    path.parent.mkdir(parents=True, exist_ok=True)

    fig = Figure(figsize=FIGSIZE, dpi=dpi)  # outside pyplot: the caller's backend is untouched
    ax = fig.add_axes(AXES_RECT)
    box_w, box_h = AXES_RECT[2] * FIGSIZE[0], AXES_RECT[3] * FIGSIZE[1]
    half_x = 0.5 * VIEW_WIDTH_BL * robot.length
    half_y = half_x * box_h / box_w
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{robot.name}, set {set_index}: muscle activation", fontsize="medium")
    ax.grid(True, color="#eeeeee", linewidth=0.6)
    ax.set_axisbelow(True)

    cmap, norm = activation_colormap(), Normalize(0.0, 1.0)
    lw = 2.5 * dpi / 80.0
    n_points = frames.spine.shape[1]
    (spine_line,) = ax.plot(
        [],
        [],
        color=SPINE_COLOR,
        linewidth=1.4 * lw,
        marker="o",
        markersize=1.6 * lw,
        markevery=list(range(1, n_points - 1)),
        solid_capstyle="round",
        zorder=2,
    )
    muscles = LineCollection([], cmap=cmap, norm=norm, linewidths=lw, zorder=3)
    muscles.set_capstyle("round")
    ax.add_collection(muscles)
    colorbar = fig.colorbar(ScalarMappable(norm, cmap), cax=fig.add_axes(COLORBAR_RECT))
    colorbar.set_label("activation")
    recorded = not np.isnan(frames.activation).all()
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", ha="left")
    if not recorded:
        ax.text(
            0.98,
            0.97,
            "muscles not recorded",
            transform=ax.transAxes,
            va="top",
            ha="right",
            color=UNRECORDED_COLOR,
        )

    centre = _centroids(frames.spine)
    na = frames.muscles.shape[1]
    with writer.saving(fig, str(path), dpi):
        for k in range(frames.n_frames):
            spine_line.set_data(frames.spine[k, :, 0], frames.spine[k, :, 1])
            muscles.set_segments(frames.muscles[k].reshape(2 * na, 2, 2))
            muscles.set_array(frames.activation[k].reshape(2 * na))
            ax.set_xlim(centre[k, 0] - half_x, centre[k, 0] + half_x)
            ax.set_ylim(centre[k, 1] - half_y, centre[k, 1] + half_y)
            label.set_text(f"t = {frames.time[k]:.2f} s")
            writer.grab_frame()
    return path
