"""Independent DDS peer (Eclipse Cyclone DDS, loopback only) for test_ros2_nodes.py:
subscribes ``rt/<topic>`` as sensor_msgs/msg/LaserScan with its own IDL definition and
saves the serialized samples exactly as they arrived.

Usage: peer_cyclone.py TOPIC N OUT.pkl TIMEOUT_S
"""


import os
import pickle
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import InstanceState, Policy, Qos, SampleState, ViewState
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float32, int32, sequence, uint32
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header
    angle_min: float32
    angle_max: float32
    angle_increment: float32
    time_increment: float32
    scan_time: float32
    range_min: float32
    range_max: float32
    ranges: sequence[float32]
    intensities: sequence[float32]


def main() -> int:
    topic_name, n, out_path, timeout = sys.argv[1], int(sys.argv[2]), sys.argv[3], float(
        sys.argv[4])
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    topic = Topic(dp, "rt/" + topic_name.lstrip("/"), LaserScan)
    reader = DataReader(dp, topic, qos=Qos(Policy.Reliability.Reliable(0),
                                            Policy.History.KeepLast(50)))
    try:  # the bytes as received (private API of the binding), else re-serialized samples
        from cyclonedds._clayer import ddspy_take
    except ImportError:
        ddspy_take = None
    got: list[bytes] = []
    decoded: list[tuple[int, str]] = []
    end = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < end:
        if ddspy_take is not None:
            ret = ddspy_take(reader._ref, SampleState.Any | ViewState.Any | InstanceState.Any,
                             16)
            if isinstance(ret, int):
                ret = []
            for data, info in ret:
                if info.valid_data:
                    got.append(bytes(data))
                    s = LaserScan.deserialize(data)
                    decoded.append((s.header.stamp.sec * 10**9 + s.header.stamp.nanosec,
                                    s.header.frame_id))
        else:
            for s in reader.take(16):
                got.append(s.serialize())
                decoded.append((s.header.stamp.sec * 10**9 + s.header.stamp.nanosec,
                                s.header.frame_id))
        time.sleep(0.01)
    with open(out_path, "wb") as fh:
        pickle.dump({"raw": got, "decoded": decoded, "raw_api": ddspy_take is not None}, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
