# Parameters of the HTN planner (node htn_planner and the executive's planner library). Every key is
# read and checked at start-up (dual_arm_htn.htn.strategies.HtnConfig); sections are only grouping.
examine:
  # The examine test of paper section V-B: the ceiling view identifies a blob as `shape` when
  # S[blob, shape] > min_sim, normalised entropy of P[blob, :] < max_ent and argmax P[blob, :] = shape.
  # Values for perception's S (config/perception.yaml): a correct match has S ~0.25-1 from the
  # ceiling and ~0.005-1 at the close look (the cross's thin arms are the lowest: its S falls fast
  # with the close look's sharper temperature), the floor is 0.001; so min_sim only rejects
  # footprints that do not fit at all, and the entropy and argmax tests tell the shapes apart.
  # max_ent 0.5: an octagram/hexagon pair seen from the ceiling leaves H ~0.64 (ambiguous, must be
  # examined), the triangle ~0.03, the close look of any shape < 0.45.
  min_sim: 0.002        # similarity threshold, in [0, 1]
  max_ent: 0.5          # normalised-entropy threshold, in [0, 1]
costs:
  gripper_s: 0.5        # seconds one gripper command (open or close) takes: the gripper's own time
                        # (config/sim.yaml gripper.time in simulation; a real gripper's, measured)
  examine_s: 2.0        # dwell of a close examination at the close-look pose (simulated s)
  # Symbolic planning (strategies A, B, C) estimates no motion; these are the costs it assumes.
  symbolic_move_s: 0.0          # per joint-space move (s)
  symbolic_cartesian_s: 0.0     # per Cartesian approach / retreat (s)
planner:
  # Each approach is a short straight move from rest to rest, whose time grows with the square root
  # of its length. At table_approach the TCP is 4.5 cm above the top of a 3 cm piece; the joint
  # moves to and from these poses are collision-checked against the pieces and the sphere. (4 cm
  # over the table with 8 cm over the cavity was faster still, but one s2 F run of five then never
  # fitted a pentagon after a grasp whose close look could not tell it.)
  approach: 0.10        # pre-ungrasp (insertion) and put-down offset above (m)
  table_approach: 0.06  # pre-grasp / post-grasp, push descent and lift above a piece on the table (m)
  isolation_min: 0.05   # a blob closer than this to another (outline distance, m) is pushed first
  push_margin: 0.02     # a push moves the piece this much beyond isolation_min (m)
  grasp_yaw: 0.0        # preferred tool yaw of top-down grasps, among a shape's symmetric ones (rad)
  max_expansions: 20000 # bound on HTN search effort per piece
