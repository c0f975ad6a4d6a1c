"""Tracking importers: files written by hand from each format's published description."""

import numpy as np
import pytest

from salamuscle.base.errors import InputError
from salamuscle.tracking.formats import (
    ROLES,
    apply_point_map,
    detect_format,
    merge_views,
    read_deeplabcut,
    read_dltdv,
    read_long_csv,
    read_point_map,
    read_tracks,
    read_view,
    read_xmalab,
)
from salamuscle.tracking.tracks import Tracks

NAN = np.nan


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------- long format

LONG = """# trial 3, pixels, bottom-left origin
frame,view,point,x,y
2,top,head,10,20
2,top,tail,30,40
1,top,head,11,21
1,side,head,12,
1,side,tail,,
3,side,tail,50.5,60.25
"""


def test_long_csv_values_frames_and_labels(tmp_path):
    t = read_long_csv(write(tmp_path, "long.csv", LONG.replace("12,\n", "12,22\n")))
    assert isinstance(t, Tracks)
    np.testing.assert_array_equal(t.frames, [1, 2, 3])
    assert t.labels == ("head", "tail")
    assert set(t.views) == {"top", "side"}
    np.testing.assert_array_equal(t.point("top", "head"), [[11, 21], [10, 20], [NAN, NAN]])
    np.testing.assert_array_equal(t.point("top", "tail"), [[NAN, NAN], [30, 40], [NAN, NAN]])
    np.testing.assert_array_equal(t.point("side", "head"), [[12, 22], [NAN, NAN], [NAN, NAN]])
    np.testing.assert_array_equal(t.point("side", "tail"), [[NAN, NAN], [NAN, NAN], [50.5, 60.25]])


def test_long_csv_flips_a_top_left_origin(tmp_path):
    path = write(tmp_path, "long.csv", "frame,view,point,x,y\n0,top,a,5,100\n")
    t = read_long_csv(path, origin="top-left", image_height=480)
    np.testing.assert_array_equal(t.views["top"][0, 0], [5, 380])
    assert list(t.views) == ["top"]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("frame,view,point,x\n1,top,a,1\n", "lacks the column.*y"),
        ("frame,view,point,x,y,z\n1,top,a,1,2,3\n", "unknown column.*'z'"),
        ("frame,view,point,x,y\n1,top,a,1,2\n1,top,a,3,4\n", "line 3 repeats frame 1.*line 2"),
        ("frame,view,point,x,y\n1,front,a,1,2\n", "line 2, column 'view' holds 'front'"),
        ("frame,view,point,x,y\n1,top,a,1,2\n2,top,a,1,abc\n", "line 3, column 'y'.*'abc'"),
        ("frame,view,point,x,y\n1.5,top,a,1,2\n", "line 2, column 'frame'.*frame number"),
        ("frame,view,point,x,y\n1,top,a,1\n", "line 2 has 4 cells"),
        ("frame,view,point,x,y\n1,top,a,1,\n", "line 2 gives only one of x and y"),
        ("frame,view,point,x,y\n", "no data rows"),
        ("frame,view,point,x,y\n1,top,a,inf,2\n", "must be finite"),
    ],
)
def test_long_csv_refusals(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        read_long_csv(write(tmp_path, "bad.csv", text))


def test_top_left_needs_the_image_height(tmp_path):
    path = write(tmp_path, "long.csv", "frame,view,point,x,y\n1,top,a,1,2\n")
    with pytest.raises(InputError, match="top-left origin, so image_height"):
        read_long_csv(path, origin="top-left")
    with pytest.raises(InputError, match="origin must be"):
        read_long_csv(path, origin="bottom-right")
    with pytest.raises(InputError, match="positive number of pixels"):
        read_long_csv(path, origin="top-left", image_height=-3)


def test_an_image_height_that_would_flip_nothing_is_refused(tmp_path):
    # The long CSV's origin is bottom-left unless told: a height alone used to be ignored.
    path = write(tmp_path, "long.csv", "frame,view,point,x,y\n1,top,a,1,2\n")
    with pytest.raises(
        InputError,
        match=r"bottom-left origin \(the long CSV's default\), so "
        "image_height 480 would flip nothing; pass origin='top-left'",
    ):
        read_long_csv(path, image_height=480)
    dltdv = write(tmp_path, "t_xypts.csv", "pt1_cam1_X,pt1_cam1_Y\n1,2\n")
    with pytest.raises(InputError, match="bottom-left origin, so image_height 480 would flip"):
        read_dltdv(dltdv, cameras={1: "top"}, origin="bottom-left", image_height=480)


def test_first_frame_numbers_the_rows(tmp_path):
    dltdv = write(tmp_path, "t_xypts.csv", "pt1_cam1_X,pt1_cam1_Y\n1,2\n3,4\n")
    t = read_dltdv(dltdv, cameras={1: "top"}, origin="bottom-left", first_frame=0)
    np.testing.assert_array_equal(t.frames, [0, 1])
    dlc = read_deeplabcut(write(tmp_path, "top.csv", DLC), image_height=600, first_frame=0)
    np.testing.assert_array_equal(dlc.frames, [0, 1, 2])
    with pytest.raises(InputError, match="first_frame must be >= 0, got -1"):
        read_xmalab(dltdv, cameras={1: "top"}, origin="bottom-left", first_frame=-1)
    with pytest.raises(InputError, match="first_frame must be a whole number"):
        read_deeplabcut(write(tmp_path, "top.csv", DLC), image_height=600, first_frame=1.5)


# ---------------------------------------------------------------- DLTdv

DLTDV = """pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y,pt2_cam1_X,pt2_cam1_Y,pt2_cam2_X,pt2_cam2_Y
100.5,200.25,300,400,NaN,NaN,NaN,NaN
101,201,301,401,150,250,,
NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN
"""


def test_dltdv_values_flip_and_frames(tmp_path):
    t = read_dltdv(write(tmp_path, "trial_xypts.csv", DLTDV), image_height=1024)
    np.testing.assert_array_equal(t.frames, [1, 2, 3])
    assert t.labels == ("pt1", "pt2")
    np.testing.assert_array_equal(
        t.point("top", "pt1"), [[100.5, 1024 - 200.25], [101, 1024 - 201], [NAN, NAN]]
    )
    np.testing.assert_array_equal(
        t.point("side", "pt1"), [[300, 1024 - 400], [301, 1024 - 401], [NAN, NAN]]
    )
    np.testing.assert_array_equal(
        t.point("top", "pt2"), [[NAN, NAN], [150, 1024 - 250], [NAN, NAN]]
    )
    assert np.isnan(t.point("side", "pt2")).all()


def test_dltdv_camera_map_and_bottom_left(tmp_path):
    path = write(tmp_path, "trial_xypts.csv", DLTDV)
    t = read_dltdv(path, cameras={2: "top"}, origin="bottom-left")
    assert list(t.views) == ["top"]
    np.testing.assert_array_equal(t.views["top"][0, 0], [300, 400])
    heights = read_dltdv(path, origin="top-left", image_height={"top": 100, "side": 1000})
    np.testing.assert_array_equal(heights.views["top"][0, 0], [100.5, 100 - 200.25])
    np.testing.assert_array_equal(heights.views["side"][0, 0], [300, 1000 - 400])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("pt1_cam1_X,pt1_cam1_Y,frame\n1,2,3\n", "column 3 of the header is 'frame'"),
        ("pt1_cam1_X,pt1_cam2_X,pt1_cam2_Y\n1,2,3\n", "no column pt1_cam1_Y"),
        ("pt1_cam1_X,pt1_cam1_Y\n1,2\n", "has no camera 2"),
        (DLTDV.replace("101,201", "101,2O1"), r"line 3, column 'pt1_cam1_Y' holds '2O1'"),
        (DLTDV.replace("NaN,NaN,NaN,NaN\n", "NaN,NaN,NaN\n", 1), "line 2 has 7 cells"),
        (DLTDV.replace("100.5,200.25", "100.5,"), "line 2 gives x but no y for point 'pt1'"),
        (DLTDV.splitlines()[0] + "\n", "no data rows"),
    ],
)
def test_dltdv_refusals(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        read_dltdv(write(tmp_path, "bad_xypts.csv", text), image_height=1024)


def test_camera_map_refusals(tmp_path):
    path = write(tmp_path, "trial_xypts.csv", DLTDV)
    with pytest.raises(InputError, match="camera 1 to 'front'"):
        read_dltdv(path, cameras={1: "front"}, origin="bottom-left")
    with pytest.raises(InputError, match="same view"):
        read_dltdv(path, cameras={1: "top", 2: "top"}, origin="bottom-left")


# ---------------------------------------------------------------- XMALab

XMALAB = """snout_tip_cam1_X,snout_tip_cam1_Y,snout_tip_cam2_X,snout_tip_cam2_Y,\
rod_cam2_end_cam1_X,rod_cam2_end_cam1_Y,rod_cam2_end_cam2_X,rod_cam2_end_cam2_Y
NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN
512.125,300.5,640,100,10,20,30,40
"""


def test_xmalab_marker_names_with_underscores(tmp_path):
    t = read_xmalab(write(tmp_path, "2Dpoints.csv", XMALAB), image_height=800)
    assert t.labels == ("snout_tip", "rod_cam2_end")
    np.testing.assert_array_equal(t.frames, [1, 2])
    np.testing.assert_array_equal(t.point("top", "snout_tip"), [[NAN, NAN], [512.125, 499.5]])
    np.testing.assert_array_equal(t.point("side", "rod_cam2_end")[1], [30, 760])


def test_xmalab_refuses_a_headerless_export(tmp_path):
    path = write(tmp_path, "2Dpoints.csv", "1,2,3,4\n5,6,7,8\n")
    with pytest.raises(InputError, match="column 1 of the header is '1'"):
        read_xmalab(path, image_height=800)


# ---------------------------------------------------------------- DeepLabCut

SCORER = "DLC_resnet50_salamanderJan1shuffle1_100000"
DLC = f"""scorer,{SCORER},{SCORER},{SCORER},{SCORER},{SCORER},{SCORER}
bodyparts,snout,snout,snout,tail_base,tail_base,tail_base
coords,x,y,likelihood,x,y,likelihood
0,10.0,20.0,0.99,30.0,40.0,0.5
1,11.0,21.0,0.6,31.0,41.0,0.95
2,12.0,22.0,0.1,32.0,42.0,1.0
"""


def test_deeplabcut_threshold_flip_and_frames(tmp_path):
    t = read_deeplabcut(write(tmp_path, "top.csv", DLC), image_height=600)
    # DeepLabCut's index 0 is the video's first frame, frame 1 as DLTdv and the sheet count.
    np.testing.assert_array_equal(t.frames, [1, 2, 3])
    assert t.labels == ("snout", "tail_base")
    assert list(t.views) == ["top"]
    np.testing.assert_array_equal(t.point("top", "snout"), [[10, 580], [11, 579], [NAN, NAN]])
    np.testing.assert_array_equal(t.point("top", "tail_base"), [[NAN, NAN], [31, 559], [32, 558]])
    everything = read_deeplabcut(
        write(tmp_path, "side.csv", DLC), view="side", likelihood_threshold=0.0, image_height=600
    )
    assert list(everything.views) == ["side"]
    assert not np.isnan(everything.views["side"]).any()


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            DLC.replace("bodyparts,", f"individuals,{'ind1,' * 6}\nbodyparts,", 1),
            "multi-animal DeepLabCut file",
        ),
        (DLC.replace("\n1,", "\nlabeled-data/v/img001.png,"), "line 5, column 1 holds 'labeled"),
        (DLC.replace("0.95", "1.5"), r"line 5, column 7 \(tail_base likelihood\).*\[0, 1\]"),
        (DLC.replace("\n2,", "\n1,"), "line 6 repeats frame 1 of line 5"),
        (DLC.replace("21.0", "n/a"), r"line 5, column 3 \(snout y\) holds 'n/a'"),
        (DLC.replace("coords,x,y,likelihood", "coords,x,y,score"), "column 4 is 'score'"),
        (DLC.replace("scorer", "model", 1), "starts with 'model', not 'scorer'"),
        ("\n".join(DLC.splitlines()[:3]) + "\n", "no data rows"),
    ],
)
def test_deeplabcut_refusals(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        read_deeplabcut(write(tmp_path, "bad.csv", text), image_height=600)


def test_deeplabcut_option_refusals(tmp_path):
    path = write(tmp_path, "top.csv", DLC)
    with pytest.raises(InputError, match="view must be top or side"):
        read_deeplabcut(path, view="front", image_height=600)
    with pytest.raises(InputError, match="likelihood_threshold"):
        read_deeplabcut(path, likelihood_threshold=1.5, image_height=600)
    with pytest.raises(InputError, match="image_height"):
        read_deeplabcut(path)


# ---------------------------------------------------------------- merge_views


def test_merge_views_unions_frames_and_reorders_labels(tmp_path):
    top = read_deeplabcut(write(tmp_path, "top.csv", DLC), image_height=600)
    side_text = f"""scorer,{SCORER},{SCORER},{SCORER},{SCORER},{SCORER},{SCORER}
bodyparts,tail_base,tail_base,tail_base,snout,snout,snout
coords,x,y,likelihood,x,y,likelihood
2,1,2,0.9,3,4,0.9
3,5,6,0.9,7,8,0.9
"""
    side = read_deeplabcut(
        write(tmp_path, "side.csv", side_text), view="side", origin="bottom-left"
    )
    both = merge_views(top, side)
    np.testing.assert_array_equal(both.frames, [1, 2, 3, 4])
    assert both.labels == ("snout", "tail_base")
    np.testing.assert_array_equal(both.point("side", "snout"), [[NAN, NAN]] * 2 + [[3, 4], [7, 8]])
    np.testing.assert_array_equal(both.point("side", "tail_base")[2], [1, 2])
    np.testing.assert_array_equal(both.point("top", "snout")[:2], [[10, 580], [11, 579]])
    assert np.isnan(both.point("top", "snout")[3]).all()
    with pytest.raises(InputError, match="both hold the top view"):
        merge_views(top, top)
    other = Tracks(np.array([0]), ("snout", "jaw"), {"side": np.zeros((1, 2, 2))}, "o.csv")
    with pytest.raises(InputError, match=r"only o\.csv has 'jaw'"):
        merge_views(top, other)


def test_read_view_reads_one_view_from_a_file_for_it(tmp_path):
    side = read_view(write(tmp_path, "side.csv", DLC), "side", image_height=600)
    assert list(side.views) == ["side"]
    one_camera = write(tmp_path, "s_xypts.csv", "pt1_cam2_X,pt1_cam2_Y\n1,2\n")
    t = read_view(one_camera, "side", origin="bottom-left")
    np.testing.assert_array_equal(t.views["side"][0, 0], [1, 2])
    with pytest.raises(InputError, match="holds cameras 1, 2, but a file for the top view"):
        read_view(write(tmp_path, "b_xypts.csv", DLTDV), "top", image_height=1024)
    long = write(tmp_path, "long.csv", LONG.replace("12,\n", "12,22\n"))
    with pytest.raises(InputError, match="is the top view's file but holds the top and side"):
        read_view(long, "top")


# ---------------------------------------------------------------- point map


def test_roles_list():
    assert len(ROLES) == 3 + 2 * 7 + 2 * 5 + 50 == len(set(ROLES))
    assert ROLES[:4] == ("snout_tip", "jaw_left", "jaw_right", "scapula_back_left")
    assert "finger_tip_right" in ROLES and "toe_root_left" in ROLES
    assert ROLES[-50] == "spine_1" and ROLES[-1] == "spine_50"


def test_point_map_relabels_in_role_order(tmp_path):
    path = write(
        tmp_path, "map.csv", "# labels of trial 3\nlabel,role\npt2,spine_1\npt1,snout_tip\n"
    )
    mapping = read_point_map(path)
    assert mapping == {"pt2": "spine_1", "pt1": "snout_tip"}
    tracks = read_dltdv(write(tmp_path, "t_xypts.csv", DLTDV), origin="bottom-left")
    mapped = apply_point_map(tracks, mapping)
    assert mapped.labels == ("snout_tip", "spine_1")
    np.testing.assert_array_equal(mapped.point("top", "snout_tip"), tracks.point("top", "pt1"))
    np.testing.assert_array_equal(mapped.point("side", "spine_1"), tracks.point("side", "pt2"))
    only = apply_point_map(tracks, {"pt2": "hip_left"})
    assert only.labels == ("hip_left",)
    with pytest.raises(InputError, match="the point map names 'pt7', which the tracks"):
        apply_point_map(tracks, {"pt7": "spine_2"})
    with pytest.raises(InputError, match="gives the role 'spine_2' to both"):
        apply_point_map(tracks, {"pt1": "spine_2", "pt2": "spine_2"})


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("label,role\npt1,nose\n", "line 2: 'nose' is not a role"),
        ("label,role\npt1,spine_51\n", "'spine_51' is not a role"),
        ("label,role\npt1,spine_1\npt2,spine_1\n", "line 3 gives the role 'spine_1' again"),
        ("label,role\npt1,spine_1\npt1,spine_2\n", "line 3 maps the label 'pt1' again"),
        ("label,part\npt1,spine_1\n", "lacks the column.*role"),
        ("label,role\npt1,\n", "line 2 needs both a label and a role"),
        ("label,role\n", "no data rows"),
    ],
)
def test_point_map_refusals(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        read_point_map(write(tmp_path, "map.csv", text))


# ---------------------------------------------------------------- read_tracks


def test_read_tracks_detects_each_format(tmp_path):
    files = {
        "long": write(tmp_path, "long.csv", LONG.replace("12,\n", "12,22\n")),
        "dltdv": write(tmp_path, "t_xypts.csv", DLTDV),
        "xmalab": write(tmp_path, "2D.csv", XMALAB),
        "deeplabcut": write(tmp_path, "dlc.csv", DLC),
    }
    for name, path in files.items():
        assert detect_format(path) == name
    assert read_tracks(files["long"]).labels == ("head", "tail")
    assert read_tracks(files["dltdv"], image_height=1024).labels == ("pt1", "pt2")
    assert read_tracks(files["xmalab"], image_height=800).labels[1] == "rod_cam2_end"
    dlc = read_tracks(files["deeplabcut"], view="side", image_height=600)
    assert list(dlc.views) == ["side"]
    # A DLTdv file is also a valid XMALab file: forcing the format reads the same labels.
    forced = read_tracks(files["dltdv"], format="xmalab", image_height=1024)
    assert forced.labels == ("pt1", "pt2")


def test_read_tracks_refusals(tmp_path):
    path = write(tmp_path, "what.csv", "time,angle\n0,1\n")
    with pytest.raises(InputError, match="cannot tell the format"):
        read_tracks(path)
    with pytest.raises(InputError, match="unknown tracking format 'c3d'"):
        read_tracks(path, format="c3d")
    dltdv = write(tmp_path, "t_xypts.csv", DLTDV)
    with pytest.raises(InputError, match="takes no option 'view'"):
        read_tracks(dltdv, view="top", image_height=1024)
    with pytest.raises(InputError, match="cannot read"):
        read_tracks(tmp_path / "missing.csv", format="long")
