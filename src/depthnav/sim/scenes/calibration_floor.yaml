# Open floor for floor calibration: mostly free floor in front of the camera, some clutter
# at the sides and a table top (a second flat surface a wide tolerance may lock onto).
name: calibration_floor
description: >-
  Open 12 x 10 m floor, boxes and a bin at the sides, a table top 2.5 m ahead-left,
  walls far away.
bounds: [-2.1, -5.1, 10.1, 5.1]
start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
objects:
  - {kind: room, name: walls, min: [-2.0, -5.0], max: [10.0, 5.0], thickness: 0.1, height: 2.5}
  - {kind: table, name: table, center: [2.8, 1.3], size: [1.0, 0.7], height: 0.74}
  - {kind: box, name: box_right, center: [2.2, -1.6], size: [0.5, 0.5, 0.35], yaw_deg: 30}
  - {kind: box, name: box_far, center: [5.0, -0.6], size: [0.6, 0.4, 0.8], yaw_deg: -10}
  - {kind: cylinder, name: bin, center: [1.6, 1.9], radius: 0.15, height: 0.4}
  - {kind: box, name: crate, center: [4.2, 2.4], size: [0.4, 0.6, 0.3]}
