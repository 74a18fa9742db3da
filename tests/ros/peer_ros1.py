"""ROS 1 test peer (run by test_ros1_nodes.py under an interpreter with Debian's rospy).

Publishes depth frames + camera info, records the node's scans, changes parameters with
``rospy.set_param`` and replays a bag written with Debian's ``rosbag`` Python API.
Usage: peer_ros1.py SPEC.json OUT.json
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import rosbag
import rospy
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from std_msgs.msg import Header


def stamp_of(ns: int) -> rospy.Time:
    return rospy.Time(ns // 10**9, ns % 10**9)


def main() -> int:
    spec = json.loads(open(sys.argv[1]).read())
    frames = np.load(spec["frames"])
    cam = spec["camera"]
    rospy.init_node("depthnav_test_peer", anonymous=True, disable_signals=True)
    pub_img = rospy.Publisher(spec["image_topic"], Image, queue_size=10)
    pub_info = rospy.Publisher(spec["info_topic"], CameraInfo, queue_size=10)
    out: dict = {"scans": [], "events": []}

    def image(i: int, ns: int) -> tuple[Image, CameraInfo]:
        h = Header(stamp=stamp_of(ns), frame_id=spec["frame_id"])
        a = frames[i]
        img = Image(header=h, height=a.shape[0], width=a.shape[1], encoding="16UC1",
                    is_bigendian=0, step=a.shape[1] * 2, data=a.astype("<u2").tobytes())
        info = CameraInfo(header=h, height=cam["height"], width=cam["width"],
                          distortion_model="plumb_bob", D=[0.0] * 5,
                          K=[cam["fx"], 0, cam["cx"], 0, cam["fy"], cam["cy"], 0, 0, 1],
                          R=[1, 0, 0, 0, 1, 0, 0, 0, 1],
                          P=[cam["fx"], 0, cam["cx"], 0, 0, cam["fy"], cam["cy"], 0, 0, 0, 1, 0])
        return img, info

    # lazy subscription: the node is up (its scan topic is advertised) but nobody listens
    end = time.monotonic() + 30
    while time.monotonic() < end:
        if any(t == spec["output_topic"] for t, _ in rospy.get_published_topics()):
            break
        time.sleep(0.1)
    time.sleep(1.0)
    out["lazy_before"] = pub_img.get_num_connections()
    scans: list = []
    otype = spec.get("output_type", "sensor_msgs/LaserScan").split("/")
    ocls = getattr(__import__(otype[0] + ".msg", fromlist=[otype[1]]), otype[1])
    rospy.Subscriber(spec["output_topic"], ocls, scans.append, queue_size=50)
    extra: dict[str, list] = {}
    for topic, typ in spec.get("extra_outputs", {}).items():
        pkg, name = typ.split("/")
        cls = getattr(__import__(pkg + ".msg", fromlist=[name]), name)
        extra[topic] = []
        rospy.Subscriber(topic, cls, extra[topic].append, queue_size=50)
    end = time.monotonic() + 20
    while pub_img.get_num_connections() == 0 and time.monotonic() < end:
        time.sleep(0.05)
    out["lazy_after"] = pub_img.get_num_connections()
    time.sleep(0.5)

    def send(i: int, ns: int, n_expected: int) -> None:
        img, info = image(i, ns)
        pub_info.publish(info)
        pub_img.publish(img)
        end = time.monotonic() + 10
        while len(scans) < n_expected and time.monotonic() < end:
            time.sleep(0.01)

    n = 0
    for phase in spec["phases"]:
        if phase.get("set_params"):
            for k, v in phase["set_params"].items():
                rospy.set_param(spec["node_name"] + "/" + k, v)
            time.sleep(phase.get("settle_s", 1.5))
        if phase.get("bag"):
            # write a bag with Debian's rosbag, then replay what it reads back
            with rosbag.Bag(phase["bag"], "w", compression=phase.get("compression", "none")) \
                    as bag:
                for i, ns in phase["frames"]:
                    img, info = image(i, ns)
                    bag.write(spec["info_topic"], info, stamp_of(ns))
                    bag.write(spec["image_topic"], img, stamp_of(ns))
            with rosbag.Bag(phase["bag"]) as bag:
                for topic, msg, _t in bag.read_messages():
                    (pub_img if topic == spec["image_topic"] else pub_info).publish(msg)
                    if topic == spec["image_topic"]:
                        n += 1
                        end = time.monotonic() + 10
                        while len(scans) < n and time.monotonic() < end:
                            time.sleep(0.01)
            continue
        for i, ns in phase["frames"]:
            n += 1
            send(i, ns, n)
    time.sleep(0.3)
    for s in scans:
        if not isinstance(s, LaserScan):
            out["scans"].append({"data": s.data})
            continue
        out["scans"].append({
            "stamp": s.header.stamp.to_nsec(), "frame_id": s.header.frame_id,
            "angle_min": s.angle_min, "angle_increment": s.angle_increment,
            "range_max": s.range_max, "range_min": s.range_min,
            "ranges": [repr(float(r)) for r in s.ranges]})
    out["extra"] = {}
    for topic, msgs in extra.items():
        rec = []
        for m in msgs:
            if hasattr(m, "transforms"):
                rec.append({"transforms": [
                    {"stamp": t.header.stamp.to_nsec(), "parent": t.header.frame_id,
                     "child": t.child_frame_id,
                     "q": [t.transform.rotation.x, t.transform.rotation.y,
                           t.transform.rotation.z, t.transform.rotation.w]}
                    for t in m.transforms]})
            elif hasattr(m, "polygon"):
                rec.append({"stamp": m.header.stamp.to_nsec(), "frame_id": m.header.frame_id,
                            "points": [[p.x, p.y, p.z] for p in m.polygon.points]})
            else:
                rec.append({"data": m.data})
        out["extra"][topic] = rec
    with open(sys.argv[2], "w") as fh:
        json.dump(out, fh)
    rospy.signal_shutdown("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
