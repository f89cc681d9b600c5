# Scenario 3 (Fig. 4c): seven pieces; the trapezoid, the ellipse and the sector each have a
# neighbour (hexagon, pentagon, triangle) less than 1 cm from them along their x axis, where the
# gripper's fingers must go: they cannot be grasped until the neighbour (or they) are pushed away.
# Pieces: id, shape (config/puzzle.yaml), x, y of the footprint centroid (world, m), yaw (rad).
name: s3_push_required
description: 'Scenario 3 (Fig. 4c): seven pieces; the trapezoid, the ellipse and the sector each have a neighbour (hexagon, pentagon, triangle) less than 1 cm from them along their x axis, where the gripper''s fingers must go: they cannot be grasped until the neighbour (or they) are pushed away.'
pieces:
  - {id: "0", shape: trapezoid, x: 0.4000, y: 0.1200, yaw: 0.0000}
  - {id: "1", shape: hexagon, x: 0.4558, y: 0.1200, yaw: 0.3000}
  - {id: "2", shape: ellipse, x: 0.4200, y: 0.3000, yaw: 0.4000}
  - {id: "3", shape: pentagon, x: 0.4735, y: 0.3226, yaw: 0.2000}
  - {id: "4", shape: sector, x: 0.6000, y: 0.2400, yaw: 1.5708}
  - {id: "5", shape: triangle, x: 0.5932, y: 0.2851, yaw: 0.5000}
  - {id: "6", shape: cross, x: 0.6300, y: 0.1000, yaw: 0.3000}
