"""Applications: compositions of io, perception, sim, nav and viz over time.

* :mod:`depthnav.apps.convert` - depth source (bag, folder, sim run) -> LaserScan bag;
* :mod:`depthnav.apps.sim_bag` - simulator / navigate run folder -> ROS bag;
* :mod:`depthnav.apps.navigation` - the simulated navigation run loop (``navigate``);
* :mod:`depthnav.apps.experiment` - the thesis' repeated navigation experiments.

Import the modules directly; this package imports nothing on its own.
"""
