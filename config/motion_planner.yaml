# Parameters of the motion_planner node (private namespace). Every one is read and checked at
# start-up; a missing or bad one stops the node with its name. Units: m, rad, s.
arms:
  # KDL chains for IK; poses in requests are in the world frame whatever the base link.
  picker: {base_link: world, tip_link: picker_tool}
  catcher: {base_link: world, tip_link: catcher_tool}
planner:
  name: RRTConnect      # OMPL planner: RRTConnect, RRT, BiTRRT, LBKPIECE1, KPIECE1 or PRM
  time_limit: 1.0       # s of wall time per query when the request gives 0
  range: 0.0            # RRT step (rad); 0 = OMPL's default (a fifth of the space's extent)
  seed: 0               # base of every query's random seed (system.launch sets the run's seed):
                        # a query's answer depends on the query and this seed, not on the clock
                        # nor on the queries before it
  # A query whose straight joint line collides also tries two straight lines through a point
  # these shares of the way from its start, and from its goal, towards home (the corner rounded):
  # out of the way and back is often faster than a sampled path around; the faster is answered.
  via_fractions: [0.3]
  # Before those, a query whose straight line collides tries a few staggered moves: every joint
  # makes its own fastest rest-to-rest move, some sooner, some later within the slowest joint's
  # time (the joints moving towards home first; all at once; all late; for both arms each arm
  # first). The first that is free is answered: no path can be faster.
  staggered: true
  # ... and, when none is free, staggered ways out and back: through a point these shares of the
  # way towards home from a point of the straight line (its start, a quarter, the middle, three
  # quarters, its goal), all joints moving towards home, or one arm's, or an arm's J1-J4 or J2 and
  # J4 alone; every joint its own fastest moves (one that turns back at the point stops there, the
  # others go straight). The fastest free one (at most 200 looked at, fastest first) is answered
  # when within 1 % of the least time any path can take, else it competes with the two straight
  # lines below and the sampled path.
  staggered_via_fractions: [0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7]
collision:
  # Clearance every planned state keeps (m): states are checked with each URDF primitive inflated
  # by it (check_state uses the exact primitives). Segments are checked by conservative
  # advancement: at each sample a lower bound on every checked pair's distance, divided by how fast
  # the joints between the pair can close it, sets the step to the next sample, so a returned path
  # is collision-free between its samples too; a segment closer than this to anything fails.
  clearance: 0.004
  # Link pairs never checked besides the automatic ones (one rigid body, adjacent links, pairs of
  # one arm colliding in all or none of 5000 random configurations). The shoulder: the URDF's
  # cylinder under J1/J2 and the upper arm's cylinder overlap whenever J2 passes ~1.1 rad, which
  # the real WAM's shoulder housing allows (the upper arm pivots inside it).
  allowed_pairs:
    - [picker_link_1, picker_link_3]
    - [catcher_link_1, catcher_link_3]
trajectory:
  resample_step: 0.05   # rad of joint-space path between trajectory points
  # The most (rad, joint-space norm) an arc rounding a sampled path's corner cuts it; each arc is
  # collision-checked with the same clearance and rounded less where it would not keep it.
  blend_deviation: 1.0
cartesian:
  # A request with check_collisions: false ignores every piece (those on the table and the held
  # one) for pick, push and insert, whose fingers or held piece touch pieces or the sphere on
  # purpose; the arms, the table and the sphere are still checked.
  step: 0.01            # m between IK points on a straight line (request max_step = 0)
  rot_step: 0.05        # rad between IK points when the tool turns
  max_joint_step: 0.2   # rad: a larger change of one joint between two points is a jump (fails)
ik:
  timeout: 0.005        # s per IK query when the request gives 0
cache_size: 20000       # remembered answers; emptied when full and whenever the scene changes
