# Stairs going down: the floor ends 3 m ahead of the robot in five 17 cm steps.  A laser sees
# nothing of it; a tilted depth camera sees the floor drop away (negative obstacle).
name: stairs_down
description: >-
  Open 9 x 6 m floor with a 1.2 m wide staircase of five steps going down 3 m ahead of
  the start, a box beside it.
bounds: [-1.1, -3.1, 8.1, 3.1]
start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
objects:
  - {kind: room, name: walls, min: [-1.0, -3.0], max: [8.0, 3.0], thickness: 0.1, height: 2.5}
  - {kind: stairs_down, name: stairs, center: [3.0, 0.0], width: 1.2, steps: 5, rise: 0.17,
     run: 0.28, landing: 1.0}
  - {kind: box, name: box, center: [3.0, -1.3], size: [0.4, 0.4, 0.5]}
