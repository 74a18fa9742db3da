"""Lazy access to the optional ``rosbags`` dependency (the ``depthnav[ros]`` extra).

Only :mod:`depthnav.io` imports rosbags, and only inside functions, so ``import depthnav``
works without it; a missing install becomes one :class:`InputError` telling what to install.
"""

from __future__ import annotations

import functools
import importlib
from types import ModuleType
from typing import Any

from depthnav.core.errors import InputError

__all__ = ["require_rosbags", "ros1_typestore", "ros2_typestore", "typestore_for"]

INSTALL_HINT = (
    "reading and writing ROS bags needs rosbags: install depthnav[ros] "
    "(pip install 'depthnav[ros]')"
)

#: tf2_msgs/TFMessage is not in rosbags' ROS 1 store; same definition as in ROS 1.
_TF_MESSAGE_MSG = "geometry_msgs/TransformStamped[] transforms"


def require_rosbags(module: str = "rosbags") -> ModuleType:
    """Import ``module`` (a rosbags submodule) or raise InputError naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError as err:  # pragma: no cover - depends on the install
        raise InputError(INSTALL_HINT) from err


@functools.cache
def ros1_typestore() -> Any:
    """rosbags' ROS 1 Noetic typestore plus tf2_msgs/msg/TFMessage (shared, read-only use)."""
    typesys = require_rosbags("rosbags.typesys")
    ts = typesys.get_typestore(typesys.Stores.ROS1_NOETIC)
    if "tf2_msgs/msg/TFMessage" not in ts.types:
        ts.register(typesys.get_types_from_msg(_TF_MESSAGE_MSG, "tf2_msgs/msg/TFMessage"))
    return ts


@functools.cache
def ros2_typestore() -> Any:
    """rosbags' ROS 2 Humble typestore (shared, read-only use)."""
    typesys = require_rosbags("rosbags.typesys")
    return typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def typestore_for(ros_version: int) -> Any:
    """The default typestore of ROS ``ros_version`` (1 or 2)."""
    return ros1_typestore() if ros_version == 1 else ros2_typestore()
