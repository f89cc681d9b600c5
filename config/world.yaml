# The simulated set-up of the paper's Fig. 1b (world frame: REP-103, x forward, y left, z up; metres,
# radians). The URDF in urdf/ is generated from this file by scripts/generate_urdf; simulation, motion
# planning and perception all read it.
table:
  center: [0.5, 0.0]          # xy of the table top's centre
  size: [0.8, 0.9]            # x, y extent of the top
  top_z: 0.70                 # height of the top surface
  thickness: 0.05
arms:
  # Both WAMs stand on pedestals at the table's two long sides and face each other across it.
  picker:
    mount: [0.5, 0.80, 0.70]  # xyz of the arm's base (mounting plate), on a pedestal
    yaw: -1.5707963267948966  # base x axis points to -y, across the table
    tool_offset: 0.12         # flange -> tool centre point (between the fingertips), along the flange z
    home: [0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0]   # folded up, clear of the table and the camera view
  catcher:
    mount: [0.5, -0.80, 0.70]
    yaw: 1.5707963267948966
    tool_offset: 0.20         # flange -> centre of the sphere (holder 0.10 + radius 0.10)
    home: [0.0, -1.9, 0.0, 2.9, 0.0, 0.0, 0.0]
shoulder_height: 0.346        # mount -> J1/J2 intersection (WAM manual)
pedestal_size: [0.30, 0.30]   # x, y footprint of the pedestal boxes
camera:
  # Kinect at the ceiling looking straight down (optical frame: z forward, x right, y down).
  position: [0.5, 0.20, 2.30]
  width: 640
  height: 480
  vertical_fov_deg: 43.0      # the Kinect v1's vertical field of view
  near: 0.1
  far: 4.0
close_look:
  # Where the picker holds a piece for a careful examination: the piece's base face looks up at the
  # camera, 0.45 m below it.
  position: [0.5, 0.30, 1.85]
show_cavity:
  # Where the catcher presents the cavity to insert into: the cavity's centre, its normal straight up.
  # Over the table's centre line: at y = -0.15 the picker cannot reach it with its tool pointing down
  # (wrist 0.97 m from its shoulder, the WAM reaches about 0.9 m); here both the insert pose and the
  # pre-insert pose 0.10 m above are reachable for all ten cavities (checked with PyBullet IK).
  # Raised to 1.10 and moved 5 cm towards the picker: at z = 1.00 the catcher's forearm hits the
  # table top for the five cavities at 40 deg elevation (the holder then points 40 deg downwards);
  # here both arms reach all ten collision-free (checked with the HTN's in-process geometry).
  position: [0.5, 0.05, 1.10]
