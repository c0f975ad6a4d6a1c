"""Calibration of the two X-ray views, checked against an independent truth: a radial lens
model for the distortion table and a ray-traced point-source geometry for the projection."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pytest

from salamuscle.base.errors import InputError
from salamuscle.tracking.calibration import (
    Calibration,
    DistortionTable,
    ViewCalibration,
    cube_scales,
    read_calibration,
    read_distortion_table,
)
from salamuscle.tracking.tracks import TrackingWarning

# ---------------------------------------------------------------------------------------------
# Truth 1: a radial lens model, distorted = c + (p - c) (1 + k1 |p - c|^2).


def radial(points, centre, k1):
    d = np.asarray(points, float) - centre
    return centre + d * (1.0 + k1 * np.sum(d**2, axis=-1, keepdims=True))


def radial_grid(width, height, step, k1, centre=None):
    """A distortion table of the radial model: the corrected positions are a regular grid
    covering the image, the distorted ones where the lens puts them."""
    centre = np.array([width / 2, height / 2]) if centre is None else np.asarray(centre, float)
    gx, gy = np.meshgrid(np.arange(0, width + step, step), np.arange(0, height + step, step))
    corrected = np.column_stack([gx.ravel(), gy.ravel()]).astype(float)
    return radial(corrected, centre, k1), corrected


def interpolation_bound(width, height, step, k1, centre=None):
    """Upper bound on the error of piecewise-linear interpolation of the inverse radial map
    on the Delaunay triangles of the distorted grid (k1 > 0).

    On a triangle with longest edge h, |f - If| <= M h^2 / 2 per component, M bounding the
    Hessian of f. For f the inverse of d(p) = c + q (1 + k1 |q|^2), q = p - c:
    D^2 f = -J^-1 D^2 d (J^-1 ., J^-1 .), and J = (1 + k1 r^2) I + 2 k1 q q^T has
    eigenvalues >= 1, so |D^2 f| <= |D^2 d|. The Hessian of d_x is k1 [[6x, 2y], [2y, 2x]],
    of norm <= 6 k1 r, likewise d_y. A grid cell of side `step` becomes a quadrilateral of
    diagonal <= sqrt(2) step |J| <= sqrt(2) step (1 + 3 k1 r^2). The vector error is at most
    sqrt(2) times the component bound; r is bounded by the largest distorted radius."""
    distorted, _ = radial_grid(width, height, step, k1, centre)
    centre = np.array([width / 2, height / 2]) if centre is None else np.asarray(centre, float)
    r = np.max(np.linalg.norm(distorted - centre, axis=1))
    h = np.sqrt(2) * step * (1 + 3 * k1 * r**2)
    return np.sqrt(2) * 0.5 * 6 * k1 * r * h**2


# ---------------------------------------------------------------------------------------------
# Truth 2: a point source and a flat detector, by ray-plane intersection.


@dataclass
class PointSource:
    """One view: X-ray source at in-plane world position `foot` (cm) and depth `source`,
    detector plane at depth `detector`, `pitch` cm per pixel, the source's foot imaged at
    pixel `centre`. `axes` = indices of the in-plane world axes and of the depth axis."""

    foot: np.ndarray
    source: float
    detector: float
    pitch: float
    centre: np.ndarray
    axes: tuple[int, int, int]

    def pixels(self, xyz):
        xyz = np.asarray(xyz, float)
        a, b, d = self.axes
        s = np.array([*self.foot, self.source])  # the source, in (a, b, depth)
        point = np.stack([xyz[..., a], xyz[..., b], xyz[..., d]], axis=-1)
        lam = (self.detector - s[2]) / (point[..., 2] - s[2])  # along the ray source -> point
        hit = s + lam[..., None] * (point - s)  # on the detector plane
        return self.centre + (hit[..., :2] - self.foot) / self.pitch

    def true_scale(self, depth):
        """px/cm of a small object at `depth`: its image size over its size."""
        return (self.detector - self.source) / (self.pitch * (np.asarray(depth) - self.source))


# The top source is above the tank, its detector below; the side source at negative y, its
# detector at positive y. The cube spans x 25..35, y 0..10, z 0..10 cm.
TOP = PointSource(np.array([30.0, 5.0]), 80.0, -20.0, 0.15, np.array([512.0, 480.0]), (0, 1, 2))
SIDE = PointSource(np.array([28.0, 4.0]), -90.0, 40.0, 0.15, np.array([500.0, 300.0]), (0, 2, 1))
CUBE = {"top": (10.0, 0.0), "side": (0.0, 10.0)}  # near, far plane depths


def cube_face(view, depth):
    """World positions of a 3 x 3 grid of dots 5 cm apart on the cube plane at `depth`."""
    u, v = np.meshgrid([25.0, 30.0, 35.0], [0.0, 5.0, 10.0])
    xyz = np.zeros((9, 3))
    a, b, d = view.axes
    xyz[:, a], xyz[:, b], xyz[:, d] = u.ravel(), v.ravel(), depth
    return xyz


def calibrate(view, name, distortion=None):
    """The ViewCalibration a user gets from the cube frame: the plane scales measured with
    cube_scales on the projected dots, the principal point from the setup."""
    near, far = CUBE[name]
    return ViewCalibration(
        principal_point_px=view.centre,
        principal_point_cm=view.foot,
        near_scale_px_per_cm=cube_scales(view.pixels(cube_face(view, near)), spacing_cm=5.0),
        far_scale_px_per_cm=cube_scales(view.pixels(cube_face(view, far)), spacing_cm=5.0),
        near_depth_cm=near,
        far_depth_cm=far,
        distortion=distortion,
        name=name,
    )


def scene(rng, shape=(7, 5)):
    """Random points in and around the cube's depth range (F, P, 3) cm."""
    low, high = np.array([0.0, -3.0, -3.0]), np.array([60.0, 13.0, 13.0])
    return low + (high - low) * rng.random((*shape, 3))


# ---------------------------------------------------------------------------------------------
# Distortion table


def test_distortion_table_recovers_the_radial_model_within_the_interpolation_bound():
    rng = np.random.default_rng(1)
    k1, step = 5e-8, 32  # about 20 px displacement in the corners of a 1024 px image
    table = DistortionTable(*radial_grid(1024, 1024, step, k1))
    truth = 64 + 896 * rng.random((2000, 2))
    error = np.linalg.norm(table.correct(radial(truth, 512.0, k1)) - truth, axis=1)
    bound = interpolation_bound(1024, 1024, step, k1)
    assert bound < 0.5
    assert np.max(error) <= bound
    # The grid nodes are reproduced exactly, and the error is second order in the step.
    np.testing.assert_allclose(table.correct(table.distorted), table.corrected, atol=1e-9)
    fine = DistortionTable(*radial_grid(1024, 1024, step / 2, k1))
    fine_error = np.linalg.norm(fine.correct(radial(truth, 512.0, k1)) - truth, axis=1)
    assert 2.5 < np.mean(error) / np.mean(fine_error) < 6.0


def test_distortion_keeps_nan_and_reports_points_outside_the_hull():
    table = DistortionTable(*radial_grid(1024, 1024, 64, 5e-8))
    points = np.array([[[500.0, 500.0], [np.nan, 3.0]], [[-300.0, 500.0], [500.0, 2000.0]]])
    out = table.correct(points)
    assert out.shape == (2, 2, 2)
    assert np.all(np.isfinite(out[0, 0]))
    assert np.all(np.isnan(out[0, 1])) and np.all(np.isnan(out[1]))
    np.testing.assert_array_equal(table.outside(points), [[False, False], [True, True]])
    with pytest.raises(InputError, match="2 of 3 points fall outside the table's convex hull"):
        table.correct(points, strict=True)
    table.correct(points[0], strict=True)  # NaN is not "outside"


@pytest.mark.parametrize(
    ("distorted", "corrected", "message"),
    [
        ([[0, 0], [1, 0]], [[0, 0], [1, 0]], "at least 3 points"),
        ([[0, 0], [1, 1], [2, 2]], [[0, 0], [1, 0], [0, 1]], "all lie on one line"),
        ([[0, 0], [1, 0], [0, 1], [1, 0]], [[0, 0], [1, 0], [0, 1], [1, 1]], r"\(1, 0\) appears"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 0]], "corrected position"),
        ([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0]], "2 corrected"),
        ([[0, 0], [1, 0], [0, np.nan]], [[0, 0], [1, 0], [0, 1]], "finite"),
        ([0, 0, 1], [0, 0, 1], r"shape \(N, 2\)"),
    ],
)
def test_distortion_table_refusals(distorted, corrected, message):
    with pytest.raises(InputError, match=message):
        DistortionTable(distorted, corrected)


def write_table(path, distorted, corrected):
    rows = ["# a radial test grid", "distorted_x,distorted_y,corrected_x,corrected_y"]
    rows += [f"{a},{b},{c},{d}" for (a, b), (c, d) in zip(distorted, corrected, strict=True)]
    path.write_text("\n".join(rows) + "\n")


def test_read_distortion_table(tmp_path):
    distorted, corrected = radial_grid(1024, 1024, 128, 5e-8)
    write_table(tmp_path / "t.csv", distorted, corrected)
    table = read_distortion_table(tmp_path / "t.csv")
    np.testing.assert_array_equal(table.distorted, distorted)
    np.testing.assert_array_equal(table.corrected, corrected)
    assert str(tmp_path / "t.csv") in repr(table)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x,y,u,v\n0,0,0,0\n", "the header must be distorted_x,distorted_y,corrected_x"),
        ("distorted_x,distorted_y,corrected_x,corrected_y\n0,0,0,0\n1,0,1,x\n", "line 3"),
        ("distorted_x,distorted_y,corrected_x,corrected_y\n0,0,0,0\n1,0,1,nan\n", "finite"),
        ("distorted_x,distorted_y,corrected_x,corrected_y\n0,0,0\n", "expected 4 values"),
        ("distorted_x,distorted_y,corrected_x,corrected_y\n0,0,0,0\n1,0,1,0\n", "at least 3"),
        (
            "distorted_x,distorted_y,corrected_x,corrected_y\n0,0,0,0\n1,0,1,0\n2,0,2,0\n",
            "one line",
        ),
        (
            "distorted_x,distorted_y,corrected_x,corrected_y\n0,0,0,0\n1,0,1,0\n0,0,0,1\n",
            r"\(0, 0\) appears twice \(points 1 and 3\)",
        ),
        ("# only a comment\n", "empty"),
    ],
)
def test_read_distortion_table_refusals(tmp_path, text, message):
    (tmp_path / "t.csv").write_text(text)
    with pytest.raises(InputError, match=message):
        read_distortion_table(tmp_path / "t.csv")


def test_read_distortion_table_missing_file(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        read_distortion_table(tmp_path / "none.csv")


# ---------------------------------------------------------------------------------------------
# One view


def test_scale_follows_the_point_source_by_thales():
    for name, view in (("top", TOP), ("side", SIDE)):
        calibration = calibrate(view, name)
        near, far = CUBE[name]
        assert calibration.near_scale_px_per_cm == pytest.approx(view.true_scale(near), 1e-12)
        assert calibration.far_scale_px_per_cm == pytest.approx(view.true_scale(far), 1e-12)
        depths = np.linspace(-20.0, 30.0, 51)  # between the planes and well beyond them
        np.testing.assert_allclose(calibration.scale_at(depths), view.true_scale(depths), 1e-12)
        # cm per px is linear in depth; px per cm is not (linear px/cm is 0.3 % off here).
        assert np.max(np.abs(np.diff(1 / calibration.scale_at(depths), 2))) < 1e-15
        linear = (calibration.near_scale_px_per_cm + calibration.far_scale_px_per_cm) / 2
        assert abs(linear / view.true_scale((near + far) / 2) - 1) > 2e-3
        assert calibration.source_depth_cm == pytest.approx(view.source, 1e-9)
    assert calibrate(TOP, "top").scale_at(np.array([[1.0, 2.0]])).shape == (1, 2)


def test_project_is_the_ray_traced_projection_and_to_plane_cm_inverts_it():
    rng = np.random.default_rng(2)
    xyz = scene(rng)
    for name, view in (("top", TOP), ("side", SIDE)):
        calibration = calibrate(view, name)
        a, b, d = view.axes
        in_plane, depth = xyz[..., [a, b]], xyz[..., d]
        px = calibration.project(in_plane, depth)
        np.testing.assert_allclose(px, view.pixels(xyz), atol=1e-9)
        np.testing.assert_allclose(calibration.to_plane_cm(px, depth), in_plane, atol=1e-9)
        # The principal point is imaged at the principal pixel at every depth.
        np.testing.assert_allclose(
            calibration.project(view.foot, np.array(3.0)), view.centre, atol=1e-12
        )


def test_parallel_beam_has_one_scale():
    view = ViewCalibration([0, 0], [0, 0], 10.0, 10.0, 10.0, 0.0)
    np.testing.assert_allclose(view.scale_at([-100.0, 5.0, 100.0]), 10.0)
    assert view.source_depth_cm == np.inf


def test_view_calibration_refusals():
    good = {
        "principal_point_px": [512.0, 512.0],
        "principal_point_cm": [0.0, 0.0],
        "near_scale_px_per_cm": 11.8,
        "far_scale_px_per_cm": 10.2,
        "near_depth_cm": 10.0,
        "far_depth_cm": 0.0,
        "name": "top",
    }
    with pytest.raises(
        InputError, match=r"^calibration: the top view's near scale must be > 0 px/cm, got -3\.$"
    ):
        ViewCalibration(**{**good, "near_scale_px_per_cm": -3.0})
    for change, message in [
        ({"far_scale_px_per_cm": 0.0}, "far scale must be > 0"),
        ({"far_scale_px_per_cm": np.inf}, "far scale must be > 0"),
        ({"far_scale_px_per_cm": "10"}, "far scale must be a number"),
        ({"far_depth_cm": 10.0}, "near and far depths must differ"),
        ({"near_depth_cm": np.nan}, "near depth must be a finite number"),
        ({"principal_point_px": [1.0, 2.0, 3.0]}, "principal_point_px must be 2 finite"),
        ({"distortion": "table.csv"}, "must be a DistortionTable"),
    ]:
        with pytest.raises(InputError, match=message):
            ViewCalibration(**{**good, **change})
    view = ViewCalibration(**good)
    assert view.source_depth_cm == pytest.approx(10 + (1 / 11.8) / (1 / 10.2 - 1 / 11.8) * 10)
    with pytest.raises(InputError, match="at or beyond the top's X-ray source"):
        view.scale_at(100.0)


# ---------------------------------------------------------------------------------------------
# Both views


def test_reconstruct_recovers_a_ray_traced_scene():
    rng = np.random.default_rng(3)
    xyz = scene(rng)
    calibration = Calibration(calibrate(TOP, "top"), calibrate(SIDE, "side"))
    got, dx = calibration.reconstruct(TOP.pixels(xyz), SIDE.pixels(xyz), return_disagreement=True)
    assert got.shape == (7, 5, 3) and dx.shape == (7, 5)
    np.testing.assert_allclose(got, xyz, atol=1e-6)
    assert np.max(np.abs(dx)) < 1e-9
    top, side = calibration.project(xyz)
    np.testing.assert_allclose(calibration.reconstruct(top, side), xyz, atol=1e-9)
    one = calibration.reconstruct(TOP.pixels(xyz[0, 0]), SIDE.pixels(xyz[0, 0]))
    np.testing.assert_allclose(one, xyz[0, 0], atol=1e-6)


def fixed_point(calibration, top_px, side_px):
    """The iteration of the brief: from the mid depths, the top view gives (x, y) at depth z,
    the side view (x, z) at depth y, until nothing moves by 1e-12 cm."""
    y = np.full(top_px.shape[:-1], 5.0)
    z = np.full(top_px.shape[:-1], 5.0)
    for _ in range(200):
        _, y_new = np.moveaxis(calibration.top.to_plane_cm(top_px, z), -1, 0)
        _, z_new = np.moveaxis(calibration.side.to_plane_cm(side_px, y_new), -1, 0)
        done = max(np.max(np.abs(y_new - y)), np.max(np.abs(z_new - z))) < 1e-12
        y, z = y_new, z_new
        if done:
            break
    else:
        raise AssertionError("no convergence")
    x_top = calibration.top.to_plane_cm(top_px, z)[..., 0]
    x_side = calibration.side.to_plane_cm(side_px, y)[..., 0]
    return np.stack([(x_top + x_side) / 2, y, z], axis=-1), x_top - x_side


def test_closed_form_equals_the_fixed_point_iteration_on_noisy_pixels():
    rng = np.random.default_rng(4)
    xyz = scene(rng, (50,))
    top = TOP.pixels(xyz) + rng.normal(0, 2.0, (50, 2))
    side = SIDE.pixels(xyz) + rng.normal(0, 2.0, (50, 2))
    calibration = Calibration(calibrate(TOP, "top"), calibrate(SIDE, "side"))
    got, dx = calibration.reconstruct(top, side, return_disagreement=True)
    want, want_dx = fixed_point(calibration, top, side)
    np.testing.assert_allclose(got, want, atol=1e-9)
    np.testing.assert_allclose(dx, want_dx, atol=1e-9)
    assert np.max(np.abs(dx)) > 0.05  # inconsistent pixels show as an x disagreement


def test_reconstruct_through_distortion_within_the_interpolation_bound():
    rng = np.random.default_rng(5)
    xyz = scene(rng, (400,))
    lenses = {"top": (6e-8, np.array([520.0, 500.0])), "side": (4e-8, np.array([490.0, 530.0]))}
    tables = {
        name: DistortionTable(*radial_grid(1024, 1024, 32, k1, centre))
        for name, (k1, centre) in lenses.items()
    }
    undistorted = Calibration(calibrate(TOP, "top"), calibrate(SIDE, "side"))
    calibration = Calibration(
        calibrate(TOP, "top", tables["top"]), calibrate(SIDE, "side", tables["side"])
    )
    top_px, side_px = TOP.pixels(xyz), SIDE.pixels(xyz)
    assert np.all((top_px > 32) & (top_px < 992) & (side_px > 32) & (side_px < 992))
    got = calibration.reconstruct(
        radial(top_px, lenses["top"][1], lenses["top"][0]),
        radial(side_px, lenses["side"][1], lenses["side"][0]),
        strict=True,
    )
    # First order: cm error <= |d xyz / d pixels| * pixel error, the Jacobian by central
    # differences of the (validated) undistorted reconstruction.
    px_bound = max(
        interpolation_bound(1024, 1024, 32, k1, centre) for k1, centre in lenses.values()
    )
    jacobian = np.zeros((400, 3, 4))
    for k in range(4):
        step = np.zeros(4)
        step[k] = 1e-3
        plus = undistorted.reconstruct(top_px + step[:2], side_px + step[2:])
        minus = undistorted.reconstruct(top_px - step[:2], side_px - step[2:])
        jacobian[:, :, k] = (plus - minus) / 2e-3
    cm_bound = np.linalg.norm(jacobian, ord=2, axis=(1, 2)) * np.sqrt(2) * px_bound
    error = np.linalg.norm(got - xyz, axis=-1)
    assert np.all(error <= cm_bound)
    assert np.max(cm_bound) < 0.1
    assert np.max(error) > 1e-4  # the distortion is really there


def test_missing_or_uncorrectable_points_are_nan():
    rng = np.random.default_rng(6)
    xyz = scene(rng, (3, 4))
    table = DistortionTable(*radial_grid(1024, 1024, 64, 0.0))
    calibration = Calibration(calibrate(TOP, "top", table), calibrate(SIDE, "side"))
    top, side = TOP.pixels(xyz), SIDE.pixels(xyz)
    top[0, 1] = np.nan
    side[1, 2, 0] = np.nan
    top[2, 3] = [-50.0, 100.0]  # outside the top table
    got, dx = calibration.reconstruct(top, side, return_disagreement=True)
    missing = np.zeros((3, 4), bool)
    missing[0, 1] = missing[1, 2] = missing[2, 3] = True
    assert np.all(np.isnan(got[missing])) and np.all(np.isnan(dx[missing]))
    np.testing.assert_allclose(got[~missing], xyz[~missing], atol=1e-6)
    with pytest.raises(InputError, match="1 of 11 points fall outside"):
        calibration.reconstruct(top, side, strict=True)


def test_reconstruct_refusals():
    calibration = Calibration(calibrate(TOP, "top"), calibrate(SIDE, "side"))
    with pytest.raises(InputError, match="do not match"):
        calibration.reconstruct(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(InputError, match=r"shape \(\.\.\., 2\)"):
        calibration.reconstruct(np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(InputError, match="no position in front of both X-ray sources"):
        calibration.reconstruct([512.0, 480.0 + 1e5], [500.0, 300.0 + 1e5])
    with pytest.raises(InputError, match="must be a ViewCalibration"):
        Calibration(calibrate(TOP, "top"), None)


# ---------------------------------------------------------------------------------------------
# The TOML file

TOML = """
[top]
principal_point_px = [512.0, 480.0]
principal_point_cm = [30.0, 5.0]
near_scale_px_per_cm = {top_near}
far_scale_px_per_cm = {top_far}
near_depth_cm = 10.0
far_depth_cm = 0
distortion = "lens/top.csv"

[side]
principal_point_px = [500.0, 300.0]
principal_point_cm = [28, 4]
near_scale_px_per_cm = {side_near}
far_scale_px_per_cm = {side_far}
near_depth_cm = 0.0
far_depth_cm = 10.0
"""


def write_calibration(tmp_path, text=None):
    (tmp_path / "lens").mkdir(exist_ok=True)
    write_table(tmp_path / "lens" / "top.csv", *radial_grid(1024, 1024, 64, 0.0))
    text = text or TOML.format(
        top_near=TOP.true_scale(10.0),
        top_far=TOP.true_scale(0.0),
        side_near=SIDE.true_scale(0.0),
        side_far=SIDE.true_scale(10.0),
    )
    (tmp_path / "calibration.toml").write_text(text)
    return tmp_path / "calibration.toml"


def test_read_calibration(tmp_path):
    calibration = read_calibration(write_calibration(tmp_path))
    assert calibration.top.name == "top" and calibration.side.name == "side"
    assert calibration.top.distortion is not None and calibration.side.distortion is None
    np.testing.assert_array_equal(calibration.side.principal_point_cm, [28.0, 4.0])
    xyz = scene(np.random.default_rng(7), (10,))
    got = calibration.reconstruct(TOP.pixels(xyz), SIDE.pixels(xyz), strict=True)
    np.testing.assert_allclose(got, xyz, atol=1e-6)


GOOD = TOML.format(top_near=11.8, top_far=10.2, side_near=9.6, side_far=8.7)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("[side]", "[extra]\na = 1\n[side]", "unknown key 'extra'"),
        ("far_depth_cm = 0\n", "far_depth_cm = 0\nscale = 3\n", r"\[top\]: unknown key 'scale'"),
        ("far_depth_cm = 10.0\n", "", r"\[side\]: missing key 'far_depth_cm'"),
        ("near_scale_px_per_cm = 11.8", "near_scale_px_per_cm = '11.8'", "must be a number"),
        ("near_scale_px_per_cm = 11.8", "near_scale_px_per_cm = true", "must be a number"),
        ("near_scale_px_per_cm = 11.8", "near_scale_px_per_cm = -3", r"must be > 0 px/cm, got -3"),
        ("far_scale_px_per_cm = 8.7", "far_scale_px_per_cm = 0", r"\[side\]: far_scale_px_per_cm"),
        ("near_scale_px_per_cm = 11.8", "near_scale_px_per_cm = nan", "must be finite"),
        ("far_depth_cm = 0\n", "far_depth_cm = 10\n", r"\[top\]: near_depth_cm and far_depth_cm"),
        ("[512.0, 480.0]", "[512.0]", r"principal_point_px needs 2 values \(x, y\), got 1"),
        ("[28, 4]", "[28, 4, 1]", r"\[side\]: principal_point_cm needs 2 values \(x, z\)"),
        ("[28, 4]", "28", "must be a list of 2 numbers"),
        ("[28, 4]", "[28, 'a']", "must be a number"),
        ('"lens/top.csv"', "3", "distortion must be a file name"),
        ('"lens/top.csv"', '"lens/none.csv"', "cannot read"),
        ("[side]\n", "side = 3\n[other]\n", "unknown key 'other'"),
        ("near_depth_cm = 10.0\n", "near_depth_cm = [10.0\n", "not valid TOML"),
    ],
)
def test_read_calibration_refusals(tmp_path, old, new, message):
    assert old in GOOD
    path = write_calibration(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(InputError, match=message):
        read_calibration(path)


def test_read_calibration_view_must_be_a_table(tmp_path):
    text = "side = 3\n" + GOOD.split("[side]")[0]
    with pytest.raises(InputError, match=r"side must be a table \(\[side\]\)"):
        read_calibration(write_calibration(tmp_path, text))


def test_a_distortion_table_smaller_than_the_image_is_reported(tmp_path):
    covered = GOOD.replace(
        'distortion = "lens/top.csv"', 'distortion = "lens/top.csv"\nimage_size_px = [1024, 1024]'
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the 0-1024 px table covers a 1024 px image
        calibration = read_calibration(write_calibration(tmp_path, covered))
    assert calibration.top.image_size_px == (1024.0, 1024.0)
    assert calibration.top.distortion.covers(1024, 1024)
    assert not calibration.top.distortion.covers(1100, 1024)
    wider = covered.replace("[1024, 1024]", "[1100, 1024]")
    with pytest.warns(
        TrackingWarning,
        match=r"the top view's distortion table .*top\.csv \(x 0 to 1024 px, "
        r"y 0 to 1024 px\) does not cover the 1100 x 1024 px image",
    ):
        read_calibration(write_calibration(tmp_path, wider))


@pytest.mark.parametrize(
    ("size", "message"),
    [
        ("[1024]", r"image_size_px needs 2 values \(width, height\)"),
        ("[0, 1024]", "image_size_px must be 2 positive numbers"),
        ("1024", "image_size_px must be a list of 2 numbers"),
    ],
)
def test_image_size_refusals(tmp_path, size, message):
    text = GOOD.replace('distortion = "lens/top.csv"', f"image_size_px = {size}")
    with pytest.raises(InputError, match=message):
        read_calibration(write_calibration(tmp_path, text))


# ---------------------------------------------------------------------------------------------
# Cube


def test_cube_scales_on_a_noisy_rotated_dot_grid():
    rng = np.random.default_rng(8)
    scale = 9.37  # px/cm
    u, v = np.meshgrid(np.arange(6) * 10.0, np.arange(5) * 10.0)
    angle = np.radians(7.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    exact = np.array([300.0, 200.0]) + scale * np.column_stack([u.ravel(), v.ravel()]) @ rotation.T
    assert cube_scales(exact) == pytest.approx(scale, 1e-12)
    assert cube_scales(exact, spacing_cm=5) == pytest.approx(2 * scale, 1e-12)
    noisy = exact + rng.normal(0, 0.3, exact.shape)  # 0.3 px tracking noise
    noisy[[3, 17]] = np.nan
    assert cube_scales(noisy) == pytest.approx(scale, rel=1e-2)


@pytest.mark.parametrize(
    ("dots", "spacing", "message"),
    [
        ([[0.0, 0.0], [np.nan, 1.0]], 10.0, "at least 2 tracked dots"),
        ([[0.0, 0.0], [1.0, 1.0]], 0.0, "spacing must be > 0"),
        ([[0.0, 0.0], [1.0, 1.0]], True, "spacing must be > 0"),
        ([0.0, 0.0, 1.0], 10.0, r"shape \(N, 2\)"),
        ([[0.0, 0.0], [0.0, 0.0], [5.0, 5.0]], 10.0, "same pixel position"),
    ],
)
def test_cube_scales_refusals(dots, spacing, message):
    with pytest.raises(InputError, match=message):
        cube_scales(dots, spacing)
