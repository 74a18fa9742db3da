"""Localize a recorded bag offline: odometry, Madgwick, EKF / UKF or AMCL -> trajectory.

Reads a ROS 1 / ROS 2 bag read-only, finds the odometry (nav_msgs/Odometry), IMU
(sensor_msgs/Imu) and LaserScan topics (or takes the ones named), plays them in log order
through the chosen filter and returns a :class:`~depthnav.io.trajectory.Trajectory`
(one pose per filter output):

* ``odom``: the odometry messages' poses (base_link in odom, REP 105);
* ``madgwick``: the IMU orientation from the Madgwick filter (position 0);
* ``ekf`` / ``ukf``: robot_localization's node over the bag (``--params`` its YAML; without
  one, odom0 fuses vx, vy, vyaw and imu0 yaw rate in two_d_mode), output at ``frequency``;
* ``amcl``: AMCL on a map_server map, base_link in map at every scan (``T_map_odom`` of the
  last update composed with the odometry at the scan's stamp).  The laser pose in base_link
  comes from ``/tf_static`` / ``/tf`` (a direct base -> laser transform) or is given.
"""

from __future__ import annotations

import logging
import math
import stat
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from depthnav.core.errors import InputError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.se2 import (
    compose,
    inverse,
    quaternion_from_yaw,
    wrap_angle,
    yaw_from_quaternion,
)
from depthnav.io.bags import BagWriter
from depthnav.io.map_server import load_map
from depthnav.io.params import typed_param
from depthnav.io.ros.messages import IMU, LASER_SCAN, ODOMETRY, TF_MESSAGE, stamp_ns
from depthnav.io.ros.reader import BagReader
from depthnav.io.trajectory import Trajectory
from depthnav.localization.amcl import Amcl, AmclConfig
from depthnav.localization.fusion import (
    PLANAR_PROCESS_NOISE,
    FilterConfig,
    FusionFilter,
    Measurement,
    SensorConfig,
)
from depthnav.localization.madgwick import MadgwickConfig, MadgwickFilter
from depthnav.localization.params import (
    load_amcl_params,
    load_filter_params,
    read_param_file,
    ros_nodes,
    select_node,
)

__all__ = ["FILTERS", "LocalizeRequest", "LocalizeResult", "find_topics", "localize_bag",
           "write_localization_bag"]

log = logging.getLogger(__name__)
FILTERS = ("odom", "madgwick", "ekf", "ukf", "amcl")
PREFERRED = {ODOMETRY: ("/odom", "odom", "/odometry/filtered"), IMU: ("/imu/data", "/imu"),
             LASER_SCAN: ("/scan", "scan")}


@dataclass
class LocalizeRequest:
    """What to run: the filter, topics (None: found), parameter file, map, initial pose."""

    bag: Path
    filter: str
    params: Path | None = None
    node: str | None = None
    map_yaml: Path | None = None
    initial_pose: tuple[float, float, float] | None = None  # x_m, y_m, yaw_rad
    global_localization: bool = False
    odom_topic: str | None = None
    imu_topic: str | None = None
    scan_topics: Sequence[str] = ()
    laser_pose: tuple[float, float, float] | None = None  # in base_link, m / rad


@dataclass
class LocalizeResult:
    """The trajectory, the topics used, notes; for a bag output also the frame, planar
    covariances (N, 3, 3) and (AMCL) the odometry pose at each output (N, 3)."""

    trajectory: Trajectory
    topics: dict[str, list[str]]
    notes: list[str] = field(default_factory=list)
    jumps: list[Any] = field(default_factory=list)
    frame_id: str = "odom"
    covariances: np.ndarray | None = None
    odom_poses: np.ndarray | None = None


def _check_bag_path(p: Path) -> None:
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"bag not found: {p}") from None
    except OSError as err:
        raise InputError(f"cannot read {p}: {err.strerror}") from err
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise InputError(f"{p} is not a regular file or folder (a FIFO or device?)")


def find_topics(reader: BagReader, msgtype: str, chosen: Sequence[str] | str | None,
                required: bool, what: str) -> list[str]:
    """Topics of ``msgtype``: the chosen ones (checked), else the preferred / only one.

    Parameters
    ----------
    reader : BagReader
        The open bag.
    msgtype : str
        The ROS message type (``sensor_msgs/msg/LaserScan``).
    chosen : str or sequence of str or None
        Topics given by the user; each must exist in the bag with type ``msgtype``.
    required : bool
        Raise when the bag has no topic of the type (else return an empty list).
    what : str
        What the topics carry, for the messages ("scan", "odometry").

    Raises
    ------
    InputError
        A chosen topic is missing or of another type, a required topic is missing, or
        several candidates and none preferred.
    """
    have = [t for t, i in reader.topics.items() if i.msgtype == msgtype and i.count > 0]
    if chosen:
        names = [chosen] if isinstance(chosen, str) else list(chosen)
        for n in names:
            info = reader.topics.get(n)
            if info is None:
                raise InputError(f"topic {n} not in {reader.path}; {what} topics: "
                                 f"{', '.join(have) or 'none'}")
            if info.msgtype != msgtype:
                raise InputError(f"topic {n} is {info.msgtype}, not {msgtype}")
        return names
    if not have:
        if required:
            raise InputError(f"{reader.path} has no {what} topic ({msgtype})")
        return []
    if len(have) == 1:
        return have
    for pref in PREFERRED.get(msgtype, ()):
        if pref in have:
            return [pref]
    raise InputError(f"{reader.path} has several {what} topics ({', '.join(sorted(have))}); "
                     "choose one with a flag")


def _laser_pose_from_tf(reader: BagReader, scan_frames: set[str], base: str
                        ) -> dict[str, tuple[float, float, float]]:
    out: dict[str, tuple[float, float, float]] = {}
    tf_topics = [t for t, i in reader.topics.items() if i.msgtype == TF_MESSAGE]
    if not tf_topics:
        return out
    for conn, _, raw, i in reader.messages(tf_topics):
        msg = reader.deserialize(raw, conn.msgtype, conn.topic, i)
        for tr in msg.transforms:
            child = str(tr.child_frame_id).lstrip("/")
            parent = str(tr.header.frame_id).lstrip("/")
            if child in scan_frames and parent == base and child not in out:
                t, q = tr.transform.translation, tr.transform.rotation
                out[child] = (float(t.x), float(t.y),
                              float(yaw_from_quaternion([q.x, q.y, q.z, q.w])))
        if len(out) == len(scan_frames):
            break
    return out


def _scan_from_msg(msg: Any) -> LaserScan:
    return LaserScan(angle_min=float(msg.angle_min), angle_max=float(msg.angle_max),
                     angle_increment=float(msg.angle_increment),
                     range_min=float(msg.range_min), range_max=float(msg.range_max),
                     ranges=np.asarray(msg.ranges, dtype=np.float32),
                     time_increment=float(msg.time_increment), scan_time=float(msg.scan_time),
                     frame_id=str(msg.header.frame_id), stamp=stamp_ns(msg.header))


def _odom_tuple(msg: Any) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                   np.ndarray, np.ndarray]:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    tl, ta = msg.twist.twist.linear, msg.twist.twist.angular
    return (stamp_ns(msg.header) * 1e-9, np.array([p.x, p.y, p.z], float),
            np.array([q.x, q.y, q.z, q.w], float), np.array([tl.x, tl.y, tl.z], float),
            np.array([ta.x, ta.y, ta.z], float), np.asarray(msg.pose.covariance, float),
            np.asarray(msg.twist.covariance, float))


def localize_bag(req: LocalizeRequest, progress: Callable[[int], object] | None = None
                 ) -> LocalizeResult:
    """Run ``req`` (see the module docstring); ``progress(n)`` is told of each message."""
    if req.filter not in FILTERS:
        raise InputError(f"filter must be one of {', '.join(FILTERS)}, got {req.filter!r}")
    bag = Path(req.bag)
    _check_bag_path(bag)
    with BagReader(bag) as reader:
        f = req.filter
        odom = find_topics(reader, ODOMETRY, req.odom_topic, f in ("odom", "amcl"),
                           "odometry")
        imu = find_topics(reader, IMU, req.imu_topic, f == "madgwick", "IMU")
        scans = find_topics(reader, LASER_SCAN, list(req.scan_topics) or None, f == "amcl",
                            "LaserScan") if f == "amcl" or req.scan_topics else []
        topics = {"odometry": odom, "imu": imu, "scan": scans}
        frame, cov, odo = "odom", None, None
        notes: list[str]
        jumps: list[Any]
        if f == "odom":
            traj, notes, jumps = _run_odom(reader, odom, progress), [], []
        elif f == "madgwick":
            traj, notes, jumps = _run_madgwick(reader, imu, req, progress), [], []
            frame = "odom"
        elif f in ("ekf", "ukf"):
            traj, notes, jumps, frame, cov = _run_fusion(reader, odom, imu, req, progress)
        else:
            traj, notes, jumps, cov, odo = _run_amcl(reader, odom, scans, req, progress)
            frame = "map"
    if len(traj) == 0:
        raise InputError(f"the {f} filter produced no pose from {bag}")
    return LocalizeResult(traj, topics, notes, jumps, frame, cov, odo)


def _run_odom(reader: BagReader, topics: list[str], progress) -> Trajectory:
    t, xyz, q = [], [], []
    for conn, _, raw, i in reader.messages(topics):
        o = _odom_tuple(reader.deserialize(raw, conn.msgtype, conn.topic, i))
        t.append(o[0])
        xyz.append(o[1])
        q.append(o[2] / np.linalg.norm(o[2]) if np.linalg.norm(o[2]) > 0 else [0, 0, 0, 1])
        if progress:
            progress(1)
    return Trajectory(np.array(t), np.array(xyz).reshape(-1, 3), np.array(q).reshape(-1, 4))


def _run_madgwick(reader: BagReader, topics: list[str], req: LocalizeRequest,
                  progress) -> Trajectory:

    cfg = MadgwickConfig()
    if req.params is not None:
        cfg = _madgwick_params(req.params, req.node)
    t, g, a = [], [], []
    for conn, _, raw, i in reader.messages(topics):
        m = reader.deserialize(raw, conn.msgtype, conn.topic, i)
        t.append(stamp_ns(m.header) * 1e-9)
        g.append([m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z])
        a.append([m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z])
        if progress:
            progress(1)
    order = np.argsort(np.array(t), kind="stable")
    ts = np.array(t)[order]
    q = MadgwickFilter(cfg).run(ts, np.array(g, float).reshape(-1, 3)[order],
                                np.array(a, float).reshape(-1, 3)[order])
    return Trajectory(ts, np.zeros((ts.size, 3)), q)


def _madgwick_params(path: Path, node: str | None):

    name, p = select_node(ros_nodes(read_param_file(path)), ("gain", "zeta", "use_mag",
                                                              "world_frame"), node,
                          "imu_filter_madgwick", str(path))
    kw: dict[str, Any] = {}
    for key, typ in (("gain", float), ("zeta", float), ("world_frame", str),
                     ("use_mag", bool), ("stateless", bool)):
        if key in p:
            kw[key] = typed_param(key, p[key], typ, str(path))
    return MadgwickConfig(**kw)


def _default_filter_config(kind: str, odom: list[str], imu: list[str]):

    sensors = []
    if odom:
        sensors.append(SensorConfig("odom0", odom[0], tuple(i in (6, 7, 11) for i in range(15))))
    if imu:
        sensors.append(SensorConfig("imu0", imu[0], tuple(i == 11 for i in range(15))))
    return FilterConfig(filter_type=kind, two_d_mode=True, sensors=tuple(sensors),
                        process_noise_covariance=PLANAR_PROCESS_NOISE)


def _run_fusion(reader: BagReader, odom: list[str], imu: list[str], req: LocalizeRequest,
                progress):
    from dataclasses import replace


    notes: list[str] = []
    if req.params is not None:
        lp = load_filter_params(req.params, req.filter, req.node)
        cfg = lp.config
        notes += lp.warnings
    else:
        cfg = _default_filter_config(req.filter, odom, imu)
        notes.append("no --params: odom0 fuses vx, vy, vyaw; imu0 fuses vyaw (two_d_mode, "
                     "planar process noise)")
    cfg = replace(cfg, filter_type=req.filter)
    by_topic = {}
    for s in cfg.sensors:
        t = s.topic.lstrip("/")
        match = [x for x in reader.topics if x.lstrip("/") == t]
        if not match:
            raise InputError(f"{s.name} topic {s.topic} not in {reader.path}; it has: "
                             f"{', '.join(sorted(reader.topics))}")
        by_topic[match[0]] = s
    if not by_topic:
        raise InputError("the filter configuration has no inputs (odomN / imuN ...)")

    def measurements():
        for conn, _, raw, i in reader.messages(list(by_topic)):
            s = by_topic[conn.topic]
            m = reader.deserialize(raw, conn.msgtype, conn.topic, i)
            if progress:
                progress(1)
            if conn.msgtype == ODOMETRY:
                t, xyz, q, lin, ang, pc, tc = _odom_tuple(m)
                yield Measurement.from_odometry(t, s.name, xyz, q, lin, ang, pc, tc)
            elif conn.msgtype == IMU:
                oc = np.asarray(m.orientation_covariance, float)
                q = None if oc[0] == -1 else [m.orientation.x, m.orientation.y,
                                                m.orientation.z, m.orientation.w]
                yield Measurement.from_imu(
                    stamp_ns(m.header) * 1e-9, s.name, q,
                    [m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z],
                    [m.linear_acceleration.x, m.linear_acceleration.y,
                     m.linear_acceleration.z], oc,
                    np.asarray(m.angular_velocity_covariance, float),
                    np.asarray(m.linear_acceleration_covariance, float))
            else:
                raise InputError(f"{s.name} topic {conn.topic} is {conn.msgtype}; only "
                                 "Odometry and Imu inputs are read offline")

    ff = FusionFilter(cfg)
    outs = list(ff.run(measurements()))
    t = np.array([o.t_s for o in outs])
    st = np.array([o.state for o in outs]).reshape(-1, 15)
    quat = _quat_from_rpy(st[:, 3:6])
    notes.append(f"fused {ff.fused} measurements, rejected {ff.rejected}")
    sel = [0, 1, 5]
    cov = np.array([o.covariance[np.ix_(sel, sel)] for o in outs]).reshape(-1, 3, 3)
    return Trajectory(t, st[:, 0:3].copy(), quat), notes, [], cfg.world_frame, cov


def _quat_from_rpy(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy[:, 0] / 2, rpy[:, 1] / 2, rpy[:, 2] / 2
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.column_stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def _run_amcl(reader: BagReader, odom: list[str], scans: list[str], req: LocalizeRequest,
              progress):

    if req.map_yaml is None:
        raise InputError("--filter amcl needs --map MAP.yaml")
    notes: list[str] = []
    cfg = AmclConfig()
    if req.params is not None:
        lp = load_amcl_params(req.params, req.node)
        cfg = lp.config
        notes += lp.warnings
    grid = load_map(req.map_yaml)
    if req.initial_pose is not None:
        am = Amcl(cfg, grid, initial_pose=req.initial_pose)
    elif req.global_localization or not cfg.set_initial_pose:
        am = Amcl(cfg, grid, global_localization=True)
        notes.append("no initial pose: global localization (uniform particles)")
    else:
        am = Amcl(cfg, grid)
    # odometry first (poses to interpolate at scan stamps), then the scans
    ot, op = [], []
    base = "base_link"
    for conn, _, raw, i in reader.messages(odom):
        m = reader.deserialize(raw, conn.msgtype, conn.topic, i)
        od = _odom_tuple(m)
        ot.append(od[0])
        op.append((od[1][0], od[1][1], float(yaw_from_quaternion(od[2]))))
        base = str(m.child_frame_id).lstrip("/") or base
        if progress:
            progress(1)
    if not ot:
        raise InputError(f"odometry topic {odom[0]} holds no message")
    order = np.argsort(ot, kind="stable")
    ot_a = np.array(ot)[order]
    op_a = np.array(op).reshape(-1, 3)[order]
    yaw_u = np.unwrap(op_a[:, 2])
    laser_poses: dict[str, tuple[float, float, float]] = {}
    out_t, out_p, out_o, out_c = [], [], [], []
    for conn, _, raw, i in reader.messages(scans):
        m = reader.deserialize(raw, conn.msgtype, conn.topic, i)
        scan = _scan_from_msg(m)
        if progress:
            progress(1)
        frame = scan.frame_id.lstrip("/")
        if req.laser_pose is not None:
            lpose = req.laser_pose
        else:
            if frame not in laser_poses:
                found = _laser_pose_from_tf(reader, {frame}, base)
                laser_poses[frame] = found.get(frame, (0.0, 0.0, 0.0))
                if frame not in found:
                    notes.append(f"no {base} -> {frame} transform in the bag: laser at "
                                 "base_link (give --laser-pose)")
            lpose = laser_poses[frame]
        t = (scan.stamp or 0) * 1e-9
        if t < ot_a[0] - 0.5 or t > ot_a[-1] + 0.5:
            continue  # no odometry near this scan
        o = np.array([np.interp(t, ot_a, op_a[:, 0]), np.interp(t, ot_a, op_a[:, 1]),
                      float(wrap_angle(np.interp(t, ot_a, yaw_u)))])
        am.update(o, [(scan, lpose)], t_s=t)
        out_t.append(t)
        out_p.append(am.pose_at(o))
        out_o.append(o)
        out_c.append(am.estimate.covariance if am.estimate is not None else np.eye(3))
    if not out_t:
        raise InputError("no scan overlaps the odometry in time")
    p = np.array(out_p)
    traj = Trajectory(np.array(out_t), np.column_stack([p[:, :2], np.zeros(len(p))]),
                      quaternion_from_yaw(p[:, 2]))
    for ev in am.jumps.events:
        notes.append(f"jump at t = {ev.t_s:.3f} s: {ev.distance_m:.2f} m, "
                     f"{math.degrees(ev.angle_rad):.1f} deg")
    return traj, notes, list(am.jumps.events), np.array(out_c), np.array(out_o)


def write_localization_bag(path: Path, res: LocalizeResult, force: bool = False) -> dict:
    """Write ``res`` as a bag (format by extension): nav_msgs/Odometry on
    ``/localization/odometry`` (``frame_id`` the filter's world frame, child ``base_link``),
    geometry_msgs/PoseWithCovarianceStamped on ``/localization/pose`` and, for AMCL, the
    ``map -> odom`` transform on ``/tf`` (REP 105).  Returns the message counts.

    ``path``: the bag to write; ``force``: replace an existing one."""

    tr = res.trajectory
    n = len(tr)
    cov6 = np.zeros((n, 36))
    if res.covariances is not None:
        c = res.covariances
        for a, ia in enumerate((0, 1, 5)):
            for b, ib in enumerate((0, 1, 5)):
                cov6[:, ia * 6 + ib] = c[:, a, b]
    with BagWriter(path, force=force) as w:
        f = w.factory
        pwc_t = f._t["geometry_msgs/msg/PoseWithCovariance"]
        pwcs_t = f._t["geometry_msgs/msg/PoseWithCovarianceStamped"]
        for i in range(n):
            ns = int(round(tr.stamps_s[i] * 1e9))
            xyz, q = tr.positions_m[i], tr.quaternions_xyzw[i]
            w.write_msg("/localization/odometry", "nav_msgs/msg/Odometry",
                        f.odometry(xyz, q, (0, 0, 0), (0, 0, 0), ns, res.frame_id, "base_link",
                                   pose_cov=cov6[i]), ns)
            msg = pwcs_t(header=f.header(ns, res.frame_id, "pose"),
                         pose=pwc_t(pose=f._pose(xyz, q), covariance=cov6[i]))
            w.write_msg("/localization/pose", "geometry_msgs/msg/PoseWithCovarianceStamped",
                        msg, ns)
            if res.odom_poses is not None:
                p2 = tr.poses_2d()[i]
                t_mo = compose(p2, inverse(res.odom_poses[i]))
                w.write_msg("/tf", "tf2_msgs/msg/TFMessage", f.tf_message([f.transform(
                    "map", "odom", (t_mo[0], t_mo[1], 0.0), quaternion_from_yaw(t_mo[2]),
                    ns)]), ns)
        return dict(w.counts)
