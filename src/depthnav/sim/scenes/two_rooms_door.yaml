# Two rooms joined by a 0.9 m door (thesis fig. 6.12: passing a door with a large
# inflation radius).  The robot starts in the west room facing the door.
name: two_rooms_door
description: >-
  Two 4 x 4 m rooms joined by a 0.9 m doorway in the middle of the shared wall; a table
  and a shelf in the west room, a desk with a chair and a box in the east room.
bounds: [-0.2, -0.2, 8.2, 4.2]
start: {x: 1.0, y: 2.0, yaw_deg: 0.0}
objects:
  - {kind: room, name: walls, min: [0.0, 0.0], max: [8.0, 4.0], thickness: 0.1, height: 2.5}
  - {kind: doorway, name: door, from: [4.0, 0.0], to: [4.0, 4.0], thickness: 0.12,
     height: 2.5, door_at: 2.0, door_width: 0.9, door_height: 2.0}
  - {kind: table, name: table, center: [2.0, 3.2], size: [1.2, 0.8], height: 0.75}
  - {kind: shelf, name: shelf, center: [1.5, 0.25], size: [1.0, 0.35], height: 1.8}
  - {kind: desk, name: desk, center: [6.5, 3.55], size: [0.7, 1.4], height: 0.73,
     yaw_deg: -90}
  - {kind: chair, name: chair, center: [6.5, 2.9], yaw_deg: 90}
  - {kind: box, name: box, center: [6.8, 0.8], size: [0.5, 0.4, 0.45], yaw_deg: 15}
