# ASUS Xtion / Xtion Pro Live depth camera, 640 x 480 (the openni2 driver's default intrinsics)
# camera_calibration layout, as depthnav scan --camera-info and ROS camera_info_manager read it.
# Typical values: each unit differs a little; best use what your driver publishes, e.g.
#   rostopic echo -n 1 /camera/depth/camera_info > cam.yaml      (ROS 1)
#   ros2 topic echo --once /camera/depth/camera_info > cam.yaml  (ROS 2)
image_width: 640
image_height: 480
camera_name: xtion_pro
camera_matrix:
  rows: 3
  cols: 3
  data: [570.3422, 0.0, 319.5, 0.0, 570.3422, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [570.3422, 0.0, 319.5, 0.0, 0.0, 570.3422, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
