"""Applications: compositions of io, perception, sim, nav and viz over time.

* :mod:`depthnav.apps.convert` - depth source (bag, folder, sim run) -> LaserScan bag;
* :mod:`depthnav.apps.sim_bag` - simulator / navigate run folder -> ROS bag;
* :mod:`depthnav.apps.navigation` - the simulated navigation run loop (``navigate``);
* :mod:`depthnav.apps.experiment` - the thesis' repeated navigation experiments;
* :mod:`depthnav.apps.mapping` - bag / run folder -> SLAM -> map and trajectory;
* :mod:`depthnav.apps.localize` - bag -> odometry / Madgwick / EKF / UKF / AMCL trajectory;
* :mod:`depthnav.apps.localization_experiment` - the thesis' localization comparison.

Import the modules directly; this package imports nothing on its own.
"""
