"""``depthnav node NAME --ros1|--ros2 [ROS arguments]``: run a live ROS node.

Drop-in nodes for laserscan_kinect / depthimage_to_laserscan (``scan``), depth_sensor_pose
(``calibrate``) and cliff_detector (``cliff``); see docs/ros-nodes.md.  Everything after
``--ros1`` / ``--ros2`` is handed to the middleware unchanged (ROS 1: ``name:=/remapped``,
``_param:=value``, ``__name:=...``; ROS 2: ``--ros-args -r ... -p ... --params-file F``).
rospy / rclpy are imported only when the node starts.
"""

from __future__ import annotations

import argparse

from depthnav.core.errors import InputError

__all__ = ["NODE_NAMES", "register", "run", "run_node"]

NODE_NAMES = ("scan", "calibrate", "cliff")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``depthnav node`` subcommand, with its options and :func:`run` as its handler,
    to ``sub`` (the subparsers of the ``depthnav`` parser)."""
    p = sub.add_parser(
        "node",
        help="run a live ROS 1 / ROS 2 node (scan, calibrate, cliff)",
        description="Live ROS nodes with the topics and parameter names of laserscan_kinect, "
        "depthimage_to_laserscan, depth_sensor_pose and cliff_detector. Arguments after "
        "--ros1 / --ros2 go to rospy / rclpy as they are.",
        epilog="examples:\n"
        "  depthnav node scan --ros1 image:=/camera/depth/image_raw _sensor_tilt_angle:=30\n"
        "  depthnav node scan --ros2 --ros-args -r image:=/camera/depth/image_raw "
        "-p sensor_tilt_angle:=30.0\n"
        "  depthnav node scan --profile depthimage_to_laserscan --ros2 --ros-args "
        "--params-file d2l.yaml\n"
        "  python -m depthnav.ros calibrate --ros1 image:=/camera/depth/image_raw",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", choices=NODE_NAMES, help="which node")
    p.add_argument("--profile", default="laserscan_kinect",
                   choices=("laserscan_kinect", "depthimage_to_laserscan"),
                   help="scan node: whose defaults and input topic names (default "
                   "laserscan_kinect: image + camera_info; depthimage_to_laserscan: depth + "
                   "depth_camera_info)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--ros1", dest="ros1_args", nargs=argparse.REMAINDER, metavar="ARG",
                   help="run on ROS 1 (rospy); the rest of the line are ROS 1 arguments")
    g.add_argument("--ros2", dest="ros2_args", nargs=argparse.REMAINDER, metavar="ARG",
                   help="run on ROS 2 (rclpy); the rest of the line are ROS 2 arguments")
    p.set_defaults(func=run)


def run_node(name: str, ros: int, ros_args: list[str],
             profile: str = "laserscan_kinect") -> int:
    """Start node ``name`` on ROS ``ros`` (1 or 2) with the middleware's arguments.

    Parameters
    ----------
    name : str
        The node: one of :data:`NODE_NAMES` (``scan``, ``calibrate``, ``cliff``).
    ros : int
        1: rospy, 2: rclpy (imported only now).
    ros_args : list of str
        The middleware's arguments, as given (ROS 1 remaps and ``_param:=value``; ROS 2
        ``--ros-args ...``).
    profile : str
        Scan node: whose defaults and input topic names, ``"laserscan_kinect"`` or
        ``"depthimage_to_laserscan"``.

    Returns
    -------
    int
        The node's exit status.

    Raises
    ------
    InputError
        For an unknown ``name``.
    """
    if name not in NODE_NAMES:
        raise InputError(f"node must be one of {', '.join(NODE_NAMES)}, got {name!r}")
    if ros == 1:
        from depthnav.ros import ros1  # imports rospy lazily

        return ros1.run(name, ros_args, profile)
    from depthnav.ros import ros2  # imports rclpy lazily

    return ros2.run(name, ros_args, profile)


def run(args: argparse.Namespace) -> int:
    """Start the node of the parsed options ``args`` on ROS 1 or ROS 2 (:func:`run_node`);
    returns its exit status."""
    if args.ros1_args is not None:
        return run_node(args.name, 1, list(args.ros1_args), args.profile)
    return run_node(args.name, 2, list(args.ros2_args), args.profile)
