# Four-wheel skid-steer platform (thesis ch. 5 / 7: under 35 x 35 cm, about 50 cm tall,
# Kinect at 45 cm, no laser): navigation on the converted depth scan alone.  The thesis lists
# only ReMeDi's files; these values scale them to the small platform (slower turns are kept
# because a skid-steer base slips whenever it turns).
base_local_planner: "dwa_local_planner/DWAPlannerROS"
base_global_planner: "global_planner/GlobalPlanner"
controller_frequency: 10.0
planner_frequency: 1.0
planner_patience: 3.0
controller_patience: 4.0
conservative_reset_dist: 2.0
recovery_behavior_enabled: true
clearing_rotation_allowed: true

DWAPlannerROS:
  acc_lim_x: 0.3
  acc_lim_theta: 1.0
  max_vel_x: 0.3
  min_vel_x: 0.05
  max_vel_trans: 0.3
  min_vel_trans: 0.05
  max_vel_theta: 0.8
  min_vel_theta: 0.3
  sim_time: 1.5
  sim_granularity: 0.025
  vx_samples: 3
  vth_samples: 20
  path_distance_bias: 32.0
  goal_distance_bias: 20.0
  occdist_scale: 0.02
  forward_point_distance: 0.2
  stop_time_buffer: 0.2
  oscillation_reset_dist: 0.05
  scaling_speed: 0.3
  max_scaling_factor: 0.2
  xy_goal_tolerance: 0.15
  yaw_goal_tolerance: 0.2
  trans_stopped_vel: 0.01
  theta_stopped_vel: 0.01

GlobalPlanner:
  use_quadratic: true
  use_dijkstra: true
  use_grid_path: false
  allow_unknown: true
  lethal_cost: 253
  neutral_cost: 50
  cost_factor: 3.0

costmap_common:
  obstacle_range: 2.5
  raytrace_range: 3.0
  footprint: [[0.18, 0.18], [0.18, -0.18], [-0.18, -0.18], [-0.18, 0.18]]
  inflation_radius: 0.4
  obstacles:
    observation_sources: kinect_scan
    kinect_scan: {sensor_frame: camera_link, data_type: LaserScan, topic: scan2,
                  marking: true, clearing: true, inf_is_valid: true}

global_costmap:
  global_frame: map
  robot_base_frame: base_link
  update_frequency: 5.0
  plugins:
    - {name: static_map, type: "costmap_2d::StaticLayer"}
    - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: inflater, type: "costmap_2d::InflationLayer"}

local_costmap:
  global_frame: odom
  robot_base_frame: base_link
  update_frequency: 5.0
  rolling_window: true
  width: 4.0
  height: 4.0
  resolution: 0.05
  plugins:
    - {name: obstacles, type: "costmap_2d::ObstacleLayer"}
    - {name: inflater, type: "costmap_2d::InflationLayer"}
