"""Units in names (issue 9, item 7; style.md "Names carry units").

Rule: every public float field (``float`` or ``float | None``) of a public dataclass (a class
not starting with ``_``, defined in a module of the API reference: no ``_`` component in its
dotted name) carries its unit in its name, as a suffix of :data:`UNIT_SUFFIXES`
(``_m``, ``_rad``, ``_s``, ``_hz``, ``_mps``, ``_radps`` ...) or a dimensionless suffix of
:data:`DIMENSIONLESS_SUFFIXES` (``_frac``, ``_ratio`` ...), or is on :data:`ALLOWED` with the
reason it keeps its name: a name fixed by a ROS message or by the ROS node whose parameters
the class mirrors (users know ``alpha1``, ``z_hit``, ``cost_scaling_factor``), a
dimensionless weight or count, or a column name of a file format.  An entry of ALLOWED
that no longer matches a float field fails too, so the list stays true.

The old names of the renamed fields still work for one release (``DeprecationWarning``):
:func:`test_renamed_fields_warn_and_map` checks the renames of this step.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import types
import typing
import warnings

import pytest

UNIT_SUFFIXES = (
    "_m", "_m2", "_mm", "_cm", "_rad", "_deg", "_s", "_ms", "_us", "_ns", "_hz", "_mps",
    "_mps2", "_radps", "_radps2", "_per_m", "_per_s", "_px", "_cells", "_mb", "_sigmas",
)
DIMENSIONLESS_SUFFIXES = ("_frac", "_fraction", "_ratio", "_prob")

_LASERSCAN = "a sensor_msgs/LaserScan field name (rad, s, m as the message defines them)"
_CAMERA_K = "a sensor_msgs/CameraInfo K entry (pixels), named as ROS and OpenCV name it"
_AMCL = "an amcl parameter name users know (AmclConfig mirrors the amcl node); dimensionless"
_UKF = "robot_localization's UKF parameter name (sigma-point spread), dimensionless"
_DWA = "a DWAPlannerROS parameter name (DWAConfig mirrors it): a dimensionless cost weight"
_STATS = "in the unit of the error series it summarises (m or rad), as evo names them"
_DEPTH_SCALE = ("raw depth units per metre (5000 for TUM PNGs, 1000 for OpenNI), named as "
                "the TUM / depth_image_proc tools name it")

#: "module.Class.field" -> why the name carries no unit suffix
ALLOWED: dict[str, str] = {
    # ROS messages: sensor_msgs/LaserScan and CameraInfo field names
    **{f"depthnav.core.laserscan.LaserScan.{f}": _LASERSCAN for f in (
        "angle_min", "angle_max", "angle_increment", "range_min", "range_max",
        "time_increment", "scan_time")},
    **{f"depthnav.perception.scan.ScanTables.{f}": _LASERSCAN
       for f in ("angle_min", "angle_increment")},
    **{f"depthnav.io.laser_log.LaserLog.{f}": _LASERSCAN for f in ("range_min", "range_max")},
    **{f"depthnav.apps.mapping_experiment.SensorLog.{f}": _LASERSCAN
       for f in ("range_min", "range_max")},
    **{f"depthnav.geometry.camera.CameraModel.{f}": _CAMERA_K for f in ("fx", "fy", "cx", "cy")},
    # ROS node parameters users know, in classes that mirror the node
    **{f"depthnav.localization.amcl.AmclConfig.{f}": _AMCL for f in (
        "pf_err", "pf_z", "alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "z_hit",
        "z_short", "z_max", "z_rand", "beam_skip_threshold", "beam_skip_error_threshold",
        "recovery_alpha_slow", "recovery_alpha_fast")},
    "depthnav.localization.amcl.AmclConfig.global_temperature":
        "the likelihood exponent's starting temperature (p^(1/T)), dimensionless",
    "depthnav.localization.amcl.AmclConfig.temperature_decay":
        "factor on the temperature per update, dimensionless",
    "depthnav.localization.amcl.AmclConfig.divergence_reset":
        "ratio of short- to long-term per-beam likelihood that restarts, dimensionless",
    "depthnav.localization.amcl.AmclConfig.hypothesis_temperature":
        "the alternative hypotheses' likelihood exponent temperature, dimensionless",
    "depthnav.localization.amcl.AmclConfig.hypothesis_random":
        "share of the hypotheses refreshed from free space per update, 0-1",
    "depthnav.localization.amcl.AmclConfig.lambda_short":
        "amcl's laser_lambda_short, 1/m (the exponential rate of the short-reading model)",
    **{f"depthnav.localization.fusion.FilterConfig.{f}": _UKF for f in ("alpha", "kappa", "beta")},
    **{f"depthnav.localization.kalman.UKF.{f}": _UKF for f in ("alpha", "kappa", "beta")},
    **{f"depthnav.localization.fusion.SensorConfig.{f}":
       "robot_localization's Mahalanobis-distance gate, dimensionless"
       for f in ("pose_rejection_threshold", "twist_rejection_threshold")},
    "depthnav.localization.madgwick.MadgwickConfig.gain":
        "imu_filter_madgwick's gain (beta), dimensionless",
    "depthnav.localization.madgwick.MadgwickConfig.zeta":
        "imu_filter_madgwick's gyro drift gain (zeta), dimensionless",
    **{f"depthnav.nav.controllers.dwa.DWAConfig.{f}": _DWA for f in (
        "path_distance_bias", "goal_distance_bias", "occdist_scale", "twirling_scale")},
    "depthnav.nav.controllers.dwa.DWAConfig.max_scaling_factor":
        "DWAPlannerROS's max_scaling_factor: a dimensionless footprint scale",
    "depthnav.nav.costmap.inflation_layer.InflationLayerConfig.cost_scaling_factor":
        "costmap_2d's cost_scaling_factor, 1/m (cost decay rate per metre of distance)",
    "depthnav.nav.costmap.layered.CostmapConfig.cost_scaling_factor":
        "costmap_2d's cost_scaling_factor, 1/m (cost decay rate per metre of distance)",
    "depthnav.nav.planners.base.GlobalPlannerConfig.cost_factor":
        "global_planner's cost_factor: a dimensionless multiplier of costmap costs",
    "depthnav.nav.velocity.VelocityFilterConfig.decel_factor":
        "yocs_velocity_smoother's decel_factor: a dimensionless multiplier of the limits",
    # dimensionless values
    "depthnav.localization.amcl.AmclEstimate.weight": "a particle-weight sum, dimensionless",
    **{f"depthnav.localization.calibration.OdometryCalibration.{f}":
       "a dimensionless correction factor (1 = nominal)"
       for f in ("left_scale", "right_scale", "track_scale")},
    **{f"depthnav.localization.odometry.OdometryConfig.{f}":
       "a dimensionless correction factor (1 = nominal)"
       for f in ("wheel_radius_left_scale", "wheel_radius_right_scale")},
    "depthnav.localization.kalman.EKF.jacobian_step":
        "a relative finite-difference step, dimensionless",
    "depthnav.sim.robots.RobotSpec.skid_track_factor":
        "effective / geometric track width of a skid-steer base, dimensionless",
    "depthnav.nav.planners.base.Path.cost":
        "the planner's potential at the goal, in costmap cost units (dimensionless)",
    "depthnav.perception.floor_calibration.FloorCalibrationConfig.ransac_confidence":
        "a probability (0-1), dimensionless",
    "depthnav.sim.depth_camera.DepthNoise.edge_dropout": "a probability (0-1), dimensionless",
    "depthnav.perception.scan.ScanConfig.neighbor_tolerance":
        "a relative depth difference (fraction of the pixel's depth), dimensionless",
    "depthnav.apps.experiment.ExperimentSummary.rtf_median":
        "a real-time factor (simulated / wall time), dimensionless",
    "depthnav.batch.experiment.RunRecord.real_time_factor":
        "a real-time factor (simulated / wall time), dimensionless",
    **{f"depthnav.apps.mapping_experiment.WayResult.{f}": "a ratio (0-1), dimensionless"
       for f in ("recall", "precision")},
    # units named otherwise
    "depthnav.apps.convert.ConvertReport.seconds": "wall-clock time; the name is the unit (s)",
    **{f"depthnav.geometry.trajectory_metrics.ErrorStats.{f}": _STATS
       for f in ("rmse", "mean", "median", "std", "min", "max", "sse")},
    **{f"depthnav.batch.tasks.{c}.depth_scale": _DEPTH_SCALE
       for c in ("ScanOptions", "CalibrateOptions", "CliffOptions")},
    "depthnav.io.sources.DepthFrame.depth_scale": _DEPTH_SCALE,
    **{f"depthnav.sim.robots.ImuSample.{f}":
       "the run folder's imu.csv column name (gyro_z rad/s, acc_* m/s^2, class docstring)"
       for f in ("gyro_z", "acc_x", "acc_y", "acc_z")},
    # not a measurement: ParamKey describes a key table row (its unit is a field of its own)
    "depthnav.io.params.ParamKey.factor": "a conversion factor, in the row's unit per field unit",
    "depthnav.io.params.ParamKey.lo": "a bound in the unit the row's ``unit`` field names",
    "depthnav.io.params.ParamKey.hi": "a bound in the unit the row's ``unit`` field names",
    "depthnav.io.params.ParamKey.type":
        "a Python type (the annotation ``type`` resolves to the default, float, in the class)",
}


def _public_modules() -> list[str]:
    import depthnav

    names = ["depthnav"]
    for m in pkgutil.walk_packages(depthnav.__path__, "depthnav."):
        if not any(part.startswith("_") for part in m.name.split(".")):
            names.append(m.name)
    return sorted(names)


def _is_float(hint: object) -> bool:
    if hint is float:
        return True
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return float in typing.get_args(hint)
    return False


def _float_fields() -> tuple[list[str], list[str]]:
    """("module.Class.field" of every public float field, modules that did not import)."""
    out, failed = [], []
    seen: set[type] = set()
    for name in _public_modules():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                mod = importlib.import_module(name)
        except ImportError as err:  # an optional extra missing: reported, not hidden
            failed.append(f"{name}: {err}")
            continue
        for cname, cls in vars(mod).items():
            if (cname.startswith("_") or not inspect.isclass(cls)
                    or not dataclasses.is_dataclass(cls) or cls.__module__ != name
                    or cls in seen):
                continue
            seen.add(cls)
            hints = typing.get_type_hints(cls)
            for f in dataclasses.fields(cls):
                if not f.name.startswith("_") and _is_float(hints.get(f.name)):
                    out.append(f"{name}.{cname}.{f.name}")
    return out, failed


def _has_unit(field: str) -> bool:
    return field.endswith(UNIT_SUFFIXES + DIMENSIONLESS_SUFFIXES)


def test_public_float_fields_carry_their_unit():
    found, failed = _float_fields()
    missing = [f for f in found if not _has_unit(f.rsplit(".", 1)[1]) and f not in ALLOWED]
    assert not missing, ("public float fields without a unit suffix (rename with a "
                         "deprecated alias, or add to ALLOWED with the reason): "
                         + ", ".join(missing))
    assert len(found) > 300  # the walk reached the API (403 float fields when written)
    if failed:
        pytest.skip(f"not checked (optional extras missing): {failed}")


def test_allow_list_names_existing_float_fields_without_a_unit():
    found, failed = _float_fields()
    if failed:
        pytest.skip(f"optional extras missing: {failed}")
    stale = [k for k in ALLOWED if k not in found]
    assert not stale, f"ALLOWED entries that are no float field (any more): {stale}"
    named = [k for k in ALLOWED if _has_unit(k.rsplit(".", 1)[1])]
    assert not named, f"ALLOWED entries that carry a unit already: {named}"


def test_unit_suffix_rule_on_hand_made_names():
    assert _has_unit("range_min_m") and _has_unit("cliff_persistence_s")
    assert _has_unit("heading_gain_per_s") and _has_unit("floor_cover_frac")
    assert not _has_unit("range_min") and not _has_unit("heading_gain")
    assert not _has_unit("alpha1") and not _has_unit("seconds")


def _renames():
    from depthnav.bench.calibrate import SweepCase
    from depthnav.nav.costmap.cliff_layer import CliffLayerConfig
    from depthnav.nav.costmap.costmap2d import Bounds
    from depthnav.nav.planners.base import GlobalPlannerConfig
    from depthnav.perception.cliff import CliffConfig
    from depthnav.sim.recorder import WaypointPath
    from depthnav.sim.scene import Box, Cylinder, Hole

    sweep = dict(height_m=0.5, tilt_deg=20.0, roll_deg=0.0, scene="s", status="ok",
                 err_height_m=0.0, err_tilt_deg=0.0, err_roll_deg=0.0, std_height_m=0.0,
                 std_tilt_deg=0.0, std_roll_deg=0.0, wrong_plane=False)
    return [
        # (class, other keywords, old name, new name, value)
        (CliffLayerConfig, {}, "cliff_persistence", "cliff_persistence_s", 2.0),
        (GlobalPlannerConfig, {}, "path_step", "path_step_cells", 0.25),
        (CliffConfig, {}, "angle_increment", "angle_increment_rad", 0.01),
        (WaypointPath, {"waypoints": ((1.0, 0.0),)}, "heading_gain", "heading_gain_per_s", 2.5),
        (SweepCase, {**sweep, "time_ms": 1.0}, "floor_cover", "floor_cover_frac", 0.4),
        (SweepCase, {**sweep, "floor_cover_frac": 0.4}, "ms", "time_ms", 3.0),
        *[(Bounds, {k: 0.0 for k in ("min_x_m", "min_y_m", "max_x_m", "max_y_m")
                    if k != new}, old, new, -1.0)
          for old, new in (("min_x", "min_x_m"), ("min_y", "min_y_m"), ("max_x", "max_x_m"),
                           ("max_y", "max_y_m"))],
        *[(Box, {k: v for k, v in dict(cx_m=1.0, cy_m=2.0, z_min_m=0.0, z_max_m=1.0,
                                       sx_m=0.5, sy_m=0.5).items() if k != new},
           old, new, 0.25)
          for old, new in (("cx", "cx_m"), ("cy", "cy_m"), ("sx", "sx_m"), ("sy", "sy_m"),
                           ("z_min", "z_min_m"))],
        (Box, dict(cx_m=1.0, cy_m=2.0, z_min_m=0.0, sx_m=0.5, sy_m=0.5), "z_max", "z_max_m",
         0.75),
        (Cylinder, dict(cx_m=1.0, cy_m=2.0, z_min_m=0.0, z_max_m=1.0), "radius", "radius_m",
         0.1),
        (Hole, dict(cx_m=1.0, cy_m=2.0, sy_m=0.5, depth_m=0.3), "sx", "sx_m", 0.6),
    ]


@pytest.mark.parametrize(("cls", "kw", "old", "new", "value"), _renames(),
                         ids=lambda x: x if isinstance(x, str) else "")
def test_renamed_fields_warn_and_map(cls, kw, old, new, value):
    with pytest.warns(DeprecationWarning, match=f"{cls.__name__}.{old} is deprecated, use "
                                                f"{cls.__name__}.{new}"):
        obj = cls(**kw, **{old: value})
    assert getattr(obj, new) == value
    with pytest.warns(DeprecationWarning, match=new):
        assert getattr(obj, old) == value
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # the new name is quiet
        assert getattr(cls(**kw, **{new: value}), new) == value
