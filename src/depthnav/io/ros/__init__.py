"""ROS bag reading / writing and message (de)serialisation, built on the optional rosbags.

The public entry points live in :mod:`depthnav.io.bags`; this subpackage holds the parts:
:mod:`._lib` (lazy rosbags import, typestores), :mod:`.messages` (sensor_msgs <-> numpy),
:mod:`.reader` (:class:`BagReader`) and :mod:`.writer` (:class:`BagWriter`).
"""

from depthnav.io.ros.messages import MessageFactory
from depthnav.io.ros.reader import BagReader, TopicInfo, bag_kind, is_bag_path
from depthnav.io.ros.writer import BagWriter, output_format

__all__ = [
    "BagReader",
    "BagWriter",
    "MessageFactory",
    "TopicInfo",
    "bag_kind",
    "is_bag_path",
    "output_format",
]
