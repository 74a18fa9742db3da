"""sensor_msgs and friends <-> numpy / depthnav objects, for ROS 1 and ROS 2 bags.

Decoding works on deserialised rosbags message objects (attribute access, so ROS 1 and
ROS 2 field spellings both work); encoding builds them with :class:`MessageFactory` for the
output's ROS version and serialises them (ROS 1 wire format or CDR).

Depth payloads:

* ``sensor_msgs/Image`` ``16UC1`` / ``mono16`` (uint16, 1000 units per metre in ROS) or
  ``32FC1`` (float32 metres); ``is_bigendian`` and row padding (``step``) honoured.
* ``sensor_msgs/CompressedImage`` as image_transport writes it: ``compressedDepth`` =
  a 12-byte ``ConfigHeader`` (int32 format, float32 depthQuantA, float32 depthQuantB) then a
  16-bit PNG; 32FC1 is stored as inverse depth ``v = A / d - B`` (0 = no reading), so
  ``d = A / (v + B)``; also a bare 16-bit PNG (``"16UC1; png"``).
"""

from __future__ import annotations

import io
import math
import struct
from typing import Any, Literal

import numpy as np

from depthnav.core.errors import BagError
from depthnav.core.laserscan import LaserScan
from depthnav.geometry.camera import CameraModel
from depthnav.io.ros._lib import typestore_for

__all__ = [
    "CAMERA_INFO",
    "COMPRESSED_IMAGE",
    "DEPTH_ENCODINGS",
    "IMAGE",
    "MessageFactory",
    "PNG_MAGIC",
    "camera_from_info",
    "decode_compressed_depth",
    "decode_image",
    "encode_compressed_depth",
    "quaternion_from_matrix",
    "stamp_ns",
]

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
LASER_SCAN = "sensor_msgs/msg/LaserScan"
POINT_CLOUD2 = "sensor_msgs/msg/PointCloud2"
FLOAT64 = "std_msgs/msg/Float64"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
IMU = "sensor_msgs/msg/Imu"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"

DEPTH_ENCODINGS = {"16UC1": np.uint16, "mono16": np.uint16, "32FC1": np.float32}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_CONFIG_HEADER = struct.Struct("<iff")  # compressed_depth_image_transport::ConfigHeader


def stamp_ns(header: Any) -> int:
    """``header.stamp`` as integer nanoseconds."""
    st = header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def _where(topic: str | None, index: int | None) -> str:
    if topic is None:
        return ""
    return f"{topic} message {index}: " if index is not None else f"{topic}: "


def decode_image(msg: Any, topic: str | None = None, index: int | None = None):
    """Depth array of the sensor_msgs/Image ``msg``: ``(depth, encoding)``.

    Returns
    -------
    depth : ndarray, shape (height, width), uint16 or float32
        A read-only view of the message buffer when possible (a copy when the rows are
        padded, big-endian or unaligned).
    encoding : {"16UC1", "32FC1"}

    Raises
    ------
    BagError
        Unsupported encoding or a data size that does not match height x step, naming
        ``topic`` and ``index``.
    """
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        raise BagError(
            f"{_where(topic, index)}unsupported depth encoding {enc!r} "
            "(supported: 16UC1, mono16, 32FC1)"
        )
    dtype = np.dtype(DEPTH_ENCODINGS[enc])
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = msg.data
    nbytes = data.nbytes if isinstance(data, np.ndarray) else len(data)
    if h <= 0 or w <= 0:
        raise BagError(f"{_where(topic, index)}empty image {w} x {h}")
    if step < w * dtype.itemsize:
        raise BagError(
            f"{_where(topic, index)}step {step} is smaller than width {w} x {dtype.itemsize} bytes"
        )
    if nbytes != h * step:
        raise BagError(
            f"{_where(topic, index)}size mismatch: {nbytes} data bytes for a {w} x {h} "
            f"{enc} image with step {step} (expected {h * step})"
        )
    buf = np.frombuffer(data, dtype=np.uint8)
    if step != w * dtype.itemsize:
        buf = np.ascontiguousarray(buf.reshape(h, step)[:, : w * dtype.itemsize])
    order: Literal[">", "<"] = ">" if msg.is_bigendian else "<"
    arr = buf.view(dtype.newbyteorder(order)).reshape(h, w)
    if msg.is_bigendian:
        arr = arr.astype(dtype)
    elif not arr.flags.aligned:
        arr = arr.copy()
    canon = "16UC1" if dtype == np.uint16 else "32FC1"
    return arr, canon


def _decode_png16(payload: bytes, where: str) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(payload)) as im:
            mode = im.mode
            arr = np.array(im)
    except (OSError, UnidentifiedImageError, ValueError) as err:
        raise BagError(f"{where}cannot decode the PNG payload: {err}") from err
    if mode not in ("I;16", "I;16B", "I;16L", "I"):
        raise BagError(f"{where}PNG is {mode}, not a 16-bit depth image")
    if arr.ndim != 2:
        raise BagError(f"{where}PNG depth must be single-channel, got shape {arr.shape}")
    return arr.astype(np.uint16, copy=False)


def decode_compressed_depth(msg: Any, topic: str | None = None, index: int | None = None):
    """Depth array of the sensor_msgs/CompressedImage ``msg``: ``(depth, encoding)``; errors
    name ``topic`` and message ``index``.

    Accepts image_transport's ``compressedDepth`` (12-byte config header + PNG) and a bare
    16-bit PNG.  32FC1 compressedDepth is decoded back to float32 metres (NaN = no reading).

    Raises
    ------
    BagError
        Unsupported format (RVL, JPEG, 8-bit PNG) or a corrupt payload.
    """
    where = _where(topic, index)
    fmt = str(msg.format)
    data = msg.data
    payload = data.tobytes() if isinstance(data, np.ndarray) else bytes(data)
    enc = fmt.split(";")[0].strip() or "16UC1"
    if "rvl" in fmt.lower():
        raise BagError(f"{where}compressedDepth RVL format ({fmt!r}) is not supported; use PNG")
    if payload[:8] == PNG_MAGIC:
        if enc == "32FC1":
            raise BagError(f"{where}a 32FC1 PNG without the compressedDepth header ({fmt!r})")
        return _decode_png16(payload, where), "16UC1"
    if len(payload) >= 20 and payload[12:20] == PNG_MAGIC:
        _, quant_a, quant_b = _CONFIG_HEADER.unpack_from(payload, 0)
        raw = _decode_png16(payload[12:], where)
        if enc in ("16UC1", "mono16"):
            return raw, "16UC1"
        if enc == "32FC1":
            v = raw.astype(np.float32)
            with np.errstate(divide="ignore"):
                depth = np.float32(quant_a) / (v - np.float32(quant_b))
            depth[raw == 0] = np.nan
            return depth.astype(np.float32), "32FC1"
        raise BagError(f"{where}unsupported compressedDepth encoding {enc!r} ({fmt!r})")
    raise BagError(
        f"{where}compressed image format {fmt!r} is not PNG depth "
        "(expected compressedDepth or a 16-bit PNG)"
    )


def encode_compressed_depth(depth: np.ndarray, depth_max_m: float = 10.0,
                            quantization: float = 100.0) -> tuple[str, bytes]:
    """image_transport-style compressedDepth payload of a depth frame: ``(format, data)``.

    uint16 ``depth`` -> PNG of the values; float32 metres -> inverse-depth quantisation as
    compressed_depth_image_transport does (``A = q (q + 1)``, ``B = 1 - A / d_max`` with
    ``q = quantization``, ``d_max = depth_max_m``).
    """
    from PIL import Image

    if depth.dtype == np.uint16:
        header = _CONFIG_HEADER.pack(0, 0.0, 0.0)
        img, fmt = depth, "16UC1; compressedDepth png"
    elif depth.dtype == np.float32:
        quant_a = quantization * (quantization + 1.0)
        quant_b = 1.0 - quant_a / depth_max_m
        header = _CONFIG_HEADER.pack(0, quant_a, quant_b)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.float32(quant_a) / depth + np.float32(quant_b)
        ok = np.isfinite(depth) & (depth > 0) & (depth < depth_max_m)
        img = np.where(ok, np.clip(v + 0.5, 1, 65535), 0).astype(np.uint16)
        fmt = "32FC1; compressedDepth png"
    else:
        raise BagError(f"compressedDepth needs uint16 or float32 depth, got {depth.dtype}")
    out = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(out, format="PNG", compress_level=1)
    return fmt, header + out.getvalue()


def camera_from_info(msg: Any, topic: str | None = None, index: int | None = None) -> CameraModel:
    """CameraModel of the sensor_msgs/CameraInfo ``msg`` (ROS 1 ``K``/``D`` or ROS 2
    ``k``/``d``); errors name ``topic`` and message ``index``."""
    k = getattr(msg, "k", None)
    if k is None:
        k = msg.K
    d = getattr(msg, "d", None)
    if d is None:
        d = msg.D
    k = np.asarray(k, dtype=np.float64)
    if k.size != 9 or not (k[0] > 0 and k[4] > 0):
        raise BagError(
            f"{_where(topic, index)}camera info is not calibrated (K = {k.tolist()})"
        )
    info = {
        "width": int(msg.width),
        "height": int(msg.height),
        "k": k,
        "d": np.asarray(d, dtype=np.float64),
        "distortion_model": str(msg.distortion_model),
    }
    try:
        return CameraModel.from_camera_info(info)
    except ValueError as err:
        raise BagError(f"{_where(topic, index)}bad camera info: {err}") from err


def quaternion_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` of a 3x3 rotation matrix."""
    r = np.asarray(r, dtype=np.float64)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x = 0.25 * s, (r[2, 1] - r[1, 2]) / s
        y, z = (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x = (r[2, 1] - r[1, 2]) / s, 0.25 * s
        y, z = (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s
        y, z = 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s
        y, z = (r[1, 2] + r[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (float(x / n), float(y / n), float(z / n), float(w / n))


class MessageFactory:
    """Builds and serialises messages for ROS ``ros_version`` (1: ROS 1 wire format, 2: CDR).

    Stamps are integer nanoseconds; frames are ``frame_id`` strings.
    """

    def __init__(self, ros_version: int) -> None:
        if ros_version not in (1, 2):
            raise ValueError(f"ros_version must be 1 or 2, got {ros_version}")
        self.ros_version = ros_version
        self.typestore = typestore_for(ros_version)
        t = self.typestore.types
        self._t = t
        self._time = t["builtin_interfaces/msg/Time"]
        self._header = t["std_msgs/msg/Header"]
        self._seq: dict[str, int] = {}

    # ------------------------------------------------------------------ basics
    def serialize(self, msg: Any, msgtype: str) -> bytes:
        """Wire bytes of ``msg`` of type ``msgtype`` (ROS 1 or CDR little-endian)."""
        if self.ros_version == 1:
            return bytes(self.typestore.serialize_ros1(msg, msgtype))
        return bytes(self.typestore.serialize_cdr(msg, msgtype))

    def header(self, stamp: int | None, frame_id: str, seq_key: str | None = None) -> Any:
        """std_msgs/Header at ``stamp`` (ns; None: 0) in ``frame_id``; ROS 1 numbers
        ``seq`` per ``seq_key`` (default: per frame)."""
        s = int(stamp or 0)
        t = self._time(sec=s // 1_000_000_000, nanosec=s % 1_000_000_000)
        if self.ros_version == 1:
            key = seq_key or frame_id
            seq = self._seq.get(key, 0)
            self._seq[key] = seq + 1
            return self._header(seq=seq, stamp=t, frame_id=frame_id)
        return self._header(stamp=t, frame_id=frame_id)

    # ------------------------------------------------------------------ messages
    def laser_scan(self, scan: LaserScan, stamp: int | None = None) -> Any:
        """sensor_msgs/LaserScan of ``scan``, stamped ``stamp`` (ns; None: the scan's)."""
        return self._t[LASER_SCAN](
            header=self.header(scan.stamp if stamp is None else stamp, scan.frame_id, "scan"),
            angle_min=float(scan.angle_min),
            angle_max=float(scan.angle_max),
            angle_increment=float(scan.angle_increment),
            time_increment=float(scan.time_increment),
            scan_time=float(scan.scan_time),
            range_min=float(scan.range_min),
            range_max=float(scan.range_max),
            ranges=np.ascontiguousarray(scan.ranges, dtype=np.float32),
            intensities=np.ascontiguousarray(scan.intensities, dtype=np.float32),
        )

    def float64(self, value: float) -> Any:
        """std_msgs/Float64 holding ``value``."""
        return self._t[FLOAT64](data=float(value))

    def image(self, array: np.ndarray, encoding: str, stamp: int | None, frame_id: str) -> Any:
        """sensor_msgs/Image of ``array``: 2-D depth or (H, W, 3) uint8 ``rgb8``, with
        ``encoding``, ``stamp`` (ns) and ``frame_id`` in its header."""
        a = np.ascontiguousarray(array)
        h, w = a.shape[:2]
        step = a.strides[0]
        return self._t[IMAGE](
            header=self.header(stamp, frame_id, "image:" + encoding),
            height=h, width=w, encoding=encoding, is_bigendian=0, step=step,
            data=a.reshape(-1).view(np.uint8),
        )

    def compressed_image(self, fmt: str, data: bytes, stamp: int | None, frame_id: str) -> Any:
        """sensor_msgs/CompressedImage: ``format`` ``fmt``, payload ``data``, ``stamp`` (ns)
        and ``frame_id`` in its header."""
        return self._t[COMPRESSED_IMAGE](
            header=self.header(stamp, frame_id, "compressed"), format=fmt,
            data=np.frombuffer(data, dtype=np.uint8),
        )

    def camera_info(self, camera: CameraModel, stamp: int | None, frame_id: str) -> Any:
        """sensor_msgs/CameraInfo of ``camera`` at ``stamp`` (ns) in ``frame_id``."""
        info = camera.to_camera_info()
        cls = self._t[CAMERA_INFO]
        roi = self._t["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        arrays = {
            "d": np.asarray(info["d"], np.float64), "k": np.asarray(info["k"], np.float64),
            "r": np.asarray(info["r"], np.float64), "p": np.asarray(info["p"], np.float64),
        }
        if self.ros_version == 1:
            arrays = {k.upper(): v for k, v in arrays.items()}
        return cls(
            header=self.header(stamp, frame_id, "camera_info"), height=camera.height,
            width=camera.width, distortion_model=camera.distortion_model, binning_x=0,
            binning_y=0, roi=roi, **arrays,
        )

    def point_cloud_xyz(self, points: np.ndarray, stamp: int | None, frame_id: str) -> Any:
        """Unorganised sensor_msgs/PointCloud2 of ``points`` (N, 3), float32 x, y, z fields, at
        ``stamp`` (ns) in ``frame_id``."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        pf = self._t["sensor_msgs/msg/PointField"]
        fields = [pf(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
        return self._t[POINT_CLOUD2](
            header=self.header(stamp, frame_id, "cloud"), height=1, width=len(pts),
            fields=fields, is_bigendian=False, point_step=12, row_step=12 * len(pts),
            data=pts.reshape(-1).view(np.uint8), is_dense=True,
        )

    def _vec3(self, v) -> Any:
        return self._t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def _quat(self, q) -> Any:
        return self._t["geometry_msgs/msg/Quaternion"](
            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
        )

    def transform(self, parent: str, child: str, translation, quaternion,
                  stamp: int | None) -> Any:
        """geometry_msgs/TransformStamped: ``child`` expressed in ``parent`` by ``translation``
        (m) and ``quaternion`` (x, y, z, w), at ``stamp`` (ns)."""
        tr = self._t["geometry_msgs/msg/Transform"](
            translation=self._vec3(translation), rotation=self._quat(quaternion)
        )
        return self._t["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp, parent, "tf:" + child), child_frame_id=child, transform=tr
        )

    def tf_message(self, transforms: list[Any]) -> Any:
        """tf2_msgs/TFMessage of the TransformStamped ``transforms``."""
        return self._t[TF_MESSAGE](transforms=list(transforms))

    def _pose(self, xyz, quat) -> Any:
        p = self._t["geometry_msgs/msg/Point"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))
        return self._t["geometry_msgs/msg/Pose"](position=p, orientation=self._quat(quat))

    def pose_stamped(self, xyz, quat, stamp: int | None, frame_id: str) -> Any:
        """geometry_msgs/PoseStamped: position ``xyz`` (m), orientation ``quat`` (x, y, z, w)
        in ``frame_id`` at ``stamp`` (ns)."""
        return self._t[POSE_STAMPED](header=self.header(stamp, frame_id, "pose"),
                                     pose=self._pose(xyz, quat))

    def odometry(self, xyz, quat, lin_vel, ang_vel, stamp: int | None, frame_id: str,
                 child_frame_id: str, pose_cov=None, twist_cov=None) -> Any:
        """nav_msgs/Odometry of ``child_frame_id`` in ``frame_id`` at ``stamp`` (ns).

        Parameters
        ----------
        xyz, quat : sequence of float
            Position (m) and orientation (x, y, z, w) in ``frame_id``.
        lin_vel, ang_vel : sequence of float
            Twist in ``child_frame_id`` (m/s, rad/s; 3 components each).
        stamp : int or None
            Stamp, ns.
        frame_id, child_frame_id : str
            The odometry frame and the base frame.
        pose_cov, twist_cov : array_like of 36, optional
            Row-major 6x6 covariances (default zeros).
        """
        pc = np.zeros(36) if pose_cov is None else np.asarray(pose_cov, np.float64).ravel()
        tc = np.zeros(36) if twist_cov is None else np.asarray(twist_cov, np.float64).ravel()
        pwc = self._t["geometry_msgs/msg/PoseWithCovariance"](pose=self._pose(xyz, quat),
                                                              covariance=pc)
        tw = self._t["geometry_msgs/msg/Twist"](linear=self._vec3(lin_vel),
                                                angular=self._vec3(ang_vel))
        twc = self._t["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=tc)
        return self._t[ODOMETRY](header=self.header(stamp, frame_id, "odom"),
                                 child_frame_id=child_frame_id, pose=pwc, twist=twc)

    def imu(self, quat, ang_vel, lin_acc, stamp: int | None, frame_id: str,
            orientation_known: bool = True) -> Any:
        """sensor_msgs/Imu in ``frame_id`` at ``stamp`` (ns).

        Parameters
        ----------
        quat : sequence of float
            Orientation (x, y, z, w).
        ang_vel, lin_acc : sequence of float
            Angular velocity (rad/s) and linear acceleration (m/s^2), 3 components each.
        stamp : int or None
            Stamp, ns.
        frame_id : str
            The IMU frame.
        orientation_known : bool
            False: orientation covariance[0] = -1 (REP 145: no orientation).
        """
        oc = np.zeros(9)
        if not orientation_known:
            oc[0] = -1.0  # REP 145: orientation not provided
        return self._t[IMU](
            header=self.header(stamp, frame_id, "imu"), orientation=self._quat(quat),
            orientation_covariance=oc, angular_velocity=self._vec3(ang_vel),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=self._vec3(lin_acc),
            linear_acceleration_covariance=np.zeros(9),
        )
