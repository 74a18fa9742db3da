# The thesis' obstacle-detection room (fig. 6.9-6.11): a table and a desk whose tops lie
# above the plane of a laser at 0.25 m, chairs with thin legs, a box off to the left in the
# lower image, a waste bin, a wall shelf (an overhang) and walls.  The robot starts at the
# origin looking along +x; the table top is 1.6 m ahead.
name: table_room
description: >-
  Room 6.5 x 5 m: a table (top 0.75 m) and a desk (top 0.73 m) above the laser plane,
  two chairs, a low box, a waste bin and a wall shelf from 0.5 m up.
bounds: [-1.6, -2.6, 5.1, 2.6]
start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
objects:
  - {kind: room, name: walls, min: [-1.5, -2.5], max: [5.0, 2.5], thickness: 0.1, height: 2.5}
  - {kind: table, name: table, center: [2.0, 0.3], size: [0.8, 1.2], height: 0.75,
     top_thickness: 0.04, leg_size: 0.05}
  - {kind: desk, name: desk, center: [3.0, -0.95], size: [0.7, 1.4], height: 0.73,
     yaw_deg: 180}
  - {kind: chair, name: chair, center: [2.35, -0.95], yaw_deg: 0, seat_height: 0.45,
     back_height: 0.9}
  - {kind: chair, name: chair2, center: [2.0, 1.25], yaw_deg: -90, seat_height: 0.45,
     back_height: 0.9}
  - {kind: box, name: box, center: [1.3, 0.6], size: [0.3, 0.3, 0.3], yaw_deg: 0}
  - {kind: cylinder, name: bin, center: [4.3, 1.9], radius: 0.15, height: 0.35}
  - {kind: shelf, name: shelf, center: [3.3, -2.3], size: [1.0, 0.3], z: 0.5, height: 1.6,
     boards: [0.52, 1.0, 1.6]}
