# ReMeDi navigation configuration with the Kinect's scan in its own obstacle layer: the thesis'
# appendix C (listings C.3-C.8) with one change.  In the thesis' single obstacle layer the laser
# (at 0.25 m) clears, along every ray that passes under a table, the table top the Kinect marked;
# as soon as the camera looks away the top disappears from the costmaps and the plan flips back
# under the table.  Two layers (as Nav2 recommends for sensors at different heights) keep each
# sensor's marks until that sensor itself sees the cell free.  Layout of the move_base tree.  `costmap_common` is loaded into both costmaps, as the
# launch file loads costmap_common_params.yaml twice (ns global_costmap and local_costmap).
# Frames are depthnav's simulated ones (the thesis: map_planner / wheels_odom / wheels_base_link).

# Listing C.5 - move_base
base_local_planner: "dwa_local_planner/DWAPlannerROS"
base_global_planner: "global_planner/GlobalPlanner"
controller_frequency: 8.0
planner_patience: 3.0
controller_patience: 4.0
conservative_reset_dist: 2.5
recovery_behavior_enabled: true
clearing_rotation_allowed: true
planner_frequency: 1.0
# clear_costmap_recovery resets only the layers named here (ROS' default: [obstacles]); the
# Kinect has its own layer in this preset, so both are named
conservative_reset: {layer_names: [obstacles, kinect_obstacles]}
aggressive_reset: {layer_names: [obstacles, kinect_obstacles]}

# Listing C.3 - local planner (Dynamic Window Approach)
DWAPlannerROS:
  # Robot configuration parameters
  acc_lim_th: 0.4
  acc_lim_x: 0.1
  acc_lim_y: 0.1
  max_vel_x: 0.25
  min_vel_x: 0.05
  max_vel_y: 0.1
  min_vel_y: -0.1
  max_trans_vel: 0.25
  min_trans_vel: 0.1
  max_rot_vel: 0.5
  min_rot_vel: 0.2
  # Forward simulation parameters
  sim_time: 1.7
  sim_granularity: 0.025
  sim_period: 0.1
  goal_distance_bias: 20.0
  path_distance_bias: 40.0
  occdist_scale: 0.01
  stop_time_buffer: 0.2
  oscillation_reset_dist: 0.05
  forward_point_distance: 0.325
  scaling_speed: 0.25
  max_scaling_factor: 0.2
  vx_samples: 3
  vy_samples: 10
  vtheta_samples: 20
  # Goal tolerance parameters
  xy_goal_tolerance: 0.2
  yaw_goal_tolerance: 0.17
  rot_stopped_vel: 0.01
  trans_stopped_vel: 0.01

# Listing C.4 - global planner
GlobalPlanner:
  old_navfn_behavior: false
  use_quadratic: true
  use_dijkstra: true
  use_grid_path: false
  allow_unknown: true
  planner_window_x: 0.0
  planner_window_y: 0.0
  default_tolerance: 0.0
  publish_scale: 100
  planner_costmap_publish_frequency: 0.0
  lethal_cost: 253
  neutral_cost: 50
  cost_factor: 3.0
  publish_potential: false

# Listing C.6 - common costmap configuration
costmap_common:
  obstacle_range: 2.5
  raytrace_range: 3.0
  footprint: [[0.28, 0.28], [0.28, -0.28], [-0.28, -0.28], [-0.28, 0.28]]
  robot_radius: 0.5
  inflation_radius: 0.8
  obstacles:
    observation_sources: laser_scan_sensor
    laser_scan_sensor: {sensor_frame: laser, data_type: LaserScan, topic: scan,
                        marking: true, clearing: true, inf_is_valid: true}
  kinect_obstacles:
    observation_sources: kinect_scan
    kinect_scan: {sensor_frame: camera_link, data_type: LaserScan, topic: scan2,
                  marking: true, clearing: true, inf_is_valid: true}

# Listing C.7 - global costmap
global_costmap:
  global_frame: map
  robot_base_frame: base_link
  update_frequency: 5.0
  static_map: true
  map_type: costmap
  plugins:
    - {name: static_map, type: "costmap_2d::StaticLayer"}
    - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: kinect_obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: inflater, type: "costmap_2d::InflationLayer"}

# Listing C.8 - local costmap
local_costmap:
  global_frame: odom
  robot_base_frame: base_link
  update_frequency: 4.0
  publish_frequency: 2.0
  static_map: false
  map_type: costmap
  rolling_window: true
  width: 6.0
  height: 6.0
  resolution: 0.05
  plugins:
    - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: kinect_obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: inflater, type: "costmap_2d::InflationLayer"}
