"""Importers of tracked 2D points (our long CSV, DLTdv ``xypts``, XMALab 2D points, DeepLabCut
CSV or HDF5), merging of single-view files, and the point map from tracked labels to skeletal roles.

Every reader returns a `Tracks` in pixels with the origin at the image's bottom-left corner and
y upwards: files with a top-left origin are flipped, y' = image_height - y (px); an
image_height given for a file read with a bottom-left origin is refused (it would flip
nothing). Missing points are NaN. Frames are video frame numbers: the long CSV's as written,
DLTdv's and XMALab's row index + ``first_frame``, DeepLabCut's frame index + ``first_frame``
(DeepLabCut counts from 0); ``first_frame`` is the number of the video's first frame, 1 by
default, as DLTdv, XMALab and the trial sheet count. Errors are `InputError` sentences naming
the file, the line and the column.
"""

from __future__ import annotations

import csv
import inspect
import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from salamuscle.base.errors import InputError
from salamuscle.tracking import dlc_hdf5
from salamuscle.tracking.tracks import VIEWS, Tracks

ORIGINS = ("top-left", "bottom-left")
FORMATS = ("long", "dltdv", "xmalab", "deeplabcut")
LONG_COLUMNS = ("frame", "view", "point", "x", "y")
POINT_MAP_COLUMNS = ("label", "role")
DEFAULT_CAMERAS: Mapping[int, str] = MappingProxyType({1: "top", 2: "side"})
DEFAULT_LIKELIHOOD = 0.6  # the pcutoff of DeepLabCut's project template (config.yaml)

_SIDES = ("left", "right")
_HEAD = ("snout_tip", "jaw_left", "jaw_right")
_FORELIMB = (
    "scapula_back",
    "scapula_front",
    "shoulder",
    "elbow",
    "wrist",
    "finger_root",
    "finger_tip",
)
_HINDLIMB = ("hip", "knee", "ankle", "toe_root", "toe_tip")
N_SPINE = 50

ROLES: tuple[str, ...] = (
    *_HEAD,
    *(f"{part}_{side}" for side in _SIDES for part in _FORELIMB),
    *(f"{part}_{side}" for side in _SIDES for part in _HINDLIMB),
    *(f"spine_{i}" for i in range(1, N_SPINE + 1)),
)
"""The skeletal points a tracked label can stand for: head, fore- and hindlimbs (left block,
then right), and ``spine_1`` (the first vertebra at the head base) to ``spine_50`` backwards."""

_DLTDV_COLUMN = re.compile(r"(pt\d+)_cam(\d+)_([XY])")
_XMALAB_COLUMN = re.compile(r"(.+)_cam(\d+)_([XY])")

HeightArg = float | Mapping[str, float] | None


# ---------------------------------------------------------------- shared helpers


def _lines(path: Path, comments: bool) -> list[tuple[int, list[str]]]:
    """(line number, stripped cells) of every line; with ``comments``, '#' lines and blank
    lines are dropped, otherwise only trailing blank lines (a blank line inside is kept as a
    row without cells)."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}.") from None
    except UnicodeDecodeError:
        raise InputError(f"{path} is not UTF-8 text.") from None
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if comments and (not line.strip() or line.lstrip().startswith("#")):
            continue
        try:
            cells = [c.strip() for c in next(csv.reader([line]))] if line.strip() else []
        except csv.Error as exc:
            raise InputError(f"{path}: line {number} is not valid CSV ({exc}).") from None
        rows.append((number, cells))
    while rows and not rows[-1][1]:
        rows.pop()
    if not rows:
        raise InputError(f"{path} is empty.")
    if not rows[0][1]:
        raise InputError(
            f"{path}: line {rows[0][0]} is empty; the file must start with its header."
        )
    return rows


def _number(cell: str, path: Path, line: int, column: str) -> float:
    """A pixel value; an empty cell or NaN is missing (NaN)."""
    if not cell:
        return math.nan
    try:
        value = float(cell)
    except ValueError:
        raise InputError(
            f"{path}: line {line}, column {column} holds {cell!r}, which is not a number."
        ) from None
    if math.isinf(value):
        raise InputError(
            f"{path}: line {line}, column {column} holds {cell!r}; a value must be finite "
            "(NaN or an empty cell for missing)."
        )
    return value


def _frame(cell: str, path: Path, line: int, column: str, hint: str = "") -> int:
    """A frame number: a whole number >= 0."""
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value.is_integer() and value >= 0):
        raise InputError(
            f"{path}: line {line}, column {column} holds {cell!r}, not a frame number "
            f"(a whole number >= 0){hint}."
        )
    return int(value)


def _check_origin(origin: str, image_height: HeightArg, path: Path, default: str = "") -> None:
    """Refuse an unknown origin, a top-left one without image_height, and an image_height
    that a bottom-left origin would ignore (``default`` names where that origin came from)."""
    if origin not in ORIGINS:
        raise InputError(f"origin must be 'top-left' or 'bottom-left', got {origin!r}.")
    if origin == "top-left" and image_height is None:
        raise InputError(
            f"{path} has a top-left origin, so image_height (px) is needed to flip y to the "
            "bottom-left origin; give it, or origin='bottom-left' if the file already is."
        )
    if origin == "bottom-left" and image_height is not None:
        raise InputError(
            f"{path} is read with a bottom-left origin{default}, so image_height "
            f"{image_height!r} would flip nothing; pass origin='top-left' (--origin top-left) "
            "if its y runs downwards, or leave image_height out."
        )


def _check_first_frame(first_frame) -> int:
    if isinstance(first_frame, bool) or not isinstance(first_frame, int | np.integer):
        raise InputError(f"first_frame must be a whole number, got {first_frame!r}.")
    if first_frame < 0:
        raise InputError(f"first_frame must be >= 0, got {first_frame}.")
    return int(first_frame)


def _flip(views: dict[str, np.ndarray], origin: str, image_height: HeightArg) -> None:
    """In place: y' = H - y for a top-left origin; H (px) one number or one per view."""
    if origin == "bottom-left":
        return
    for view, xy in views.items():
        if isinstance(image_height, Mapping):
            if view not in image_height:
                raise InputError(f"image_height gives no height for the {view} view.")
            height = image_height[view]
        else:
            height = image_height
        try:
            h = float(height)
        except (TypeError, ValueError):
            h = math.nan
        if not (math.isfinite(h) and h > 0):
            raise InputError(
                f"image_height of the {view} view must be a positive number of pixels, "
                f"got {height!r}."
            )
        xy[..., 1] = h - xy[..., 1]


def _check_pairs(
    path: Path, views: dict[str, np.ndarray], labels: list[str], lines: list[int]
) -> None:
    """Refuse a point with x but no y (or y but no x)."""
    for view, xy in views.items():
        half = np.isnan(xy[..., 0]) != np.isnan(xy[..., 1])
        if half.any():
            r, p = (int(i[0]) for i in np.nonzero(half))
            given, lacking = ("x", "y") if np.isnan(xy[r, p, 1]) else ("y", "x")
            raise InputError(
                f"{path}: line {lines[r]} gives {given} but no {lacking} for point "
                f"{labels[p]!r} in the {view} view; give both or neither."
            )


def _check_cameras(cameras: Mapping[int, str]) -> dict[int, str]:
    cameras = dict(cameras)
    if not cameras:
        raise InputError("cameras must map at least one camera number to a view (top, side).")
    for camera, view in cameras.items():
        if view not in VIEWS:
            raise InputError(f"cameras maps camera {camera} to {view!r}; use top or side.")
    if len(set(cameras.values())) != len(cameras):
        raise InputError(f"cameras maps two cameras to the same view: {cameras}.")
    return cameras


# ---------------------------------------------------------------- long format


def read_long_csv(
    path: str | Path, origin: str = "bottom-left", image_height: HeightArg = None
) -> Tracks:
    """Our long CSV: columns ``frame, view, point, x, y`` (any order, no others), one row per
    frame x view x point; ``view`` is top or side; x, y in px, empty (or NaN) when missing.
    '#' lines are comments. Frames are the sorted union, labels in order of appearance."""
    path = Path(path)
    _check_origin(origin, image_height, path, " (the long CSV's default)")
    rows = _lines(path, comments=True)
    _, header = rows[0]
    _check_header(path, header, LONG_COLUMNS)
    col = {name: header.index(name) for name in LONG_COLUMNS}
    if len(rows) == 1:
        raise InputError(f"{path} has a header but no data rows.")
    seen: dict[tuple[int, str, str], int] = {}
    values: dict[tuple[int, str, str], tuple[float, float]] = {}
    labels: list[str] = []
    for line, cells in rows[1:]:
        if len(cells) != len(header):
            raise InputError(
                f"{path}: line {line} has {len(cells)} cells, the header {len(header)}."
            )
        frame = _frame(cells[col["frame"]], path, line, "'frame'")
        view, point = cells[col["view"]], cells[col["point"]]
        if view not in VIEWS:
            raise InputError(f"{path}: line {line}, column 'view' holds {view!r}; use top or side.")
        if not point:
            raise InputError(f"{path}: line {line}, column 'point' is empty; name the point.")
        key = (frame, view, point)
        if key in seen:
            raise InputError(
                f"{path}: line {line} repeats frame {frame}, view {view}, point {point!r} "
                f"of line {seen[key]}; give each (frame, view, point) once."
            )
        seen[key] = line
        x = _number(cells[col["x"]], path, line, "'x'")
        y = _number(cells[col["y"]], path, line, "'y'")
        if math.isnan(x) != math.isnan(y):
            raise InputError(
                f"{path}: line {line} gives only one of x and y for point {point!r}; "
                "give both or leave both empty."
            )
        values[key] = (x, y)
        if point not in labels:
            labels.append(point)
    frames = sorted({key[0] for key in values})
    row_of = {f: i for i, f in enumerate(frames)}
    present = [v for v in VIEWS if any(key[1] == v for key in values)]
    views = {v: np.full((len(frames), len(labels), 2), np.nan) for v in present}
    for (frame, view, point), xy in values.items():
        views[view][row_of[frame], labels.index(point)] = xy
    _flip(views, origin, image_height)
    return Tracks(np.array(frames), tuple(labels), views, str(path))


def _check_header(path: Path, header: list[str], columns: tuple[str, ...]) -> None:
    """Exactly ``columns``, in any order, each once."""
    missing = [c for c in columns if c not in header]
    if missing:
        raise InputError(
            f"{path}: the header lacks the column(s) {', '.join(missing)} "
            f"(it must be {','.join(columns)}; found {','.join(header)})."
        )
    unknown = [c for c in header if c not in columns]
    if unknown:
        raise InputError(
            f"{path}: the header has unknown column(s) {', '.join(map(repr, unknown))} "
            f"(it must be {','.join(columns)})."
        )
    twice = [c for c in columns if header.count(c) > 1]
    if twice:
        raise InputError(f"{path}: the header names the column {twice[0]!r} twice.")


# ---------------------------------------------------------------- DLTdv and XMALab


def read_dltdv(
    path: str | Path,
    cameras: Mapping[int, str] = DEFAULT_CAMERAS,
    origin: str = "top-left",
    image_height: HeightArg = None,
    first_frame: int = 1,
) -> Tracks:
    """DLTdv (Hedrick 2008) ``*xypts.csv``: header ``pt1_cam1_X, pt1_cam1_Y, pt1_cam2_X, ...``,
    one row per video frame (frame = row index + ``first_frame``), NaN or empty where
    untracked; px. ``cameras`` maps camera numbers to views (cameras not named are skipped).
    Labels ``pt1``, ``pt2``, ... ``image_height`` (px) is one number or one per view."""
    return _read_wide(
        Path(path),
        _DLTDV_COLUMN,
        "DLTdv xypts",
        "ptN_camM_X/Y",
        cameras,
        origin,
        image_height,
        first_frame,
    )


def read_xmalab(
    path: str | Path,
    cameras: Mapping[int, str] = DEFAULT_CAMERAS,
    origin: str = "top-left",
    image_height: HeightArg = None,
    first_frame: int = 1,
) -> Tracks:
    """XMALab "2D points" export: header ``<marker>_cam1_X, <marker>_cam1_Y, <marker>_cam2_X,
    ...`` (marker names may hold underscores), one row per frame (frame = row index +
    ``first_frame``), NaN where untracked; px. Labels are the marker names; options as in
    `read_dltdv`."""
    return _read_wide(
        Path(path),
        _XMALAB_COLUMN,
        "XMALab 2D points",
        "<marker>_camN_X/Y",
        cameras,
        origin,
        image_height,
        first_frame,
    )


def _read_wide(
    path: Path,
    pattern: re.Pattern[str],
    what: str,
    form: str,
    cameras: Mapping[int, str],
    origin: str,
    image_height: HeightArg,
    first_frame: int,
) -> Tracks:
    cameras = _check_cameras(cameras)
    first_frame = _check_first_frame(first_frame)
    _check_origin(origin, image_height, path)
    rows = _lines(path, comments=False)
    _, header = rows[0]
    columns: dict[tuple[str, int, int], int] = {}
    labels: list[str] = []
    for i, name in enumerate(header):
        match = pattern.fullmatch(name)
        if match is None:
            raise InputError(
                f"{path}: column {i + 1} of the header is {name!r}; {what} headers have "
                f"only {form} columns."
            )
        key = (match.group(1), int(match.group(2)), "XY".index(match.group(3)))
        if key in columns:
            raise InputError(f"{path}: the header names the column {name!r} twice.")
        columns[key] = i
        if key[0] not in labels:
            labels.append(key[0])
    in_file = sorted({cam for _, cam, _ in columns})
    for label in labels:
        for cam in in_file:
            for axis in (0, 1):
                if (label, cam, axis) not in columns:
                    raise InputError(
                        f"{path}: the header has no column {label}_cam{cam}_{'XY'[axis]}; "
                        "every point needs an X and a Y column in every camera."
                    )
    absent = [cam for cam in cameras if cam not in in_file]
    if absent:
        raise InputError(
            f"{path} has no camera {absent[0]} (its header has camera(s) "
            f"{', '.join(map(str, in_file))}); map only those, e.g. cameras={{{in_file[0]}: "
            "'top'}."
        )
    data = rows[1:]
    if not data:
        raise InputError(f"{path} has a header but no data rows.")
    views = {view: np.full((len(data), len(labels), 2), np.nan) for view in cameras.values()}
    wanted = [
        (views[cameras[cam]], labels.index(label), axis, i)
        for (label, cam, axis), i in columns.items()
        if cam in cameras
    ]
    for r, (line, cells) in enumerate(data):
        if len(cells) != len(header):
            raise InputError(
                f"{path}: line {line} has {len(cells)} cells, the header {len(header)} "
                "(every video frame needs a full row, NaN where untracked)."
            )
        for xy, p, axis, i in wanted:
            xy[r, p, axis] = _number(cells[i], path, line, repr(header[i]))
    _check_pairs(path, views, labels, [line for line, _ in data])
    _flip(views, origin, image_height)
    return Tracks(np.arange(len(data)) + first_frame, tuple(labels), views, str(path))


# ---------------------------------------------------------------- DeepLabCut


def read_deeplabcut(
    path: str | Path,
    view: str = "top",
    likelihood_threshold: float = DEFAULT_LIKELIHOOD,
    origin: str = "top-left",
    image_height: HeightArg = None,
    first_frame: int = 1,
) -> Tracks:
    """DeepLabCut (single-animal) video analysis of one view, its CSV or its HDF5 file
    (``.h5``, DeepLabCut's default; told apart by the HDF5 signature, read with pandas and
    PyTables, `dlc_hdf5`). The CSV: header rows ``scorer, ...``, ``bodyparts, <part> x3,
    ...``, ``coords, x, y, likelihood, ...``, then one row per frame ``<frame index>, x, y,
    likelihood, ...``; the HDF5 file: the same table, its columns the levels scorer,
    bodyparts, coords, its index the frame index. px; DeepLabCut's index counts from 0, the
    frame number is index + ``first_frame``, so video frame 1 by default is index 0. A
    point whose likelihood is below ``likelihood_threshold`` (or NaN) becomes NaN."""
    path = Path(path)
    first_frame = _check_first_frame(first_frame)
    if view not in VIEWS:
        raise InputError(f"view must be top or side, got {view!r}.")
    threshold = check_likelihood(likelihood_threshold)
    _check_origin(origin, image_height, path)
    table = _deeplabcut_hdf5(path) if dlc_hdf5.is_hdf5(path) else _deeplabcut_csv(path)
    labels, frames, xyl, where = table
    likelihood = xyl[..., 2]
    with np.errstate(invalid="ignore"):
        bad = ~np.isnan(likelihood) & ~((likelihood >= 0.0) & (likelihood <= 1.0))
    if bad.any():
        r, p = (int(i[0]) for i in np.nonzero(bad))
        raise InputError(
            f"{path}: {where[r]}, column {3 * p + 4} ({labels[p]} likelihood) holds "
            f"{float(likelihood[r, p])!r}; a likelihood must lie in [0, 1]."
        )
    # NaN compares False: a point without a likelihood is dropped too.
    xy = np.where((likelihood >= threshold)[..., None], xyl[..., :2], np.nan)
    order = np.argsort(frames, kind="stable")
    xy = xy[order]
    views = {view: xy}
    _check_pairs(path, views, labels, [where[i] for i in order])
    _flip(views, origin, image_height)
    return Tracks(np.array(frames)[order] + first_frame, tuple(labels), views, str(path))


def check_likelihood(value) -> float:
    """A DeepLabCut likelihood threshold: a number in [0, 1]."""
    try:
        threshold = float(value)
    except (TypeError, ValueError):
        threshold = math.nan
    if isinstance(value, bool) or not 0.0 <= threshold <= 1.0:
        raise InputError(f"likelihood_threshold must lie in [0, 1], got {value!r}.")
    return threshold


def _deeplabcut_parts(path: Path, parts: list[str], coords: list[str], where: tuple[str, str]):
    """The body parts named by DeepLabCut's bodyparts and coords header (one cell per data
    column; ``where`` names the two rows in messages), each part over x, y, likelihood."""
    n = len(parts)
    if "likelihood" not in coords:
        raise InputError(
            f"{path} has no likelihood columns; only DeepLabCut's video-analysis output "
            "(x, y, likelihood per body part) is read, not labelled-data files."
        )
    if n < 3 or n % 3:
        raise InputError(
            f"{path} has {n} data columns; DeepLabCut gives 3 (x, y, likelihood) per body part."
        )
    labels: list[str] = []
    for g in range(0, n, 3):
        for k, coord in enumerate(("x", "y", "likelihood")):
            if coords[g + k] != coord:
                raise InputError(
                    f"{path}: {where[1]}, column {g + k + 2} is {coords[g + k]!r} "
                    f"where {coord!r} is expected (coords run x, y, likelihood)."
                )
        part = parts[g]
        if not part or parts[g + 1] != part or parts[g + 2] != part:
            raise InputError(
                f"{path}: {where[0]}, columns {g + 2}-{g + 4} name the body parts "
                f"{parts[g : g + 3]}; each part names its x, y and likelihood columns."
            )
        if part in labels:
            raise InputError(f"{path}: the body part {part!r} appears twice.")
        labels.append(part)
    return labels


def _unique_frames(path: Path, frames: list[int], where: list[str]) -> list[int]:
    """``frames`` refused if one appears twice (``where`` names each row in messages)."""
    seen: dict[int, str] = {}
    for frame, at in zip(frames, where, strict=True):
        if frame in seen:
            raise InputError(
                f"{path}: {at} repeats frame {frame} of {seen[frame]}; give each frame once."
            )
        seen[frame] = at
    return frames


_DLC_HINT = "; the first column must be the frame index (DeepLabCut video-analysis output)"


def _deeplabcut_csv(path: Path):
    """(labels, frames, x-y-likelihood (R, P, 3), where each row is) of a DeepLabCut CSV."""
    rows = _lines(path, comments=False)
    first = rows[0][1]
    if first[0] != "scorer":
        raise InputError(
            f"{path}: line {rows[0][0]} starts with {first[0]!r}, not 'scorer'; a DeepLabCut "
            "CSV starts with the header rows scorer, bodyparts, coords."
        )
    if len(rows) > 1 and rows[1][1][:1] == ["individuals"]:
        raise InputError(
            f"{path} is a multi-animal DeepLabCut file (line {rows[1][0]} is 'individuals'), "
            "which is not supported; export a single-animal CSV for each view."
        )
    for index, name in ((1, "bodyparts"), (2, "coords")):
        if len(rows) <= index or rows[index][1][:1] != [name]:
            found = rows[index][1][0] if len(rows) > index and rows[index][1] else "nothing"
            raise InputError(
                f"{path}: header line {index + 1} must start with {name!r}, found {found!r}."
            )
    n = len(first)
    for line, cells in rows[1:3]:
        if len(cells) != n:
            raise InputError(f"{path}: line {line} has {len(cells)} cells, the scorer row {n}.")
    labels = _deeplabcut_parts(
        path, rows[1][1][1:], rows[2][1][1:], (f"line {rows[1][0]}", f"line {rows[2][0]}")
    )
    data = rows[3:]
    if not data:
        raise InputError(f"{path} has header rows but no data rows.")
    xyl = np.full((len(data), len(labels), 3), np.nan)
    for r, (line, cells) in enumerate(data):
        if len(cells) != n:
            raise InputError(f"{path}: line {line} has {len(cells)} cells, the header {n}.")
        for p, part in enumerate(labels):
            for k, coord in enumerate(("x", "y", "likelihood")):
                column = 3 * p + k + 2
                xyl[r, p, k] = _number(cells[column - 1], path, line, f"{column} ({part} {coord})")
    where = [f"line {line}" for line, _ in data]
    frames = [_frame(cells[0], path, line, "1", _DLC_HINT) for line, cells in data]
    return labels, _unique_frames(path, frames, where), xyl, where


def _deeplabcut_hdf5(path: Path):
    """(labels, frames, x-y-likelihood (R, P, 3), where each row is) of DeepLabCut's HDF5."""
    table = dlc_hdf5.read_table(path)
    if "individuals" in table.levels:
        raise InputError(
            f"{path} is a multi-animal DeepLabCut file (its columns have an 'individuals' "
            "level), which is not supported; analyse each view as a single-animal project."
        )
    if table.levels[-2:] != ["bodyparts", "coords"] or len(table.levels) != 3:
        raise InputError(
            f"{path}: the table's column levels are {', '.join(table.levels)}; DeepLabCut's "
            "are scorer, bodyparts, coords."
        )
    labels = _deeplabcut_parts(
        path, table.header[1], table.header[2], ("the bodyparts level", "the coords level")
    )
    if table.values.shape[0] == 0:
        raise InputError(f"{path} holds a table without rows.")
    if np.isinf(table.values).any():
        r, c = (int(i[0]) for i in np.nonzero(np.isinf(table.values)))
        raise InputError(
            f"{path}: row {r + 1}, column {c + 2} ({labels[c // 3]} "
            f"{('x', 'y', 'likelihood')[c % 3]}) holds {table.values[r, c]!r}; a value must "
            "be finite (NaN for missing)."
        )
    where = [f"row {r + 1}" for r in range(table.values.shape[0])]
    frames = []
    for label, at in zip(table.index, where, strict=True):
        whole = isinstance(label, int | np.integer) and not isinstance(label, bool | np.bool_)
        if not whole or label < 0:
            raise InputError(
                f"{path}: {at} is labelled {label!r}, not a frame number (a whole number "
                f">= 0){_DLC_HINT}."
            )
        frames.append(int(label))
    return (
        labels,
        _unique_frames(path, frames, where),
        table.values.reshape(-1, len(labels), 3),
        where,
    )


# ---------------------------------------------------------------- merging


def merge_views(a: Tracks, b: Tracks) -> Tracks:
    """One `Tracks` from two with different views (e.g. a top and a side DeepLabCut file):
    the same labels (b reordered to a's order), frames the union, NaN where a view lacks one."""
    overlap = sorted(set(a.views) & set(b.views))
    if overlap:
        raise InputError(
            f"{a.source} and {b.source} both hold the {overlap[0]} view; merge different views."
        )
    if set(a.labels) != set(b.labels):
        only_a = [lab for lab in a.labels if lab not in b.labels]
        only_b = [lab for lab in b.labels if lab not in a.labels]
        detail = "; ".join(
            f"only {src} has {', '.join(map(repr, only))}"
            for src, only in ((a.source, only_a), (b.source, only_b))
            if only
        )
        raise InputError(f"cannot merge views with different points: {detail}.")
    frames = np.union1d(a.frames, b.frames)
    views: dict[str, np.ndarray] = {}
    for tracks in (a, b):
        rows = np.searchsorted(frames, tracks.frames)
        cols = [tracks.labels.index(lab) for lab in a.labels]
        for view, xy in tracks.views.items():
            out = np.full((frames.size, len(a.labels), 2), np.nan)
            out[rows] = np.asarray(xy)[:, cols]
            views[view] = out
    return Tracks(frames, a.labels, views, f"{a.source} + {b.source}")


def read_view(path: str | Path, view: str, format: str | None = None, **options) -> Tracks:
    """One view from a file meant to hold only it (one file per view, as DeepLabCut
    writes them; combine two with `merge_views`): a DeepLabCut CSV is read as ``view``; a
    DLTdv or XMALab file must hold one camera (or ``cameras`` map one to ``view``); a long
    CSV must hold only ``view`` rows. ``format`` and ``options`` as in `read_tracks`."""
    path = Path(path)
    if view not in VIEWS:
        raise InputError(f"view must be top or side, got {view!r}.")
    if format is None:
        format = detect_format(path)
    if format == "deeplabcut":
        if options.get("view", view) != view:
            raise InputError(f"{path} is read as the {view} view, not {options['view']!r}.")
        options = {**options, "view": view}
    elif format in ("dltdv", "xmalab") and "cameras" not in options:
        pattern = _DLTDV_COLUMN if format == "dltdv" else _XMALAB_COLUMN
        header = _lines(path, comments=False)[0][1]
        cameras = sorted({int(m.group(2)) for c in header if (m := pattern.fullmatch(c))})
        if len(cameras) > 1:
            raise InputError(
                f"{path} holds cameras {', '.join(map(str, cameras))}, but a file for the "
                f"{view} view must hold one; name it in tracks instead, or map one camera "
                f"with cameras={{N: '{view}'}}."
            )
        if cameras:
            options = {**options, "cameras": {cameras[0]: view}}
    tracks = read_tracks(path, format, **options)
    if set(tracks.views) != {view}:
        held = " and ".join(tracks.views) or "no"
        raise InputError(
            f"{path} is the {view} view's file but holds the {held} view; a file for one view "
            "must hold only that view."
        )
    return tracks


# ---------------------------------------------------------------- point map


def read_point_map(path: str | Path) -> dict[str, str]:
    """A CSV ``label,role`` mapping tracked labels to `ROLES`; '#' lines are comments. A role
    or a label given twice, or an unknown role, is refused."""
    path = Path(path)
    rows = _lines(path, comments=True)
    _, header = rows[0]
    _check_header(path, header, POINT_MAP_COLUMNS)
    i_label, i_role = header.index("label"), header.index("role")
    mapping: dict[str, str] = {}
    line_of_role: dict[str, int] = {}
    line_of_label: dict[str, int] = {}
    for line, cells in rows[1:]:
        if len(cells) != len(header):
            raise InputError(
                f"{path}: line {line} has {len(cells)} cells, the header {len(header)}."
            )
        label, role = cells[i_label], cells[i_role]
        if not label or not role:
            raise InputError(f"{path}: line {line} needs both a label and a role.")
        if label in line_of_label:
            raise InputError(
                f"{path}: line {line} maps the label {label!r} again (first on line "
                f"{line_of_label[label]}); map each label once."
            )
        if role in line_of_role:
            raise InputError(
                f"{path}: line {line} gives the role {role!r} again (first on line "
                f"{line_of_role[role]}); each role stands for one tracked point."
            )
        _check_role(role, f"{path}: line {line}")
        line_of_label[label], line_of_role[role] = line, line
        mapping[label] = role
    if not mapping:
        raise InputError(f"{path} has a header but no data rows.")
    return mapping


def _check_role(role: str, where: str) -> None:
    if role not in ROLES:
        raise InputError(
            f"{where}: {role!r} is not a role; use snout_tip, jaw_left/right, "
            "scapula_back/scapula_front/shoulder/elbow/wrist/finger_root/finger_tip_left/right, "
            "hip/knee/ankle/toe_root/toe_tip_left/right or spine_1 to spine_50."
        )


def apply_point_map(tracks: Tracks, mapping: Mapping[str, str]) -> Tracks:
    """``tracks`` relabelled with roles, in the order of `ROLES`; unmapped labels are dropped."""
    if not mapping:
        raise InputError("the point map is empty; map at least one tracked label to a role.")
    seen: dict[str, str] = {}
    for label, role in mapping.items():
        _check_role(role, "the point map")
        if role in seen:
            raise InputError(
                f"the point map gives the role {role!r} to both {seen[role]!r} and {label!r}."
            )
        seen[role] = label
        if label not in tracks.labels:
            raise InputError(
                f"the point map names {label!r}, which the tracks{_of(tracks)} do not have."
            )
    roles = [role for role in ROLES if role in seen]
    cols = [tracks.labels.index(seen[role]) for role in roles]
    views = {view: np.asarray(xy)[:, cols] for view, xy in tracks.views.items()}
    return Tracks(tracks.frames, tuple(roles), views, tracks.source)


def _of(tracks: Tracks) -> str:
    return f" of {tracks.source}" if tracks.source else ""


# ---------------------------------------------------------------- dispatch


_READERS: dict[str, Callable[..., Tracks]] = {
    "long": read_long_csv,
    "dltdv": read_dltdv,
    "xmalab": read_xmalab,
    "deeplabcut": read_deeplabcut,
}


def detect_format(path: str | Path) -> str:
    """The format of a tracking file, from its header: long, deeplabcut, dltdv or xmalab
    (an HDF5 file is DeepLabCut's)."""
    path = Path(path)
    if dlc_hdf5.is_hdf5(path):
        return "deeplabcut"
    header = _lines(path, comments=True)[0][1]
    if header[:1] == ["scorer"]:
        return "deeplabcut"
    if all(c in header for c in ("frame", "view", "point")):
        return "long"
    if all(_DLTDV_COLUMN.fullmatch(c) for c in header):
        return "dltdv"
    if all(_XMALAB_COLUMN.fullmatch(c) for c in header):
        return "xmalab"
    raise InputError(
        f"cannot tell the format of {path} from its header (first cells "
        f"{', '.join(map(repr, header[:3]))}); pass format= one of {', '.join(FORMATS)}."
    )


def reader_options(format: str) -> tuple[str, ...]:
    """The options the reader of ``format`` takes (its keywords after the path)."""
    if format not in _READERS:
        raise InputError(f"unknown tracking format {format!r}; use one of {', '.join(FORMATS)}.")
    return tuple(p for p in inspect.signature(_READERS[format]).parameters if p != "path")


def check_read_options(options: Mapping) -> dict:
    """Reading options meant for the files of a whole trial sheet, checked before any file
    is read: each taken by some format's reader (a sheet may mix formats, and each file
    gets those its reader takes, `options_for`), and origin, likelihood_threshold,
    first_frame and cameras valid on their own."""
    options = dict(options)
    known = sorted({name for f in FORMATS for name in reader_options(f)} - {"view"})
    for name, value in options.items():
        if name not in known:
            raise InputError(
                f"no tracking format takes the option {name!r} (they take {', '.join(known)})."
            )
        if name == "origin" and value not in ORIGINS:
            raise InputError(f"origin must be 'top-left' or 'bottom-left', got {value!r}.")
        if name == "likelihood_threshold":
            check_likelihood(value)
        if name == "first_frame":
            _check_first_frame(value)
        if name == "cameras":
            _check_cameras(value)
    return options


def options_for(format: str, options: Mapping) -> dict:
    """The part of ``options`` that the reader of ``format`` takes: a DeepLabCut
    likelihood_threshold is no option of a long CSV, DLTdv cameras none of DeepLabCut."""
    taken = reader_options(format)
    return {name: value for name, value in options.items() if name in taken}


def read_tracks(path: str | Path, format: str | None = None, **options) -> Tracks:
    """Read a tracking file in ``format`` (long, dltdv, xmalab, deeplabcut; None: detected
    from the header), passing ``options`` to that format's reader."""
    if format is None:
        format = detect_format(path)
    if format not in _READERS:
        raise InputError(f"unknown tracking format {format!r}; use one of {', '.join(FORMATS)}.")
    reader = _READERS[format]
    accepted = [name for name in inspect.signature(reader).parameters if name != "path"]
    unknown = [name for name in options if name not in accepted]
    if unknown:
        raise InputError(
            f"the {format} format takes no option {unknown[0]!r} (it takes {', '.join(accepted)})."
        )
    return reader(path, **options)
