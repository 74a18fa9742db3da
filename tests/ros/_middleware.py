"""Starting real ROS 1 / ROS 2 processes for the node tests (loopback only, time-bounded)."""

from __future__ import annotations

import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from depthnav.geometry.camera import CameraModel

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
DEBIAN_PY = "/usr/bin/python3"

#: a small camera keeps the tests quick (the node code does not depend on the size)
CAMERA = CameraModel(160, 120, 143.0, 143.0, 79.5, 59.5)
CAMERA_KW = dict(width=160, height=120, fx=143.0, fy=143.0, cx=79.5, cy=59.5)


def wall_frames(distances_m) -> np.ndarray:
    """16UC1 frames (mm) of a flat wall facing a level camera at each distance."""
    return np.stack([np.full((CAMERA.height, CAMERA.width), round(d * 1000), np.uint16)
                     for d in distances_m])


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def ros2_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOCALHOST_ONLY="1", RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
               PYTHONUNBUFFERED="1")
    return env


def random_domain() -> int:
    return random.SystemRandom().randint(1, 100)


def require_rclpy() -> None:
    try:
        import rclpy  # noqa: F401
        import sensor_msgs.msg  # noqa: F401
    except Exception as err:  # ImportError, or a wheel whose shared libraries do not load
        pytest.skip(f"ROS 2 rclpy wheels not installed ({err}); .ci/run installs "
                    "ros-jazzy-rclpy[fastrtps] where PyPI has them")


def ros1_python() -> str:
    """Interpreter that has both depthnav and Debian's rospy (.venv-ros1, see .ci/run)."""
    cand = os.environ.get("DEPTHNAV_ROS1_PYTHON") or str(REPO / ".venv-ros1" / "bin" / "python")
    if not Path(cand).exists():
        pytest.skip(f"no ROS 1 interpreter at {cand} (.ci/run makes .venv-ros1 with "
                    "--system-site-packages over Debian's python3-rospy)")
    out = subprocess.run([cand, "-c", "import rospy, sensor_msgs.msg, depthnav"],
                         capture_output=True, text=True, timeout=60)
    if out.returncode != 0:
        pytest.skip(f"{cand} cannot import rospy + depthnav: {out.stderr.strip()[-200:]}")
    if shutil.which("rosmaster") is None:
        pytest.skip("rosmaster not installed (Debian ros-core)")
    return cand


def debian_rosbag() -> str:
    if not Path(DEBIAN_PY).exists():
        pytest.skip("no /usr/bin/python3")
    out = subprocess.run([DEBIAN_PY, "-c", "import rosbag, roslz4"], capture_output=True,
                         text=True, timeout=60)
    if out.returncode != 0:
        pytest.skip("Debian's python3-rosbag is not installed (apt-get install "
                    f"python3-rosbag): {out.stderr.strip()[-200:]}")
    return DEBIAN_PY


class Proc:
    """A subprocess in its own process group, stopped with SIGINT then SIGKILL."""

    def __init__(self, args: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        self._fh = open(log, "wb")
        self.p = subprocess.Popen(args, env=env, stdout=self._fh, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, start_new_session=True,
                                  cwd=str(REPO))

    def stop(self, timeout: float = 10.0) -> int:
        if self.p.poll() is None:
            os.killpg(self.p.pid, signal.SIGINT)
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.p.pid, signal.SIGKILL)
                self.p.wait(5)
        self._fh.close()
        return int(self.p.returncode)

    def text(self) -> str:
        if not self._fh.closed:
            self._fh.flush()
        return self.log.read_text(errors="replace")


def run_peer(args: list[str], env: dict[str, str], timeout: float, log: Path) -> None:
    try:
        out = subprocess.run(args, env=env, capture_output=True, text=True, timeout=timeout,
                             cwd=str(REPO), stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as err:
        raise AssertionError(f"test peer timed out after {timeout} s; node log:\n"
                             f"{log.read_text(errors='replace')[-3000:]}") from err
    assert out.returncode == 0, (f"peer failed:\n{out.stderr[-3000:]}\nnode log:\n"
                                 f"{log.read_text(errors='replace')[-3000:]}")


def wait_until(pred, timeout: float, step: float = 0.1) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return False


PY = sys.executable
