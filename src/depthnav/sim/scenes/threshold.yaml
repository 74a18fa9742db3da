# A doorway with a 2 cm threshold (passable) and, beyond it, a 6 cm cable bridge (not
# passable for ReMeDi): low obstacles under any laser plane.
name: threshold
description: >-
  8 x 3 m corridor split by a doorway with a 2 cm threshold; a 6 cm cable bridge 2 m past it.
bounds: [-0.2, -1.7, 8.2, 1.7]
start: {x: 1.0, y: 0.0, yaw_deg: 0.0}
objects:
  - {kind: room, name: walls, min: [0.0, -1.6], max: [8.0, 1.6], thickness: 0.1, height: 2.5}
  - {kind: doorway, name: door, from: [3.0, -1.6], to: [3.0, 1.6], thickness: 0.12,
     door_at: 1.6, door_width: 1.0, door_height: 2.0}
  - {kind: threshold, name: threshold, center: [3.0, 0.0], size: [0.14, 1.0], height: 0.02}
  - {kind: threshold, name: cable_bridge, center: [5.0, 0.0], size: [0.25, 2.6], height: 0.06}
