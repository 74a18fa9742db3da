import math

import pytest
import yaml

from depthnav import ConfigError, InputError
from depthnav.geometry.mount import SensorMount
from depthnav.io.params import (
    flatten_ros_params,
    load_mount_yaml,
    load_scan_params,
    save_mount_yaml,
)

ROS1 = """
output_frame_id: camera_depth_frame
range_min: 0.45
range_max: 6.0
scan_height: 400
depth_img_row_step: 2
ground_remove_en: true
ground_margin: 0.06
tilt_compensation_en: true
sensor_mount_height: 0.82
sensor_tilt_angle: 25.0
publish_dbg_info: false
some_other_node_key: 3
"""

ROS2 = """
laserscan_kinect:
  ros__parameters:
    range_min: 0.45
    scan_height: 300
    ground_remove_en: false
    sensor_mount_height: 1.2
    sensor_tilt_angle: 10.0
"""


def test_ros1_flat_laserscan_kinect(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(ROS1)
    params = load_scan_params(p)
    assert params.scan == {"output_frame_id": "camera_depth_frame", "range_min_m": 0.45,
                           "range_max_m": 6.0, "scan_height": 400, "row_step": 2,
                           "ground_remove": True, "ground_margin_m": 0.06,
                           "tilt_compensation": True}
    assert params.mount == {"height_m": 0.82, "tilt_deg": 25.0}
    assert any("some_other_node_key" in w for w in params.warnings)
    assert any("publish_dbg_info" in w for w in params.warnings)


def test_ros2_layout(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(ROS2)
    params = load_scan_params(p)
    assert params.scan == {"range_min_m": 0.45, "scan_height": 300, "ground_remove": False}
    assert params.mount == {"height_m": 1.2, "tilt_deg": 10.0}
    assert flatten_ros_params(yaml.safe_load(ROS2))["scan_height"] == 300


def test_wrong_type_is_error_naming_key(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("range_min: fast\n")
    with pytest.raises(ConfigError, match="range_min.*must be a number"):
        load_scan_params(p)
    p.write_text("ground_remove_en: 1\n")
    with pytest.raises(ConfigError, match="ground_remove_en.*true or false"):
        load_scan_params(p)
    p.write_text("[1, 2]\n")
    with pytest.raises(InputError, match="mapping"):
        load_scan_params(p)


def test_mount_yaml_round_trip(tmp_path):
    m = SensorMount(0.8123, math.radians(27.5), math.radians(-1.25))
    p = tmp_path / "mount.yaml"
    save_mount_yaml(p, m, std={"height_m": 0.002, "tilt_rad": math.radians(0.1)})
    doc = yaml.safe_load(p.read_text())
    assert doc["sensor_tilt_angle"] == pytest.approx(27.5)
    assert doc["sensor_tilt_angle_std"] == pytest.approx(0.1)
    back = load_mount_yaml(p)
    assert back.height_m == pytest.approx(0.8123)
    assert back.tilt_deg == pytest.approx(27.5)
    assert back.roll_deg == pytest.approx(-1.25)
    q = tmp_path / "bad.yaml"
    q.write_text("sensor_mount_height: 0.5\n")
    with pytest.raises(ConfigError, match="sensor_tilt_angle"):
        load_mount_yaml(q)
    q.write_text("sensor_mount_height: -0.5\nsensor_tilt_angle: 10\n")
    with pytest.raises(ConfigError, match="height_m must be > 0"):
        load_mount_yaml(q)


def test_combined_file_leaves_other_nodes_sections_alone(tmp_path):
    p = tmp_path / "all.yaml"
    p.write_text("laserscan_kinect:\n  ros__parameters:\n    range_min: 0.5\n"
                 "depth_sensor_pose:\n  ros__parameters:\n    range_min: 0.9\n"
                 "    mount_height_min: 0.3\n"
                 "cliff_detector:\n  ros__parameters:\n    block_size: 8\n")
    params = load_scan_params(p)
    assert params.scan == {"range_min_m": 0.5}
    assert params.warnings == []


def test_one_reader_key_table_types_units_and_warnings():
    """read_ros_params: the key table is data (type, unit, factor, target); wrong types name
    the key and the file; unknown and no-effect keys warn naming the file and the key."""
    from depthnav.io.params import ParamKey, key_table, read_ros_params

    table = key_table(ParamKey("tilt_angle_min", "tilt_min_rad", float, "deg", math.pi / 180),
                      ParamKey("used_depth_height", "used_rows", int, nullable=True),
                      ParamKey("sensor_mount_height", "height_m", float, "m", target="mount"))
    data = {"node": {"ros__parameters": {"tilt_angle_min": 90, "used_depth_height": None,
                                         "sensor_mount_height": 0.5, "mystery_key": 1,
                                         "use_sim_time": True}}}
    read = read_ros_params(data, table, source="pose.yaml")
    assert read.group("config") == {"tilt_min_rad": math.pi / 2, "used_rows": None}
    assert read.group("mount") == {"height_m": 0.5}
    assert read.warnings == [
        "pose.yaml: unknown parameter mystery_key ignored",
        "pose.yaml: parameter use_sim_time has no effect in depthnav; ignored",
    ]
    with pytest.raises(ConfigError, match=r"used_depth_height in pose.yaml must be an integer"):
        read_ros_params({"used_depth_height": 2.5}, table, source="pose.yaml")


def test_dataclass_keys_type_from_annotations_not_defaults():
    """A bool field typed from its annotation (the old calibration reader guessed float)."""
    from dataclasses import dataclass

    from depthnav.io.params import dataclass_keys, key_table, read_ros_params

    @dataclass(frozen=True)
    class C:
        flag: bool = False
        n: int = 3
        x_m: float = 1  # an int default on a float field
        rows: int | None = None

    table = key_table(dataclass_keys(C))
    assert {k.name: (k.type, k.nullable) for k in table.values()} == {
        "flag": (bool, False), "n": (int, False), "x_m": (float, False), "rows": (int, True)}
    assert read_ros_params({"flag": True, "x_m": 2.5}, table).group("config") == {
        "flag": True, "x_m": 2.5}
    with pytest.raises(ConfigError, match="flag must be true or false"):
        read_ros_params({"flag": 1}, table)


def test_mount_file_typo_warns_with_file_and_key(tmp_path, caplog):
    p = tmp_path / "mount.yaml"
    p.write_text("sensor_mount_height: 0.5\nsensor_tilt_angle: 20\nsensor_rol_angle: 3\n")
    with caplog.at_level("WARNING", logger="depthnav.io.params"):
        mount = load_mount_yaml(p)
    assert mount.roll_rad == 0.0  # the typo is not read ...
    assert f"{p}: unknown parameter sensor_rol_angle ignored" in caplog.text  # ... but said


def test_key_table_ranges_name_file_key_and_unit():
    from depthnav.io.params import ParamKey, key_table, read_ros_params

    table = key_table(ParamKey("tilt_angle_max", "tilt_max_rad", float, "deg", lo=-90, hi=90))
    with pytest.raises(ConfigError, match=r"tilt_angle_max in pose.yaml must be in \[-90, 90\] "
                                          r"deg, got 120"):
        read_ros_params({"tilt_angle_max": 120}, table, source="pose.yaml")


def test_reader_deprecated_name_loses_to_the_current_one_in_either_order():
    """An old ROS name (``max_trans_vel``) and its current one (``max_vel_trans``) in one
    file: the current one wins, whichever comes first; the old one alone is read."""
    from depthnav.io.params import ParamKey, key_table, read_ros_params

    table = key_table(ParamKey("max_vel_trans", "v_mps"),
                      ParamKey("max_trans_vel", "v_mps", deprecated=True))
    for data in ({"max_vel_trans": 0.3, "max_trans_vel": 0.9},
                 {"max_trans_vel": 0.9, "max_vel_trans": 0.3}):
        assert read_ros_params(data, table, flat=True).group("config") == {"v_mps": 0.3}
    assert read_ros_params({"max_trans_vel": 0.9}, table, flat=True).group("config") == {
        "v_mps": 0.9}


def test_reader_finite_and_nan_outside_every_range():
    from depthnav.io.params import ParamKey, key_table, read_ros_params

    table = key_table(ParamKey("a", "a_m", lo=0.0), ParamKey("b", "b_m", finite=True),
                      ParamKey("c", "c_m"))
    with pytest.raises(ConfigError, match=r"parameter a in f.yaml must be in \[0, inf\], got nan"):
        read_ros_params({"a": float("nan")}, table, source="f.yaml", flat=True)
    with pytest.raises(ConfigError, match="parameter b in f.yaml must be finite, got inf"):
        read_ros_params({"b": float("inf")}, table, source="f.yaml", flat=True)
    # no range, not finite: +inf passes (a range_max of inf is legal in some nodes)
    assert read_ros_params({"c": float("inf"), "a": float("inf")}, table,
                           flat=True).group("config") == {"c_m": math.inf, "a_m": math.inf}


def test_reader_matches_the_last_component_of_slash_and_dot_names():
    """``ns/key`` and ``ns.key`` are looked up by ``key``; messages keep the whole name."""
    from depthnav.io.params import ParamKey, key_table, read_ros_params

    table = key_table(ParamKey("width", "width_m", lo=0.0, unit="m"))
    read = read_ros_params({"local_costmap/width": 4.0, "grp.width": 5.0, "ns/nope": 1},
                           table, source="f.yaml", flat=True)
    assert read.group("config") == {"width_m": 5.0}
    assert read.warnings == ["f.yaml: unknown parameter ns/nope ignored"]
    with pytest.raises(ConfigError, match=r"local_costmap/width in f.yaml must be in \[0, inf\] m"):
        read_ros_params({"local_costmap/width": -1}, table, source="f.yaml", flat=True)


def test_floor_only_key_reaches_scan_config(tmp_path):
    from depthnav.core.errors import ConfigError
    from depthnav.perception.scan import ScanConfig

    p = tmp_path / "p.yaml"
    p.write_text("floor_only: inf\nrange_max: 4.0\n")
    params = load_scan_params(p)
    assert params.scan == {"floor_only": "inf", "range_max_m": 4.0}
    assert ScanConfig(**params.scan).floor_only == "inf"
    p.write_text("floor_only: observed\n")
    with pytest.raises(ConfigError, match="floor_only"):
        ScanConfig(**load_scan_params(p).scan)
