"""Live view in the Foxglove app over a local WebSocket (the optional ``foxglove-sdk``).

:class:`LiveView` starts a Foxglove WebSocket server on 127.0.0.1 (its own SDK context, no
global state) and streams, per frame: ``/scan`` (foxglove.LaserScan, in ``frame_id``),
``/depth`` (foxglove.RawImage 16UC1 / 32FC1 as given), ``/debug_image`` (mono8 pixel
classes), ``/tf`` (foxglove.FrameTransform floor -> camera optical frame from the mount:
the floor fit) and ``/mount`` (JSON: height_m, tilt_deg, roll_deg, source, and the standard
errors when calibrated).  Open the Foxglove app, "Open connection", ``ws://127.0.0.1:PORT``.
Stamps are the frames' (ns); nothing is written to disk.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from depthnav.core.errors import DepthnavError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.mount import SensorMount

__all__ = ["LiveView", "require_foxglove"]


def require_foxglove() -> Any:
    """The ``foxglove`` module (foxglove-sdk); DepthnavError naming the extra when missing."""
    try:
        import foxglove  # optional: the view extra
    except ImportError as err:
        raise DepthnavError(f"depthnav view needs foxglove-sdk: pip install 'depthnav[view]' "
                            f"({err})") from None
    return foxglove


MOUNT_SCHEMA = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in (
        "height_m", "tilt_deg", "roll_deg", "height_std_m", "tilt_std_deg", "roll_std_deg")}
    | {"source": {"type": "string"}},
}


class LiveView:
    """A Foxglove WebSocket server streaming depthnav results (see the module docstring).

    Parameters
    ----------
    port : int
        TCP port on 127.0.0.1 (0: any free port; see :attr:`port`).
    camera_frame : str
        Frame id of the depth / debug images and child frame of ``/tf``.
    """

    def __init__(self, port: int = 8765, camera_frame: str = "camera_depth_optical_frame",
                 name: str = "depthnav") -> None:
        fg = require_foxglove()
        from foxglove import channels as ch

        self._m = importlib_messages()
        self.camera_frame = camera_frame
        self.context = fg.Context()
        self.server = fg.start_server(name=name, host="127.0.0.1", port=port,
                                      context=self.context)
        self.port = int(self.server.port)
        self._scan = ch.LaserScanChannel("/scan", context=self.context)
        self._depth = ch.RawImageChannel("/depth", context=self.context)
        self._debug = ch.RawImageChannel("/debug_image", context=self.context)
        self._tf = ch.FrameTransformChannel("/tf", context=self.context)
        self._mount = fg.Channel("/mount", schema=MOUNT_SCHEMA, message_encoding="json",
                                 context=self.context)

    def _ts(self, stamp_ns: int) -> Any:
        return self._m.Timestamp(int(stamp_ns // 1_000_000_000), int(stamp_ns % 1_000_000_000))

    def _image(self, a: np.ndarray, encoding: str, stamp_ns: int) -> Any:
        a = np.ascontiguousarray(a)
        if a.dtype.byteorder == ">":
            a = a.astype(a.dtype.newbyteorder("<"))
        return self._m.RawImage(timestamp=self._ts(stamp_ns), frame_id=self.camera_frame,
                                width=int(a.shape[1]), height=int(a.shape[0]),
                                encoding=encoding, step=int(a.strides[0]), data=a.tobytes())

    def publish(self, stamp_ns: int, *, scan: LaserScan | None = None,
                depth: np.ndarray | None = None, encoding: str = "16UC1",
                debug_image: np.ndarray | None = None, mount: SensorMount | None = None,
                mount_info: dict[str, Any] | None = None) -> None:
        """Stream one frame's results (each optional).

        Parameters
        ----------
        stamp_ns : int
            The frame's stamp, ns since the epoch (every message's timestamp and log time).
        scan : LaserScan, optional
            Logged on ``/scan`` in its own frame (``scan`` when it has none).
        depth : ndarray, optional
            The depth frame, logged on ``/depth``.
        encoding : str
            ``depth``'s ROS encoding (``16UC1`` mm, ``32FC1`` m).
        debug_image : ndarray, optional
            The converter's debug picture, logged on ``/debug_image``.
        mount : SensorMount, optional
            The camera's pose over the floor: the ``floor -> camera`` transform on ``/tf``
            and its height / tilt / roll on ``/mount``.
        mount_info : dict, optional
            Extra fields of the ``/mount`` message (with ``mount`` only).
        """
        m = self._m
        t = int(stamp_ns)
        if scan is not None:
            self._scan.log(m.LaserScan(
                timestamp=self._ts(t), frame_id=scan.frame_id or "scan",
                pose=m.Pose(position=m.Vector3(x=0.0, y=0.0, z=0.0),
                            orientation=m.Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                start_angle=float(scan.angle_min), end_angle=float(scan.angle_max),
                ranges=[float(r) for r in scan.ranges], intensities=[]), log_time=t)
        if depth is not None:
            self._depth.log(self._image(depth, encoding, t), log_time=t)
        if debug_image is not None:
            self._debug.log(self._image(debug_image, "mono8", t), log_time=t)
        if mount is not None:
            from depthnav.io.ros.messages import quaternion_from_matrix

            q = quaternion_from_matrix(mount.rotation_floor_from_optical())
            self._tf.log(m.FrameTransform(
                timestamp=self._ts(t), parent_frame_id="floor", child_frame_id=self.camera_frame,
                translation=m.Vector3(x=0.0, y=0.0, z=float(mount.height_m)),
                rotation=m.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])), log_time=t)
            doc = {"height_m": mount.height_m, "tilt_deg": mount.tilt_deg,
                   "roll_deg": mount.roll_deg, **(mount_info or {})}
            self._mount.log(json.dumps(doc).encode(), log_time=t)

    def close(self) -> None:
        """Stop the WebSocket server."""
        self.server.stop()


def importlib_messages() -> Any:
    """``foxglove.messages`` (newer SDKs) or ``foxglove.schemas`` (older)."""
    import importlib

    try:
        return importlib.import_module("foxglove.messages")
    except ImportError:
        return importlib.import_module("foxglove.schemas")
