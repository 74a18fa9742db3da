# A hospital ward (thesis fig. 6.13): a corridor with a training room and an examination
# room (with a bed) north of it, each entered through a door.  Start: west end of the corridor.
name: hospital
description: >-
  14 m corridor (2.2 m wide); a training room (mat, bars, stools) and an examination room
  (hospital bed, chair, cabinet) north of it through 1.1 m doors.
bounds: [-0.2, -0.2, 14.2, 7.2]
start: {x: 1.0, y: 1.1, yaw_deg: 0.0}
objects:
  - {kind: room, name: walls, min: [0.0, 0.0], max: [14.0, 7.0], thickness: 0.15, height: 2.8}
  - {kind: doorway, name: training_door, from: [0.0, 2.2], to: [6.0, 2.2], thickness: 0.12,
     height: 2.8, door_at: 3.0, door_width: 1.1, door_height: 2.1}
  - {kind: doorway, name: exam_door, from: [6.0, 2.2], to: [12.0, 2.2], thickness: 0.12,
     height: 2.8, door_at: 3.0, door_width: 1.1, door_height: 2.1}
  - {kind: wall, name: wall_rooms, from: [6.0, 2.2], to: [6.0, 7.0], thickness: 0.12,
     height: 2.8}
  - {kind: wall, name: wall_storage, from: [12.0, 2.2], to: [12.0, 7.0], thickness: 0.12,
     height: 2.8}
  - {kind: threshold, name: mat, center: [2.0, 5.2], size: [2.0, 1.0], height: 0.03}
  - {kind: box, name: bar_left, center: [4.2, 4.4], size: [2.0, 0.05, 0.05], z: 0.9}
  - {kind: box, name: bar_right, center: [4.2, 5.2], size: [2.0, 0.05, 0.05], z: 0.9}
  - {kind: cylinder, name: bar_post_1, center: [3.2, 4.4], radius: 0.03, height: 0.9}
  - {kind: cylinder, name: bar_post_2, center: [5.2, 4.4], radius: 0.03, height: 0.9}
  - {kind: cylinder, name: bar_post_3, center: [3.2, 5.2], radius: 0.03, height: 0.9}
  - {kind: cylinder, name: bar_post_4, center: [5.2, 5.2], radius: 0.03, height: 0.9}
  - {kind: cylinder, name: stool, center: [1.0, 3.2], radius: 0.18, height: 0.5}
  - {kind: bed, name: bed, center: [9.0, 5.6], size: [2.1, 0.95], height: 0.6, yaw_deg: 0}
  - {kind: chair, name: exam_chair, center: [7.2, 4.0], yaw_deg: 45}
  - {kind: box, name: cabinet, center: [11.5, 3.0], size: [0.6, 0.5, 1.2]}
  - {kind: table, name: corridor_table, center: [10.5, 0.4], size: [1.0, 0.5], height: 0.8}
