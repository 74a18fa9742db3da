"""Reading and writing camera info YAML files (camera_calibration / CameraInfo layouts)."""

from __future__ import annotations

import logging
from pathlib import Path

import yaml

from depthnav.core.errors import InputError
from depthnav.geometry.camera import CameraModel
from depthnav.io.atomic import atomic_write_text
from depthnav.io.textfile import closest_key, load_yaml_file

log = logging.getLogger(__name__)

__all__ = [
    "EXAMPLE_CAMERAS",
    "example_camera_info_path",
    "load_camera_info_yaml",
    "save_camera_info_yaml",
]

#: camera_info YAML files shipped with depthnav (``depthnav/data/cameras/NAME.yaml``)
EXAMPLE_CAMERAS = ("kinect_v1", "xtion_pro", "realsense_d435")


#: keys of camera_calibration's YAML and of a (ROS 1 / ROS 2) CameraInfo message dump
KNOWN_KEYS = (
    "image_width", "image_height", "camera_name", "camera_matrix", "distortion_model",
    "distortion_coefficients", "rectification_matrix", "projection_matrix",
    "header", "height", "width", "d", "k", "r", "p", "D", "K", "R", "P",
    "binning_x", "binning_y", "roi",
)


def example_camera_info_path(name: str) -> Path:
    """Path of a shipped example camera_info YAML (640 x 480): one of :data:`EXAMPLE_CAMERAS`."""
    if name not in EXAMPLE_CAMERAS:
        raise InputError(f"no example camera {name!r}{closest_key(name, EXAMPLE_CAMERAS)}; "
                         f"shipped: {', '.join(EXAMPLE_CAMERAS)}")
    return Path(__file__).resolve().parents[1] / "data" / "cameras" / f"{name}.yaml"


def load_camera_info_yaml(path: str | Path) -> CameraModel:
    """Load a camera_calibration YAML (``camera_matrix.data`` ...) or a CameraInfo dump.

    A ``rostopic echo`` / ``ros2 topic echo`` dump (with its ``---`` separators) is read
    from its first message. Unknown keys are logged as warnings naming the file, the key and
    the closest known key (a typo such as ``distortion_coeficients`` would otherwise turn
    undistortion off); impossible values raise InputError naming the file.
    """
    p = Path(path)
    data = load_yaml_file(p, "camera info", multi_document=True)
    if not isinstance(data, dict):
        raise InputError(f"camera info {p} must be a YAML mapping (camera_calibration's "
                         "layout or a CameraInfo message)")
    for key in data:
        if str(key) not in KNOWN_KEYS:
            log.warning("camera info %s: unknown key %r ignored%s", p, key,
                        closest_key(str(key), KNOWN_KEYS))
    try:
        return CameraModel.from_camera_info(data)
    except (InputError, ValueError) as err:
        raise InputError(f"camera info {p}: {err}") from None


def save_camera_info_yaml(
    camera: CameraModel, path: str | Path, camera_name: str = "depth"
) -> None:
    """Write ``camera`` to ``path`` as a camera_calibration-style YAML (``camera_name``) that
    :func:`load_camera_info_yaml` reads back."""
    info = camera.to_camera_info()
    doc = {
        "image_width": camera.width,
        "image_height": camera.height,
        "camera_name": camera_name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": info["k"]},
        "distortion_model": camera.distortion_model,
        "distortion_coefficients": {"rows": 1, "cols": len(info["d"]), "data": info["d"]},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": info["r"]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": info["p"]},
    }
    atomic_write_text(path, yaml.safe_dump(doc, sort_keys=False))
