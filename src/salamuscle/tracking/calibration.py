"""From corrected pixels of the two X-ray views to 3D world coordinates in cm (thesis 2.1.2).

World frame (cm): x along the tank (seen by both views), y across the tank (seen by the top
view; the side view's depth), z vertical (seen by the side view; the top view's depth).
Pixels follow the import convention of :mod:`salamuscle.tracking.tracks` (origin
bottom-left, y up); each image axis is assumed to run along its world axis.

Step 1, lens distortion: :class:`DistortionTable` maps distorted to corrected pixels by
piecewise-linear interpolation of a measured grid.

Step 2, pixels to cm: an X-ray image is a point-source projection, so by Thales the size of
a pixel in cm grows linearly with the distance from the source. A view is calibrated by the
px/cm scale measured on two planes of the calibration cube (:func:`cube_scales`); between
and beyond them the cm/px ratio 1/scale is linear in depth. The top view needs each point's
height z, which the side view gives, and the side view needs its lateral position y, which
the top view gives: :meth:`Calibration.reconstruct` solves both at once, in closed form.

See docs/calibration.md for the equations and the file formats.
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass, field
from numbers import Real
from pathlib import Path

import numpy as np
from scipy.interpolate import LinearNDInterpolator
from scipy.spatial import Delaunay, QhullError, cKDTree

from salamuscle.base import tomlfile
from salamuscle.base.errors import InputError
from salamuscle.tracking.tracks import TrackingWarning

DISTORTION_COLUMNS = ("distorted_x", "distorted_y", "corrected_x", "corrected_y")

_VIEW_POINTS = ("principal_point_px", "principal_point_cm")
_VIEW_NUMBERS = ("near_scale_px_per_cm", "far_scale_px_per_cm", "near_depth_cm", "far_depth_cm")
_VIEW_KEYS = set(_VIEW_POINTS + _VIEW_NUMBERS)
_VIEW_OPTIONAL = {"distortion", "image_size_px"}
_VIEW_AXES = {"top": ("x", "y", "z"), "side": ("x", "z", "y")}  # in-plane a, b; depth


def _points(where: str, name: str, value) -> np.ndarray:
    """``value`` as a float array of shape (..., 2)."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape[-1] != 2:
        raise InputError(f"{where}: {name} must have shape (..., 2), got {array.shape}.")
    return array


class DistortionTable:
    """Lens-distortion correction from a lookup table: ``distorted`` (N, 2) pixel positions
    as the camera records them and ``corrected`` (N, 2) where they belong. Positions in
    between are interpolated linearly on the Delaunay triangulation of ``distorted``; there
    is no extrapolation, a point outside the table's convex hull is corrected to NaN.
    ``source`` names the table in messages."""

    def __init__(self, distorted, corrected, source: str = "") -> None:
        where = f"distortion table {source}".rstrip()
        distorted = np.array(distorted, dtype=float)
        corrected = np.array(corrected, dtype=float)
        for name, array in (("distorted", distorted), ("corrected", corrected)):
            if array.ndim != 2 or array.shape[1] != 2:
                raise InputError(f"{where}: {name} must have shape (N, 2), got {array.shape}.")
            if not np.all(np.isfinite(array)):
                raise InputError(f"{where}: {name} positions must be finite numbers.")
        if distorted.shape != corrected.shape:
            raise InputError(
                f"{where}: {distorted.shape[0]} distorted but {corrected.shape[0]} corrected "
                "positions."
            )
        if distorted.shape[0] < 3:
            raise InputError(f"{where}: needs at least 3 points, got {distorted.shape[0]}.")
        for name, array in (("distorted", distorted), ("corrected", corrected)):
            _refuse_duplicates(where, name, array)
        spread = np.linalg.svd(distorted - distorted.mean(axis=0), compute_uv=False)
        if spread[1] <= 1e-9 * spread[0]:
            raise InputError(f"{where}: the distorted positions all lie on one line.")
        try:
            triangulation = Delaunay(distorted)
        except QhullError as exc:  # pragma: no cover - degenerate cases are refused above
            raise InputError(f"{where}: cannot triangulate the distorted positions.") from exc
        distorted.setflags(write=False)
        corrected.setflags(write=False)
        self.distorted = distorted
        self.corrected = corrected
        self.source = source
        self._where = where
        self._interpolate = LinearNDInterpolator(triangulation, corrected, fill_value=np.nan)

    def __repr__(self) -> str:
        return f"DistortionTable({self.distorted.shape[0]} points, source={self.source!r})"

    def correct(self, points, strict: bool = False) -> np.ndarray:
        """Corrected positions (..., 2) of the distorted pixel positions ``points`` (..., 2).

        NaN inputs stay NaN. A finite point outside the table's convex hull becomes NaN too
        (:meth:`outside` tells which); with ``strict`` such points are an InputError that
        says how many there are."""
        points = _points(self._where, "points", points)
        flat = points.reshape(-1, 2)
        out = np.full(flat.shape, np.nan)
        finite = np.all(np.isfinite(flat), axis=1)
        if np.any(finite):
            out[finite] = self._interpolate(flat[finite])
        missed = finite & ~np.all(np.isfinite(out), axis=1)
        if strict and np.any(missed):
            raise InputError(
                f"{self._where}: {int(missed.sum())} of {int(finite.sum())} points fall outside "
                "the table's convex hull, where there is no correction; extend the table."
            )
        return out.reshape(points.shape)

    def covers(self, width_px: float, height_px: float) -> bool:
        """Whether the table's convex hull holds the whole image, 0 to ``width_px`` by 0 to
        ``height_px`` (the hull is convex, so its four corners suffice; half a pixel of
        slack at each edge, where pixel centres end)."""
        corners = np.array(
            [
                [0.5, 0.5],
                [width_px - 0.5, 0.5],
                [0.5, height_px - 0.5],
                [width_px - 0.5, height_px - 0.5],
            ]
        )
        return not bool(self.outside(corners).any())

    def extent(self) -> str:
        """The distorted positions' bounding box, in words, for messages."""
        lo, hi = self.distorted.min(axis=0), self.distorted.max(axis=0)
        return f"x {lo[0]:.0f} to {hi[0]:.0f} px, y {lo[1]:.0f} to {hi[1]:.0f} px"

    def outside(self, points) -> np.ndarray:
        """Boolean (...,): which finite points of ``points`` (..., 2) lie outside the table's
        convex hull (NaN points are not counted as outside)."""
        points = _points(self._where, "points", points)
        finite = np.all(np.isfinite(points), axis=-1)
        corrected = self.correct(points)
        return finite & ~np.all(np.isfinite(corrected), axis=-1)


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool | np.bool_)


def _refuse_duplicates(where: str, name: str, array: np.ndarray) -> None:
    _, first, counts = np.unique(array, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        row = int(first[np.argmax(counts > 1)])
        again = [i for i in range(array.shape[0]) if np.array_equal(array[i], array[row])][1]
        x, y = array[row]
        raise InputError(
            f"{where}: the {name} position ({x:g}, {y:g}) appears twice (points {row + 1} and "
            f"{again + 1})."
        )


def read_distortion_table(path: str | Path) -> DistortionTable:
    """The distortion table in the CSV file at ``path``: header
    ``distorted_x,distorted_y,corrected_x,corrected_y`` (px), one grid point a row; lines
    starting with ``#`` and blank lines are skipped."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(enumerate(f, start=1))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}.") from None
    except UnicodeDecodeError:
        raise InputError(f"{path} is not UTF-8 text.") from None
    lines = [(n, line) for n, line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: empty distortion table.")
    rows = csv.reader(line for _, line in lines)
    header = [cell.strip().lstrip("\ufeff") for cell in next(rows)]
    if tuple(header) != DISTORTION_COLUMNS:
        raise InputError(
            f"{path} line {lines[0][0]}: the header must be {','.join(DISTORTION_COLUMNS)}, "
            f"got {','.join(header)}."
        )
    values = []
    for (number, _), row in zip(lines[1:], rows, strict=True):
        if len(row) != len(DISTORTION_COLUMNS):
            raise InputError(
                f"{path} line {number}: expected {len(DISTORTION_COLUMNS)} values, got {len(row)}."
            )
        parsed = []
        for column, cell in zip(DISTORTION_COLUMNS, row, strict=True):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(
                    f"{path} line {number}: {column} must be a finite number, got {cell!r}."
                )
            parsed.append(value)
        values.append(parsed)
    table = np.array(values, dtype=float).reshape(-1, 4)
    return DistortionTable(table[:, :2], table[:, 2:], source=str(path))


@dataclass(frozen=True, eq=False)
class ViewCalibration:
    """The point-source projection of one view.

    ``principal_point_px`` (2,): the corrected pixel where the central ray (the
    perpendicular from the source to the detector) hits, the centre of magnification;
    ``principal_point_cm`` (2,): the world coordinates of that ray in this view's in-plane
    axes, (x, y) for the top view, (x, z) for the side view; ``near_scale_px_per_cm`` and
    ``far_scale_px_per_cm``: px per cm on the calibration cube's plane nearer the source and
    on the one farther from it; ``near_depth_cm`` and ``far_depth_cm``: the world depth
    coordinate of those planes (z for the top view, y for the side view); ``distortion``:
    the view's lens-distortion table, if any; ``name`` names the view in messages;
    ``image_size_px`` (width, height), if given, is checked against the distortion table:
    a table that does not cover the image gives a `TrackingWarning` (tracked points
    outside it are refused when a trial is analysed).

    The cm/px ratio 1/scale is linear in depth (exact for a point source, by Thales). It is
    extrapolated beyond the two planes, which is exact as far as the model holds (flat
    detector parallel to the planes), but every error of the two measured scales grows with
    the distance from the cube."""

    principal_point_px: np.ndarray
    principal_point_cm: np.ndarray
    near_scale_px_per_cm: float
    far_scale_px_per_cm: float
    near_depth_cm: float
    far_depth_cm: float
    distortion: DistortionTable | None = None
    name: str = ""
    image_size_px: tuple[float, float] | None = None
    _cm_per_px: tuple[float, float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        view = f"the {self.name} view's" if self.name else "the view's"
        for attr in ("principal_point_px", "principal_point_cm"):
            value = np.array(getattr(self, attr), dtype=float)
            if value.shape != (2,) or not np.all(np.isfinite(value)):
                raise InputError(
                    f"calibration: {view} {attr} must be 2 finite numbers, got "
                    f"{getattr(self, attr)!r}."
                )
            value.setflags(write=False)
            object.__setattr__(self, attr, value)
        for plane in ("near", "far"):
            scale = getattr(self, f"{plane}_scale_px_per_cm")
            depth = getattr(self, f"{plane}_depth_cm")
            if not _is_number(scale):
                raise InputError(
                    f"calibration: {view} {plane} scale must be a number, got {scale!r}."
                )
            if not (math.isfinite(scale) and scale > 0):
                raise InputError(
                    f"calibration: {view} {plane} scale must be > 0 px/cm, got {scale:g}."
                )
            if not (_is_number(depth) and math.isfinite(depth)):
                raise InputError(
                    f"calibration: {view} {plane} depth must be a finite number, got {depth!r}."
                )
            object.__setattr__(self, f"{plane}_scale_px_per_cm", float(scale))
            object.__setattr__(self, f"{plane}_depth_cm", float(depth))
        if self.near_depth_cm == self.far_depth_cm:
            raise InputError(
                f"calibration: {view} near and far depths must differ, both are "
                f"{self.near_depth_cm:g} cm."
            )
        if self.distortion is not None and not isinstance(self.distortion, DistortionTable):
            raise InputError(f"calibration: {view} distortion must be a DistortionTable.")
        if self.image_size_px is not None:
            size = np.array(self.image_size_px, dtype=float)
            if size.shape != (2,) or not np.all(np.isfinite(size) & (size > 0)):
                raise InputError(
                    f"calibration: {view} image_size_px must be 2 positive numbers (width, "
                    f"height), got {self.image_size_px!r}."
                )
            object.__setattr__(self, "image_size_px", (float(size[0]), float(size[1])))
            table = self.distortion
            if table is not None and not table.covers(*size):
                warnings.warn(
                    f"{view} distortion table {table.source} ({table.extent()}) does not cover "
                    f"the {size[0]:g} x {size[1]:g} px image; tracked points outside it have no "
                    "correction and are refused.",
                    TrackingWarning,
                    stacklevel=3,
                )
        # cm/px = c0 + c1 * depth through the two planes.
        near, far = 1.0 / self.near_scale_px_per_cm, 1.0 / self.far_scale_px_per_cm
        slope = (far - near) / (self.far_depth_cm - self.near_depth_cm)
        object.__setattr__(self, "_cm_per_px", (near - slope * self.near_depth_cm, slope))

    @property
    def source_depth_cm(self) -> float:
        """The depth of the X-ray source the two scales imply (where the cm/px ratio
        vanishes); ±inf when the scales are equal (a parallel beam). A sanity check: it
        should match the setup's source position."""
        c0, c1 = self._cm_per_px
        if c1 == 0:
            return math.copysign(math.inf, self.near_depth_cm - self.far_depth_cm)
        return -c0 / c1

    def cm_per_px_at(self, depth_cm) -> np.ndarray:
        """The cm/px ratio at depth ``depth_cm`` (any shape): linear in depth through the two
        cube planes, extrapolated beyond them; NaN depth gives NaN."""
        c0, c1 = self._cm_per_px
        ratio = c0 + c1 * np.asarray(depth_cm, dtype=float)
        if np.any(ratio <= 0):
            raise InputError(
                f"calibration: depth {np.asarray(depth_cm)[ratio <= 0].flat[0]:g} cm is at or "
                f"beyond the {self.name or 'view'}'s X-ray source (depth "
                f"{self.source_depth_cm:g} cm)."
            )
        return ratio

    def scale_at(self, depth_cm) -> np.ndarray:
        """px/cm at depth ``depth_cm`` (any shape): ``near_scale`` and ``far_scale`` on the
        two cube planes, 1/scale linear in depth between and beyond them."""
        return 1.0 / self.cm_per_px_at(depth_cm)

    def to_plane_cm(self, px, depth_cm) -> np.ndarray:
        """In-plane world cm (..., 2) of corrected pixels ``px`` (..., 2) at depth
        ``depth_cm`` (broadcast against ``px[..., 0]``):
        ``(px - principal_point_px) / scale(depth) + principal_point_cm``."""
        px = _points("calibration", "px", px)
        ratio = self.cm_per_px_at(depth_cm)
        return (px - self.principal_point_px) * ratio[..., None] + self.principal_point_cm

    def project(self, in_plane_cm, depth_cm) -> np.ndarray:
        """The forward model, the inverse of :meth:`to_plane_cm`: corrected pixels (..., 2)
        of world points with in-plane coordinates ``in_plane_cm`` (..., 2) at depth
        ``depth_cm``. No lens distortion is applied."""
        in_plane_cm = _points("calibration", "in_plane_cm", in_plane_cm)
        ratio = self.cm_per_px_at(depth_cm)
        return (in_plane_cm - self.principal_point_cm) / ratio[..., None] + self.principal_point_px

    def correct(self, px, strict: bool = False) -> np.ndarray:
        """``px`` (..., 2) corrected for lens distortion (unchanged without a table)."""
        px = _points("calibration", "px", px)
        return px if self.distortion is None else self.distortion.correct(px, strict=strict)


@dataclass(frozen=True, eq=False)
class Calibration:
    """The two views' calibrations, in the world frame described in the module docstring."""

    top: ViewCalibration
    side: ViewCalibration

    def __post_init__(self) -> None:
        for name in ("top", "side"):
            if not isinstance(getattr(self, name), ViewCalibration):
                raise InputError(f"calibration: {name} must be a ViewCalibration.")

    def reconstruct(
        self, top_px, side_px, *, strict: bool = False, return_disagreement: bool = False
    ):
        """World coordinates (..., 3) (x, y, z) in cm of points seen at ``top_px`` and
        ``side_px`` (..., 2) (raw pixels, as imported; the views' distortion tables are
        applied first, ``strict`` as in :meth:`DistortionTable.correct`).

        The top view gives (x, y) as a linear function of the cm/px ratio at depth z, the
        side view (x, z) as one of the ratio at depth y; both ratios are linear in depth, so
        y and z solve a 2x2 linear system per point, in closed form. x is the mean of the
        two views' x; with ``return_disagreement`` the result is ``(xyz, dx)`` where ``dx``
        (...) is top x minus side x, in cm, a check of the calibration. A point missing
        (NaN) in either view, or outside a distortion table, is NaN."""
        top = self.top.correct(top_px, strict=strict)
        side = self.side.correct(side_px, strict=strict)
        try:
            top, side = np.broadcast_arrays(top, side)
        except ValueError:
            raise InputError(
                f"calibration: top pixels {top.shape} and side pixels {side.shape} do not match."
            ) from None
        tu, tv = np.moveaxis(top - self.top.principal_point_px, -1, 0)
        su, sv = np.moveaxis(side - self.side.principal_point_px, -1, 0)
        (t0, t1), (s0, s1) = self.top._cm_per_px, self.side._cm_per_px
        (tx, ty), (sx, sz) = self.top.principal_point_cm, self.side.principal_point_cm
        # y = ty + tv * (t0 + t1 z),  z = sz + sv * (s0 + s1 y)
        r_y, r_z = ty + tv * t0, sz + sv * s0
        a, b = tv * t1, sv * s1
        det = 1.0 - a * b
        with np.errstate(divide="ignore", invalid="ignore"):
            y = (r_y + a * r_z) / det
            z = (r_z + b * r_y) / det
        top_ratio, side_ratio = t0 + t1 * z, s0 + s1 * y
        finite = np.isfinite(tu + tv + su + sv)
        bad = finite & ~((top_ratio > 0) & (side_ratio > 0) & (det != 0))
        if np.any(bad):
            raise InputError(
                f"calibration: {int(bad.sum())} points have no position in front of both X-ray "
                "sources; the calibration does not fit these pixels."
            )
        x_top = tx + tu * top_ratio
        x_side = sx + su * side_ratio
        # A point with one pixel coordinate missing is missing.
        xyz = np.where(finite[..., None], np.stack([(x_top + x_side) / 2, y, z], axis=-1), np.nan)
        dx = np.where(finite, x_top - x_side, np.nan)
        if return_disagreement:
            return xyz, dx
        return xyz

    def project(self, xyz) -> tuple[np.ndarray, np.ndarray]:
        """The forward model: corrected top and side pixels (..., 2) of world points ``xyz``
        (..., 3) cm, without lens distortion."""
        xyz = np.asarray(xyz, dtype=float)
        if xyz.ndim == 0 or xyz.shape[-1] != 3:
            raise InputError(f"calibration: xyz must have shape (..., 3), got {xyz.shape}.")
        x, y, z = np.moveaxis(xyz, -1, 0)
        top = self.top.project(np.stack([x, y], axis=-1), z)
        side = self.side.project(np.stack([x, z], axis=-1), y)
        return top, side


def _view_from_toml(path: Path, name: str, table) -> ViewCalibration:
    where = f"{path} [{name}]"
    if not isinstance(table, dict):
        raise InputError(f"{path}: {name} must be a table ([{name}]), got {table!r}.")
    tomlfile.check_keys(where, table, _VIEW_KEYS | _VIEW_OPTIONAL, _VIEW_KEYS)
    a, b, depth = _VIEW_AXES[name]
    values: dict = {}
    for key in _VIEW_POINTS:
        value = table[key]
        if isinstance(value, list) and len(value) != 2:
            raise InputError(f"{where}: {key} needs 2 values ({a}, {b}), got {len(value)}.")
        values[key] = tomlfile.numbers(where, key, value, 2)
    for key in _VIEW_NUMBERS:
        values[key] = tomlfile.number(where, key, table[key])
    for key, value in values.items():
        if not np.all(np.isfinite(value)):
            raise InputError(f"{where}: {key} must be finite, got {table[key]!r}.")
    for key in ("near_scale_px_per_cm", "far_scale_px_per_cm"):
        if values[key] <= 0:
            raise InputError(f"{where}: {key} must be > 0 px/cm, got {values[key]:g}.")
    if values["near_depth_cm"] == values["far_depth_cm"]:
        raise InputError(
            f"{where}: near_depth_cm and far_depth_cm must differ (they are the {depth} of two "
            f"cube planes), both are {values['near_depth_cm']:g}."
        )
    distortion = None
    if "distortion" in table:
        file = table["distortion"]
        if not isinstance(file, str) or not file:
            raise InputError(f"{where}: distortion must be a file name, got {file!r}.")
        distortion = read_distortion_table(path.parent / file)
    size = None
    if "image_size_px" in table:
        value = table["image_size_px"]
        if isinstance(value, list) and len(value) != 2:
            raise InputError(
                f"{where}: image_size_px needs 2 values (width, height), got {value!r}."
            )
        size = tuple(tomlfile.numbers(where, "image_size_px", table["image_size_px"], 2))
    return ViewCalibration(distortion=distortion, name=name, image_size_px=size, **values)


def read_calibration(path: str | Path) -> Calibration:
    """The calibration in the TOML file at ``path``: tables ``[top]`` and ``[side]`` with
    the keys of :class:`ViewCalibration` (see docs/calibration.md); ``distortion`` is the
    name of a distortion-table CSV, relative to the TOML file."""
    path = Path(path)
    data = tomlfile.load(path)
    tomlfile.check_keys(str(path), data, {"top", "side"}, {"top", "side"})
    return Calibration(
        top=_view_from_toml(path, "top", data["top"]),
        side=_view_from_toml(path, "side", data["side"]),
    )


def cube_scales(dots_px, spacing_cm: float = 10.0) -> float:
    """px per cm of one calibration-cube plane from the (corrected) pixel positions
    ``dots_px`` (N, 2) of its dots, a regular grid ``spacing_cm`` apart: the median
    distance from each dot to its nearest neighbour, divided by the spacing. NaN rows
    (untracked dots) are ignored."""
    dots = np.asarray(dots_px, dtype=float)
    if dots.ndim != 2 or dots.shape[1] != 2:
        raise InputError(f"cube: the dots must have shape (N, 2), got {dots.shape}.")
    if not (_is_number(spacing_cm) and math.isfinite(spacing_cm) and spacing_cm > 0):
        raise InputError(f"cube: the dot spacing must be > 0 cm, got {spacing_cm!r}.")
    dots = dots[np.all(np.isfinite(dots), axis=1)]
    if dots.shape[0] < 2:
        raise InputError(f"cube: needs at least 2 tracked dots, got {dots.shape[0]}.")
    distance, _ = cKDTree(dots).query(dots, k=2)
    nearest = distance[:, 1]
    if np.any(nearest == 0):
        raise InputError("cube: two dots are at the same pixel position.")
    return float(np.median(nearest) / spacing_cm)
