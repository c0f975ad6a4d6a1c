"""Synthetic X-ray tracks of a swimmer with known kinematics, seen through a known camera.

The body is a chain cut exactly as the robot segmentation cuts it: a head, then links of
length d = L/4.5 whose joint angles are theta_j(t) = A_j sin(2 pi f t - Phi_j), the lags
continuing down a tail of a few more links. The chain swims at speed U along a direction
of the tank at a height that oscillates a little (so the depth-dependent scale matters).
Its vertebral points (every d/3 along the chain), snout tip and hips are projected into a
top and a side view (point-source magnification, `calibration.ViewCalibration.project`),
bent by a radial lens distortion, rounded by tracking noise, and some frames lose some
points. The files written are those a user brings: the tracks (long CSV), a point map,
the calibration (TOML and distortion tables) and a trial sheet, so the whole pipeline can
be checked against the answers it should give.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from salamuscle.tracking.calibration import ViewCalibration

IMAGE_SIZE = 1024.0  # px, square images
TAIL_LINKS = 4  # links behind the 8 segments, so the spine reaches past segment 8
POINTS_PER_LINK = 3


@dataclass(frozen=True)
class Camera:
    """Both views of a synthetic rig and its radial distortion k1 (relative to the image
    half-diagonal)."""

    top: ViewCalibration
    side: ViewCalibration
    k1: float = 0.04

    @classmethod
    def default(cls) -> Camera:
        # A 40 cm field of view; across the 10 cm cube the plane nearer the source is
        # magnified 12-16 % more than the far one.
        centre = np.array([IMAGE_SIZE / 2, IMAGE_SIZE / 2])
        top = ViewCalibration(centre, np.array([15.0, 0.0]), 29.0, 25.0, 10.0, 0.0)
        side = ViewCalibration(centre, np.array([15.0, 5.0]), 28.0, 25.0, -5.0, 5.0)
        return cls(top, side)

    def distort(self, px: np.ndarray) -> np.ndarray:
        """Radial distortion about the image centre: r' = r (1 + k1 (r/R)^2)."""
        centre = IMAGE_SIZE / 2
        rel = (px - centre) / (IMAGE_SIZE / np.sqrt(2))
        r2 = np.sum(rel**2, axis=-1, keepdims=True)
        return centre + (px - centre) * (1 + self.k1 * r2)


@dataclass(frozen=True)
class SyntheticSwim:
    """The known answers: per joint ``amplitude_rad`` and lag behind the previous joint
    ``phase_lag_rad`` (7,), ``frequency`` (Hz), ``speed_cm_per_s``, the segment length
    ``segment_cm`` (L = 4.5 segments), the head length, the heading of the swim (rad)."""

    amplitude_rad: np.ndarray = field(
        default_factory=lambda: np.array([0.085, 0.11, 0.171, 0.228, 0.26, 0.261, 0.392, 0.462])
    )
    phase_lag_rad: np.ndarray = field(
        default_factory=lambda: np.array([0.91, 1.14, 0.81, 0.63, 0.64, 0.67, 0.79])
    )
    frequency: float = 4.0
    speed_cm_per_s: float = 20.0
    segment_cm: float = 1.6
    head_cm: float = 1.8
    direction_rad: float = 0.3
    height_cm: float = 4.0
    heave_cm: float = 0.8

    @property
    def reference_cm(self) -> float:
        return 4.5 * self.segment_cm


def body_points(swim: SyntheticSwim, time: np.ndarray) -> dict[str, np.ndarray]:
    """World positions (T, 3) cm of every tracked role at ``time`` (s)."""
    n = swim.amplitude_rad.size
    phase = np.concatenate([[0.0], np.cumsum(swim.phase_lag_rad)])
    tail_phase = phase[-1] + swim.phase_lag_rad[-1] * np.arange(1, TAIL_LINKS + 1)
    amp = np.concatenate([swim.amplitude_rad, np.full(TAIL_LINKS, swim.amplitude_rad[-1])])
    all_phase = np.concatenate([phase, tail_phase])
    theta = amp * np.sin(2 * np.pi * swim.frequency * time[:, None] - all_phase)  # (T, J)
    links = n + TAIL_LINKS  # behind the head
    # Headings of the head and of each link, body frame: phi_j = phi_{j-1} - theta_j.
    heading = np.concatenate([np.zeros((time.size, 1)), -np.cumsum(theta, axis=1)], axis=1)
    forward = np.stack([np.cos(heading), np.sin(heading)], axis=-1)  # (T, links + 1, 2)
    joints = np.zeros((time.size, links + 1, 2))  # joint 1 (the head base) at the origin
    joints[:, 1:] = -np.cumsum(swim.segment_cm * forward[:, 1:], axis=1)
    snout = swim.head_cm * forward[:, 0]
    # Vertebral points every d/3 along the chain from the head base.
    fractions = np.arange(POINTS_PER_LINK) / POINTS_PER_LINK
    spine = joints[:, :-1, None] + fractions[None, None, :, None] * (
        joints[:, 1:, None] - joints[:, :-1, None]
    )
    spine = np.concatenate([spine.reshape(time.size, -1, 2), joints[:, -1:]], axis=1)
    # Hips at 4.5 segments: the middle of link 5, either side of it.
    mid = 0.5 * (joints[:, 4] + joints[:, 5])
    left = np.stack([-forward[:, 5, 1], forward[:, 5, 0]], axis=-1)
    hips = mid + 0.5 * swim.segment_cm * left, mid - 0.5 * swim.segment_cm * left
    # Place the body: the mean axis along the swim's direction, the centroid moving at U.
    everything = np.concatenate([snout[:, None], spine], axis=1)
    mean_heading = np.arctan2(forward[..., 1].mean(), forward[..., 0].mean())
    turn = swim.direction_rad - mean_heading
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    centroid = everything.mean(axis=1)
    path = (
        swim.speed_cm_per_s
        * time[:, None]
        * np.array([np.cos(swim.direction_rad), np.sin(swim.direction_rad)])
    )
    height = swim.height_cm + swim.heave_cm * np.sin(2 * np.pi * swim.frequency * time)

    def place(xy):
        world_xy = (xy - centroid[:, None]) @ rot.T + path[:, None] + np.array([8.0, -1.0])
        z = np.broadcast_to(height[:, None], world_xy.shape[:2])
        return np.concatenate([world_xy, z[..., None]], axis=-1)

    points = {"snout_tip": place(snout[:, None])[:, 0]}
    points["hip_left"] = place(hips[0][:, None])[:, 0]
    points["hip_right"] = place(hips[1][:, None])[:, 0]
    for k, xyz in enumerate(np.moveaxis(place(spine), 1, 0), start=1):
        points[f"spine_{k}"] = xyz
    return points


def track_pixels(
    points: dict[str, np.ndarray],
    camera: Camera,
    noise_px: float,
    missing: float,
    rng: np.random.Generator,
    lose_edges: bool = False,
) -> dict[str, dict[str, np.ndarray]]:
    """Pixel tracks {view: {role: (T, 2)}} through the camera, with Gaussian noise of
    ``noise_px`` and a fraction ``missing`` of single points lost in single frames, each
    point in each view independently (as a tracker drops its low-likelihood points); the
    first and last frames keep every point unless ``lose_edges``."""
    out: dict[str, dict[str, np.ndarray]] = {"top": {}, "side": {}}
    for role, xyz in points.items():
        top = camera.top.project(xyz[:, [0, 1]], xyz[:, 2])
        side = camera.side.project(xyz[:, [0, 2]], xyz[:, 1])
        for view, px in (("top", top), ("side", side)):
            px = camera.distort(px) + rng.normal(0.0, noise_px, px.shape)
            lost = rng.random(px.shape[0]) < missing
            if not lose_edges:
                lost[[0, -1]] = False
            px[lost] = np.nan
            out[view][role] = px
    return out


def write_distortion_table(camera: Camera, path: Path, step: float = 32.0) -> Path:
    """The lookup table a lab would measure: a grid of corrected positions and where the
    lens puts them (distorted), covering the image with a margin."""
    grid = np.arange(-2 * step, IMAGE_SIZE + 2 * step + 1, step)
    corrected = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    distorted = camera.distort(corrected)
    rows = np.column_stack([distorted, corrected])
    np.savetxt(
        path,
        rows,
        delimiter=",",
        header="distorted_x,distorted_y,corrected_x,corrected_y",
        comments="",
        fmt="%.6f",
    )
    return path


def _view_toml(name: str, view: ViewCalibration, table: str) -> str:
    return "\n".join(
        [
            f"[{name}]",
            f"principal_point_px = [{view.principal_point_px[0]}, {view.principal_point_px[1]}]",
            f"principal_point_cm = [{view.principal_point_cm[0]}, {view.principal_point_cm[1]}]",
            f"near_scale_px_per_cm = {view.near_scale_px_per_cm}",
            f"far_scale_px_per_cm = {view.far_scale_px_per_cm}",
            f"near_depth_cm = {view.near_depth_cm}",
            f"far_depth_cm = {view.far_depth_cm}",
            f'distortion = "{table}"',
            f"image_size_px = [{IMAGE_SIZE}, {IMAGE_SIZE}]",
            "",
        ]
    )


def _cell(value: float) -> str:
    return "" if np.isnan(value) else f"{value:.3f}"


def _write_long(path: Path, frames, pixels, labels) -> None:
    lines = ["frame,view,point,x,y"]
    for view, tracks in pixels.items():
        for role, px in tracks.items():
            for frame, (x, y) in zip(frames, px, strict=True):
                lines.append(f"{frame},{view},{labels[role]},{_cell(x)},{_cell(y)}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _write_dltdv(path: Path, pixels, labels) -> None:
    """DLTdv xypts: camera 1 top, camera 2 side, top-left origin, a row per video frame."""
    columns = []
    header = []
    for role, label in labels.items():
        for cam, view in ((1, "top"), (2, "side")):
            px = pixels[view][role].copy()
            px[:, 1] = IMAGE_SIZE - px[:, 1]
            columns += [px[:, 0], px[:, 1]]
            header += [f"{label}_cam{cam}_X", f"{label}_cam{cam}_Y"]
    rows = np.column_stack(columns)
    lines = [",".join(header)]
    lines += [",".join("NaN" if np.isnan(v) else f"{v:.3f}" for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _write_deeplabcut(path: Path, tracks, labels) -> None:
    """A DeepLabCut analysis CSV of one view: frame index from 0, top-left origin; a lost
    point keeps a position but gets a likelihood (0.05) below the default threshold."""
    scorer = "DLC_resnet50_syntheticJan1shuffle1_100000"
    parts = [labels[role] for role in tracks]
    lines = [
        ",".join(["scorer"] + [scorer] * 3 * len(parts)),
        ",".join(["bodyparts"] + [part for part in parts for _ in range(3)]),
        ",".join(["coords"] + ["x", "y", "likelihood"] * len(parts)),
    ]
    size = next(iter(tracks.values())).shape[0]
    for index in range(size):
        cells = [str(index)]
        for px in tracks.values():
            x, y = px[index]
            if np.isnan(x):  # DeepLabCut always guesses a place, with a low likelihood
                cells += ["512.000", "512.000", "0.05"]
            else:
                cells += [f"{x:.3f}", f"{IMAGE_SIZE - y:.3f}", "0.99"]
        lines.append(",".join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


FORMATS = ("long", "dltdv", "deeplabcut")


def write_trials(
    folder: Path,
    frequencies: tuple[float, ...] = (3.0, 4.0, 5.0),
    cycles: float = 2.5,
    fps: float = 250.0,
    step: int = 3,
    noise_px: float = 0.5,
    missing: float = 0.02,
    seed: int = 0,
    swim: SyntheticSwim | None = None,
    camera: Camera | None = None,
    format: str = "long",
    every_frame: bool = False,
    lose_edges: bool = False,
) -> dict[str, Path]:
    """Write a complete synthetic data set into ``folder``: one trial per frequency (the
    speed grows with the frequency at a fixed stride, as the animals'), tracked every
    ``step``-th frame of a ``fps`` video (video frames numbered from 1, frame v at time
    (v - 1) / fps). ``format``: ``long`` (a long CSV of the tracked frames, bottom-left
    origin), ``dltdv`` (an xypts file with a row per video frame, top-left origin, NaN in
    the frames between the tracked ones unless ``every_frame``) or ``deeplabcut`` (one CSV
    per view with every video frame, top-left origin, named in the sheet's top_tracks and
    side_tracks). Top-left files need ``image_height`` = `IMAGE_SIZE`. ``missing`` and
    ``lose_edges`` as in `track_pixels`. Returns the paths of the trial sheet, calibration
    and point map."""
    if format not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}.")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    swim = SyntheticSwim() if swim is None else swim
    camera = Camera.default() if camera is None else camera
    rng = np.random.default_rng(seed)
    for view in ("top", "side"):
        write_distortion_table(camera, folder / f"{view}_distortion.csv")
    (folder / "calibration.toml").write_text(
        _view_toml("top", camera.top, "top_distortion.csv")
        + "\n"
        + _view_toml("side", camera.side, "side_distortion.csv"),
        encoding="utf-8",
    )
    columns = "video,kind,animal,start_frame,step_frame,end_frame,cycles,top,side,comments,tracks"
    per_view = format == "deeplabcut"
    sheet = [columns + (",top_tracks,side_tracks,fps" if per_view else ",fps")]
    labels = None
    for number, f in enumerate(frequencies, start=1):
        stride = swim.speed_cm_per_s / swim.frequency  # cm per cycle, kept across trials
        trial = SyntheticSwim(**{**swim.__dict__, "frequency": f, "speed_cm_per_s": stride * f})
        tracked = 1 + np.arange(0, round(cycles / f * fps) + 1, step)
        video = np.arange(1, tracked[-1] + 1)
        dense = per_view or every_frame
        frames = video if dense else tracked
        points = body_points(trial, (frames - 1) / fps)
        pixels = track_pixels(points, camera, noise_px, missing, rng, lose_edges)
        labels = {role: f"pt{k}" for k, role in enumerate(points, start=1)}
        files = ""
        if format == "long":
            _write_long(folder / f"trial{number}.csv", frames, pixels, labels)
            files = f"trial{number}.csv"
        elif format == "dltdv":
            if not dense:  # a row for every video frame, NaN between the tracked ones
                rows = {}
                for view, tracks in pixels.items():
                    rows[view] = {}
                    for role, px in tracks.items():
                        full = np.full((video.size, 2), np.nan)
                        full[tracked - 1] = px
                        rows[view][role] = full
                pixels = rows
            _write_dltdv(folder / f"trial{number}_xypts.csv", pixels, labels)
            files = f"trial{number}_xypts.csv"
        else:
            for view in ("top", "side"):
                _write_deeplabcut(folder / f"trial{number}_{view}.csv", pixels[view], labels)
            files = f",trial{number}_top.csv,trial{number}_side.csv"
        sheet.append(
            f"{27000 + number},swim,1,{tracked[0]},{step},{tracked[-1]},{int(cycles)},OK,OK,"
            f"synthetic {f:g} Hz,{files},{fps:g}"
        )
    sheet.append("27999,fall-swim,2,,,,,,,not tracked,," + (",," if per_view else ""))
    (folder / "trials.csv").write_text("\n".join(sheet) + "\n", encoding="utf-8")
    (folder / "point_map.csv").write_text(
        "label,role\n" + "".join(f"{label},{role}\n" for role, label in labels.items()),
        encoding="utf-8",
    )
    return {
        "sheet": folder / "trials.csv",
        "calibration": folder / "calibration.toml",
        "point_map": folder / "point_map.csv",
    }
