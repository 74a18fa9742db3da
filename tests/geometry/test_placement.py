import math

import pytest

from depthnav import CameraModel, ConfigError, SensorMount
from depthnav.mount_analysis import (
    THESIS_TABLE_4_1,
    dead_zone_exact_m,
    dead_zone_m,
    floor_reach_m,
    max_detection_height_exact_m,
    max_detection_height_m,
    recommend_mount,
    thesis_table,
)

FOV = math.radians(43)


@pytest.mark.parametrize("row", THESIS_TABLE_4_1)
def test_table_4_1_to_a_centimetre(row):
    h, a_deg, l1, dm, hmax = row
    a = math.radians(a_deg)
    assert dead_zone_m(h, a, FOV) == pytest.approx(dm, abs=0.01)
    assert max_detection_height_m(h, a, FOV, l1) == pytest.approx(hmax, abs=0.01)


def test_digest_example_and_table_function():
    assert dead_zone_m(1.4, math.radians(30), FOV) == pytest.approx(1.11, abs=0.005)
    assert max_detection_height_m(1.4, math.radians(30), FOV, 0.5) == pytest.approx(1.33, abs=0.005)
    assert len(thesis_table()) == 30


def _symmetric_camera(fov_v_rad):
    fy = 240.0 / math.tan(fov_v_rad / 2)
    return CameraModel(640, 480, fy, fy, 319.5, 239.5)


def test_exact_variants_equal_thesis_for_symmetric_camera():
    cam = _symmetric_camera(FOV)
    for h, a_deg, l1, _, _ in THESIS_TABLE_4_1:
        m = SensorMount.from_degrees(h, a_deg)
        assert dead_zone_exact_m(cam, m) == pytest.approx(dead_zone_m(h, m.tilt_rad, FOV))
        assert max_detection_height_exact_m(cam, m, l1) == pytest.approx(
            max_detection_height_m(h, m.tilt_rad, FOV, l1))


def test_exact_variant_with_offset_principal_point():
    # principal point 40 px above centre: lower edge 280 px below the axis
    cam = CameraModel(640, 480, 570.0, 570.0, 319.5, 199.5)
    m = SensorMount.from_degrees(1.0, 20)
    down = math.atan(280 / 570.0)
    assert dead_zone_exact_m(cam, m) == pytest.approx(1.0 / math.tan(math.radians(20) + down))
    up = math.atan(200 / 570.0)
    assert floor_reach_m(cam, SensorMount.from_degrees(1.0, 15)) == math.inf  # 15 < 19.3 deg
    m2 = SensorMount.from_degrees(1.0, 40)
    assert floor_reach_m(cam, m2) == pytest.approx(1.0 / math.tan(math.radians(40) - up))


def test_dead_zone_rejects_plane_above_camera():
    with pytest.raises(ConfigError, match="h1_m"):
        dead_zone_m(0.5, 0.2, FOV, h1_m=0.6)


def test_recommend_meets_its_requirements():
    cam = CameraModel.kinect_v1()
    rec = recommend_mount(cam, robot_height_m=1.5, see_height_m=0.05, at_m=1.0,
                          stop_distance_m=2.5)
    assert rec.feasible
    m = rec.mount
    assert rec.see_height_from_m <= 1.0 + 1e-9
    assert max_detection_height_exact_m(cam, m, 2.5) >= 1.5 - 1e-9
    assert "tilt" in rec.explanation


def test_recommend_reports_infeasible_with_reason():
    rec = recommend_mount(CameraModel.kinect_v1(), 1.5, 0.05, 0.6)
    assert not rec.feasible
    assert "field of view" in rec.explanation


def test_old_mount_facade_name_warns():
    import depthnav
    import depthnav.mount_analysis

    with pytest.warns(DeprecationWarning, match="mount_analysis"):
        mod = depthnav.mount
    assert mod is depthnav.mount_analysis
