# Scenario 1 (Fig. 4a): five well separated pieces, the three green ones (hexagon, octagram,
# triangle) among them: hard to tell apart from the ceiling; every piece graspable.
# Pieces: id, shape (config/puzzle.yaml), x, y of the footprint centroid (world, m), yaw (rad).
name: s1_five_pieces
description: 'Scenario 1 (Fig. 4a): five well separated pieces, the three green ones (hexagon, octagram, triangle) among them: hard to tell apart from the ceiling; every piece graspable.'
pieces:
  - {id: "0", shape: hexagon, x: 0.4000, y: 0.1200, yaw: 0.3000}
  - {id: "1", shape: octagram, x: 0.5200, y: 0.1300, yaw: 0.1000}
  - {id: "2", shape: triangle, x: 0.6300, y: 0.1100, yaw: -0.4000}
  - {id: "3", shape: square, x: 0.4500, y: 0.2800, yaw: 0.5000}
  - {id: "4", shape: circle, x: 0.6000, y: 0.3000, yaw: 0.0000}
