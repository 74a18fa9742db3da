"""``python -m depthnav.ros NAME --ros1|--ros2 [ROS arguments]`` (as ``depthnav node``)."""

from __future__ import annotations

import sys

from depthnav.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["node", *sys.argv[1:]]))
