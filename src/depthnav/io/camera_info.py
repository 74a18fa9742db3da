"""Reading and writing camera info YAML files (camera_calibration / CameraInfo layouts)."""

from __future__ import annotations

from pathlib import Path

import yaml

from depthnav.core.errors import InputError
from depthnav.geometry.camera import CameraModel
from depthnav.io.atomic import atomic_write_text

__all__ = ["load_camera_info_yaml", "save_camera_info_yaml"]


def load_camera_info_yaml(path: str | Path) -> CameraModel:
    """Load a camera_calibration YAML (``camera_matrix.data`` ...) or a CameraInfo dump."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise InputError(f"camera info file not found: {p}") from None
    except OSError as err:
        raise InputError(f"cannot read camera info {p}: {err.strerror}") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise InputError(f"camera info {p} is not valid YAML: {err}") from err
    if not isinstance(data, dict):
        raise InputError(f"camera info {p} must be a YAML mapping")
    try:
        return CameraModel.from_camera_info(data)
    except (InputError, ValueError) as err:
        raise InputError(f"camera info {p}: {err}") from err


def save_camera_info_yaml(
    camera: CameraModel, path: str | Path, camera_name: str = "depth"
) -> None:
    """Write a camera_calibration-style YAML that :func:`load_camera_info_yaml` reads back."""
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
