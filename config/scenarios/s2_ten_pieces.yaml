# Scenario 2 (Fig. 4b): all ten pieces, well separated; every piece graspable.
# Pieces: id, shape (config/puzzle.yaml), x, y of the footprint centroid (world, m), yaw (rad).
name: s2_ten_pieces
description: 'Scenario 2 (Fig. 4b): all ten pieces, well separated; every piece graspable.'
pieces:
  - {id: "0", shape: triangle, x: 0.3600, y: 0.1000, yaw: 0.2000}
  - {id: "1", shape: octagram, x: 0.4600, y: 0.1000, yaw: -0.3000}
  - {id: "2", shape: hexagon, x: 0.5600, y: 0.1000, yaw: 0.5000}
  - {id: "3", shape: square, x: 0.6600, y: 0.1000, yaw: 0.1000}
  - {id: "4", shape: cross, x: 0.3600, y: 0.2200, yaw: 0.3500}
  - {id: "5", shape: trapezoid, x: 0.4600, y: 0.2200, yaw: -0.6000}
  - {id: "6", shape: circle, x: 0.5600, y: 0.2200, yaw: 0.0000}
  - {id: "7", shape: ellipse, x: 0.3600, y: 0.3400, yaw: 1.0000}
  - {id: "8", shape: pentagon, x: 0.4600, y: 0.3400, yaw: -0.2000}
  - {id: "9", shape: sector, x: 0.5600, y: 0.3400, yaw: 0.7000}
