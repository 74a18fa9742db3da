"""Scene format: shipped scenes, composite furniture, validation errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from depthnav.core.errors import SceneError
from depthnav.sim import Box, Cylinder, list_scenes, load_scene, parse_scene

SHIPPED = ["calibration_floor", "hospital", "stairs_down", "table_room", "threshold",
           "two_rooms_door"]


def test_shipped_scenes_listed_and_load():
    assert list_scenes() == SHIPPED
    for name in SHIPPED:
        s = load_scene(name)
        assert s.name == name
        assert s.primitives
        x0, y0, x1, y1 = s.bounds
        assert x0 < s.start[0] < x1 and y0 < s.start[1] < y1


def test_table_room_has_30_to_50_primitives_and_the_thesis_objects():
    s = load_scene("table_room")
    assert 30 <= len(s.primitives) <= 50
    names = {o.name for o in s.objects}
    assert {"table", "desk", "chair", "walls"} <= names
    top = s.primitives[s.part_names.index("table/top")]
    assert top.z_max_m == pytest.approx(0.75) and top.z_min_m == pytest.approx(0.71)
    desk_top = s.primitives[s.part_names.index("desk/top")]
    assert desk_top.z_min_m > 0.25  # above the laser plane


def test_table_expands_into_top_and_four_legs_at_the_corners():
    s = parse_scene({"objects": [{"kind": "table", "name": "t", "center": [1, 2],
                                  "size": [1.0, 0.6], "height": 0.7, "top_thickness": 0.04,
                                  "leg_size": 0.05, "leg_inset": 0.0}]})
    assert s.part_names == ("t/top", "t/leg_fl", "t/leg_fr", "t/leg_bl", "t/leg_br")
    legs = s.primitives[1:]
    xs = sorted(round(p.cx_m, 6) for p in legs)
    ys = sorted(round(p.cy_m, 6) for p in legs)
    assert xs == [0.525, 0.525, 1.475, 1.475]
    assert ys == [1.725, 1.725, 2.275, 2.275]
    assert all(p.z_max_m == pytest.approx(0.66) for p in legs)


def test_chair_legs_are_cylinders_and_yaw_rotates_the_back():
    s = parse_scene({"objects": [{"kind": "chair", "name": "c", "center": [0, 0],
                                  "yaw_deg": 90}]})
    legs = [p for p in s.primitives if isinstance(p, Cylinder)]
    assert len(legs) == 4 and all(p.radius_m == pytest.approx(0.015) for p in legs)
    back = s.primitives[s.part_names.index("c/back")]
    # the back sits at local -x; with yaw 90 deg that is world -y
    assert back.cx_m == pytest.approx(0.0, abs=1e-9) and back.cy_m == pytest.approx(-0.205)


def test_doorway_leaves_an_opening_with_a_lintel():
    s = parse_scene({"objects": [{"kind": "doorway", "name": "d", "from": [0, 0],
                                  "to": [4, 0], "door_at": 2.0, "door_width": 1.0,
                                  "door_height": 2.0, "height": 2.5}]})
    assert s.part_names == ("d/wall_a", "d/wall_b", "d/lintel")
    a, b, lintel = s.primitives
    assert a.cx_m + a.sx_m / 2 == pytest.approx(1.5)  # wall ends at the door's edge
    assert b.cx_m - b.sx_m / 2 == pytest.approx(2.5)
    assert (lintel.z_min_m, lintel.z_max_m) == (2.0, 2.5) and lintel.sx_m == pytest.approx(1.0)


def test_stairs_down_make_a_hole_with_steps():
    s = parse_scene({"objects": [{"kind": "stairs_down", "name": "s", "center": [1, 0],
                                  "width": 1.0, "steps": 3, "rise": 0.2, "run": 0.3,
                                  "landing": 0.5}]})
    (hole,) = s.holes
    assert hole.depth_m == pytest.approx(0.6)
    assert hole.cx_m == pytest.approx(1 + (0.9 + 0.5) / 2) and hole.sx_m == pytest.approx(1.4)
    tops = [p.z_max_m for p in s.primitives]
    assert tops == pytest.approx([-0.2, -0.4])


def test_outline_gives_one_polygon_per_primitive():
    s = load_scene("table_room")
    out = s.outline()
    assert len(out) == len(s.primitives)
    box = s.primitives[s.part_names.index("box/box")]
    poly = dict(out)["box/box"]
    assert isinstance(box, Box)
    assert np.allclose(poly.mean(axis=0), (box.cx_m, box.cy_m))


@pytest.mark.parametrize("objects, match", [
    ([{"kind": "sofa", "center": [0, 0]}], "unknown kind 'sofa'"),
    ([{"kind": "box", "center": [0, 0], "size": [1, -1, 1]}], "'size' must be > 0"),
    ([{"kind": "box", "center": [0, 0], "size": [1, 1]}], "list of 3 numbers"),
    ([{"kind": "box", "size": [1, 1, 1]}], "missing 'center'"),
    ([{"kind": "box", "center": [0, 0], "size": [1, 1, 1], "colour": "red"}],
     "unknown key.*'colour'"),
    ([{"kind": "cylinder", "center": [0, 0], "radius": 0, "height": 1}], "'radius' must be > 0"),
    ([{"kind": "box", "center": [0, "x"], "size": [1, 1, 1]}], "must be a number"),
    ([{"kind": "box", "name": "a", "center": [0, 0], "size": [1, 1, 1]},
      {"kind": "box", "name": "a", "center": [2, 0], "size": [1, 1, 1]}], "duplicate object"),
    ([{"kind": "doorway", "from": [0, 0], "to": [1, 0], "door_width": 0.9, "door_at": 0.2}],
     "must lie within the wall"),
    ([{"kind": "wall", "from": [0, 0], "to": [0, 0]}], "must differ"),
    ([], "no objects"),
])
def test_validation_errors_name_the_problem(objects, match):
    with pytest.raises(SceneError, match=match):
        parse_scene({"objects": objects})


def test_overlapping_objects_are_fine():
    s = parse_scene({"objects": [{"kind": "box", "center": [0, 0], "size": [1, 1, 1]},
                                 {"kind": "box", "center": [0.2, 0], "size": [1, 1, 1]}]})
    assert len(s.primitives) == 2


def test_bad_files_and_names():
    with pytest.raises(SceneError, match="unknown scene 'nowhere'.*table_room"):
        load_scene("nowhere")
    with pytest.raises(SceneError, match="not valid YAML"):
        parse_scene("objects: [unclosed")
    with pytest.raises(SceneError, match="unknown key.*'colour'"):
        parse_scene("colour: 1\nobjects: []")
    with pytest.raises(SceneError, match="bounds"):
        parse_scene({"bounds": [0, 0, -1, 1],
                     "objects": [{"kind": "box", "center": [0, 0], "size": [1, 1, 1]}]})


def test_scene_file_path_and_start_pose(tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text("start: {x: 1.0, y: -1.0, yaw_deg: 90}\n"
                 "objects:\n  - {kind: box, center: [3, 0], size: [1, 1, 1]}\n")
    s = load_scene(p)
    assert s.name == "mine"
    assert s.start == pytest.approx((1.0, -1.0, math.pi / 2))
    assert s.bounds[0] < 1.0 and s.bounds[2] > 3.5
