"""Live ROS 1 / ROS 2 nodes (the top layer under the CLI).

:mod:`.params` (the peers' parameter tables), :mod:`.nodes` (middleware-free node logic)
and the thin adapters :mod:`.ros1` (rospy) and :mod:`.ros2` (rclpy), which alone import
the middleware, lazily.  Nothing else in depthnav imports this package.
"""
