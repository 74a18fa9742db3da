"""Read a 2D laser log from a bag: LaserScans, odometry poses and the sensor's mount.

* scans: every ``sensor_msgs/LaserScan`` of one topic, stamped by ``header.stamp``; the
  beam layout (count, angles, limits) must not change within the log;
* odometry: the *pose* of ``nav_msgs/Odometry`` messages (the twist is ignored, it is not
  trustworthy in converted logs), or the ``odom_frame -> base_frame`` transform of ``/tf``;
* mount: the ``base_frame -> <scan frame>`` transform of ``/tf_static`` (or ``/tf``),
  identity when the bag has none.

Poses are planar ``(x_m, y_m, yaw_rad)`` (REP 105: odom frame; REP 103 base frame).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from depthnav.core.errors import BagError, InputError
from depthnav.geometry.se2 import yaw_from_quaternion
from depthnav.io.ros.messages import stamp_ns
from depthnav.io.ros.reader import BagReader

__all__ = ["LaserLog", "read_laser_log", "LASER_SCAN", "ODOMETRY", "TF"]

log = logging.getLogger(__name__)

LASER_SCAN = ("sensor_msgs/msg/LaserScan", "sensor_msgs/LaserScan")
ODOMETRY = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry")
TF = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage", "tf/tfMessage", "tf/msg/tfMessage")


@dataclass(frozen=True)
class LaserLog:
    """A log of scans (header stamps, s) with its odometry and the sensor's mount."""

    stamps_s: NDArray[np.float64]
    ranges: NDArray[np.float32]
    angles_rad: NDArray[np.float64]
    range_min: float
    range_max: float
    frame_id: str
    odom_stamps_s: NDArray[np.float64] | None
    odom_poses: NDArray[np.float64] | None
    base_to_sensor: tuple[float, float, float]
    duration_s: float
    scan_topic: str
    odom_source: str


def _pick_topic(reader: BagReader, wanted: str | None, types: tuple[str, ...],
                what: str) -> str | None:
    if wanted is not None:
        if wanted not in reader.topics:
            raise InputError(f"{what} topic {wanted} not in {reader.path}; it has: "
                             f"{', '.join(sorted(reader.topics)) or 'no topics'}")
        if reader.topics[wanted].msgtype not in types:
            raise InputError(f"topic {wanted} of {reader.path} is "
                             f"{reader.topics[wanted].msgtype}, not {types[0]}")
        return wanted
    cands = sorted(t for t, i in reader.topics.items() if i.msgtype in types)
    if len(cands) <= 1:
        return cands[0] if cands else None
    for usual in ("/scan", "/odom"):  # the ROS names, when the bag has them
        if usual in cands:
            return usual
    raise InputError(f"{reader.path} has several {what} topics ({', '.join(cands)}); "
                     f"choose one with --{what.split()[0][:4]}-topic")


def _planar(tr) -> tuple[float, float, float]:
    q = np.array([tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w])
    return (float(tr.translation.x), float(tr.translation.y), float(yaw_from_quaternion(q)))


def read_laser_log(path: str | Path, *, scan_topic: str | None = None,
                   odom_topic: str | None = None, use_tf: bool = False,
                   odom_frame: str = "odom", base_frame: str = "base_link",
                   no_odometry: bool = False,
                   progress: Callable[[int, int], None] | None = None) -> LaserLog:
    """Read scans and odometry from the bag at ``path``.

    ``scan_topic`` / ``odom_topic`` default to the only topic of their type (``/scan`` /
    ``/odom`` when there are several, else InputError);
    ``use_tf`` takes odometry from ``/tf`` instead; ``no_odometry`` reads none.
    ``progress(done, total)`` is called every 500 messages.

    Parameters
    ----------
    path : str or Path
        The bag.
    scan_topic, odom_topic : str, optional
        The topics to read.
    use_tf : bool
        Odometry from ``/tf`` (``odom_frame`` -> ``base_frame``).
    odom_frame, base_frame : str
        The frames of the odometry transform.
    no_odometry : bool
        Read no odometry.
    progress : callable, optional
        ``progress(done, total)``.
    """
    with BagReader(path) as r:
        st = _pick_topic(r, scan_topic, LASER_SCAN, "scan")
        if st is None:
            raise InputError(f"{r.path} has no sensor_msgs/LaserScan topic; it has: "
                             f"{', '.join(sorted(r.topics)) or 'no topics'}")
        ot = None
        tf_topics = [t for t, i in r.topics.items() if i.msgtype in TF]
        if not no_odometry and not use_tf:
            ot = _pick_topic(r, odom_topic, ODOMETRY, "odometry")
            if ot is None and odom_topic is None and "/tf" in tf_topics:
                use_tf = True
        if no_odometry:
            use_tf = False
        topics = [st] + ([ot] if ot else []) + tf_topics
        total = sum(r.topics[t].count for t in topics)
        stamps: list[int] = []
        rows: list[NDArray[np.float32]] = []
        layout = None
        frame = ""
        o_t: list[int] = []
        o_p: list[tuple[float, float, float]] = []
        mount: dict[str, tuple[float, float, float]] = {}
        done = 0
        for conn, _t, raw, idx in r.messages(topics):
            done += 1
            if progress is not None and done % 500 == 0:
                progress(done, total)
            msg = r.deserialize(raw, conn.msgtype, conn.topic, idx)
            if conn.topic == st:
                lay = (len(msg.ranges), float(msg.angle_min), float(msg.angle_increment),
                       float(msg.range_min), float(msg.range_max))
                if layout is None:
                    layout = lay
                    frame = msg.header.frame_id
                elif lay[0] != layout[0] or not np.allclose(lay[1:], layout[1:]):
                    raise BagError(f"{st} message {idx}: beam layout changed within the log "
                                   f"({layout} -> {lay})")
                stamps.append(stamp_ns(msg.header))
                rows.append(np.asarray(msg.ranges, np.float32))
            elif conn.topic == ot:
                o_t.append(stamp_ns(msg.header))
                p = msg.pose.pose
                q = np.array([p.orientation.x, p.orientation.y, p.orientation.z,
                              p.orientation.w])
                o_p.append((float(p.position.x), float(p.position.y),
                            float(yaw_from_quaternion(q))))
            else:
                for tr in msg.transforms:
                    parent = tr.header.frame_id.lstrip("/")
                    child = tr.child_frame_id.lstrip("/")
                    if use_tf and parent == odom_frame and child == base_frame:
                        o_t.append(stamp_ns(tr.header))
                        o_p.append(_planar(tr.transform))
                    elif parent == base_frame:
                        mount[child] = _planar(tr.transform)
        duration_s = r.duration_ns * 1e-9
    if layout is None:
        raise InputError(f"scan topic {st} of {path} holds no messages")
    n_b, a0, da, rmin, rmax = layout
    if not (rmax > rmin >= 0) or not np.isfinite(rmax):
        raise BagError(f"{st}: range limits [{rmin}, {rmax}] are not valid")
    ranges = np.vstack(rows)
    t_s = np.asarray(stamps, np.float64) * 1e-9
    order = np.argsort(t_s, kind="stable")
    if np.any(np.diff(order) != 1):
        log.warning("%s: scans not in stamp order; sorted by header stamp", st)
        t_s, ranges = t_s[order], ranges[order]
    odom_t = odom_p = None
    source = "none"
    if o_t:
        odom_t = np.asarray(o_t, np.float64) * 1e-9
        odom_p = np.asarray(o_p, np.float64)
        k = np.argsort(odom_t, kind="stable")
        odom_t, odom_p = odom_t[k], odom_p[k]
        source = f"tf {odom_frame} -> {base_frame}" if use_tf else f"{ot} (pose)"
    elif not no_odometry and (ot is not None or use_tf):
        log.warning("no odometry messages found; mapping by scan matching only")
    fid = frame.lstrip("/")
    if fid not in mount and fid != base_frame:
        log.warning("%s: no %s -> %s transform in the bag; the scanner is taken to sit at the "
                    "base origin", path, base_frame, fid or "(empty frame_id)")
    b2s = mount.get(fid, (0.0, 0.0, 0.0))
    angles = np.asarray(a0 + da * np.arange(n_b), dtype=np.float64)
    return LaserLog(t_s, ranges, angles, rmin, rmax, fid, odom_t, odom_p,
                    b2s, duration_s, st, source)
