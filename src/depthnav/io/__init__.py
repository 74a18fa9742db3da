"""File and message I/O: depth images, camera info, parameter files, scans, maps, ROS bags.

Only this layer (and the CLI) touches the file system or third-party formats.
"""
