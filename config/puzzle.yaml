# The shape-sorter puzzle: the one source of truth for the simulation, perception and planning.
# Footprints are 2-D polygons (metres) in the piece frame (x, y; the piece's axis is z), counter-
# clockwise, centred on the footprint's centroid; each piece is that footprint extruded by `height`.
# `symmetry` is the order of its rotational symmetry (used to align the piece with its cavity).
# The shape sets of the colours are disjoint; green = {triangle, octagram, hexagon} as in the paper.
height: 0.030
colours:
  green:  {rgb: [0.10, 0.70, 0.20], shapes: [triangle, octagram, hexagon]}
  red:    {rgb: [0.85, 0.12, 0.10], shapes: [square, cross, trapezoid]}
  blue:   {rgb: [0.10, 0.25, 0.85], shapes: [circle, ellipse]}
  yellow: {rgb: [0.95, 0.85, 0.10], shapes: [pentagon, sector]}
shapes:
  # `polygon` lists vertices; `regular` generates one: [n_vertices, circumradius, start_angle_deg];
  # `star`: [n_points, outer_radius, inner_radius]; `ellipse`: [a, b]; `sector`: [radius, angle_deg].
  triangle:  {colour: green,  regular: [3, 0.030, 90.0], symmetry: 3}
  octagram:  {colour: green,  star: [8, 0.028, 0.021], symmetry: 8}
  hexagon:   {colour: green,  regular: [6, 0.026, 0.0], symmetry: 6}
  square:    {colour: red,    regular: [4, 0.028, 45.0], symmetry: 4}
  cross:     {colour: red,    polygon: [[0.008, -0.025], [0.008, -0.008], [0.025, -0.008], [0.025, 0.008],
                                         [0.008, 0.008], [0.008, 0.025], [-0.008, 0.025], [-0.008, 0.008],
                                         [-0.025, 0.008], [-0.025, -0.008], [-0.008, -0.008], [-0.008, -0.025]],
              symmetry: 4}
  trapezoid: {colour: red,    polygon: [[-0.026, -0.016], [0.026, -0.016], [0.014, 0.016], [-0.014, 0.016]],
              symmetry: 1}
  circle:    {colour: blue,   ellipse: [0.024, 0.024], symmetry: 0}   # 0 = any rotation
  ellipse:   {colour: blue,   ellipse: [0.030, 0.019], symmetry: 2}
  pentagon:  {colour: yellow, regular: [5, 0.027, 90.0], symmetry: 5}
  sector:    {colour: yellow, sector: [0.042, 90.0], symmetry: 1}
sphere:
  radius: 0.10
  # One cavity per shape: its outward normal in the sphere frame (the catcher's tool frame; z along the
  # holder, away from the flange) as [azimuth_deg, elevation_deg]; the cavity frame's z is the normal
  # and its x axis is the footprint's x axis, horizontal in the sphere frame.
  cavities:
    triangle:  [0.0, 40.0]
    octagram:  [72.0, 40.0]
    hexagon:   [144.0, 40.0]
    square:    [216.0, 40.0]
    cross:     [288.0, 40.0]
    trapezoid: [36.0, 0.0]
    circle:    [108.0, 0.0]
    ellipse:   [180.0, 0.0]
    pentagon:  [252.0, 0.0]
    sector:    [324.0, 0.0]
  cavity_clearance: 0.004     # a piece fits its own cavity within this much (m)
