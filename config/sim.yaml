# Parameters of the simulated world (src/dual_arm_htn/sim/, loaded by sim/params.py) and of its ROS driver
# (scripts/wam_driver). Units: metres, radians, seconds (simulated unless marked "wall").
physics:
  time_step: 0.004166666666666667   # 1/240 s: PyBullet's default step, the control rate too
  gravity: -9.81
  solver_iterations: 10             # fewer than PyBullet's 50: the pieces rest and slide, no stacks
  self_check_every: 4               # ticks between the explicit end-effector / shoulder checks
  freeze_check_every: 12            # ticks between checks that thaw / freeze resting pieces
  freeze_margin: 0.15               # m: a robot part this near thaws a piece (3 m/s x 12 ticks)
control:
  # PyBullet POSITION_CONTROL motors with velocity feed-forward from the trajectory.
  position_gain: 0.6
  velocity_gain: 1.0
  max_force: 1000.0                 # N m; far above the WAM's so that tracking is tight
  # Default tolerances of a trajectory (a FollowJointTrajectory goal's 0 means these).
  arrival_tolerance: 0.01           # rad, every commanded joint at the trajectory's end
  settle_time: 0.5                  # s of extra time allowed to arrive after the last point
  path_tolerance: 0.0               # rad from the reference while moving; 0: not checked
  start_tolerance: 0.05             # rad the first point may differ from the current state
  cancel_check_every: 12            # ticks between polls of new goals and cancel requests
gripper:
  time: 0.5                         # s the gripper takes to open or to close
  grasp_radius: 0.02                # piece centre within this of picker_tool to be grasped
  open_gap: 0.08                    # m between the open fingers (the URDF's: inner faces +-4 cm)
  max_effort: 40.0                  # N the fingers press with when a command sets no limit
insertion:
  position_tolerance: 0.015         # piece base centre to cavity centre
  axis_tolerance_deg: 15.0          # piece axis to cavity normal
  yaw_tolerance_deg: 15.0           # piece x to cavity x, modulo the shape's symmetry
  sphere_margin: 0.06               # a release within sphere radius + this is "at the sphere"
pieces:
  density: 700.0                    # kg/m^3 (wood)
  lateral_friction: 0.5
  spinning_friction: 0.001
  table_friction: 0.5
camera_noise:
  # The Kinect model; the perception part tunes these (pixel units are 0..255 intensities).
  # Calibrated so that the ceiling view is good but not perfect (make bench-perception: table-view
  # accuracy ~0.9) while the close look stays decisive: the Kinect v1's 640x480 colour stream is
  # soft -- Bayer demosaicing and 4:2:2 chroma halve the colour resolution that the segmentation
  # works on -- so a 5 cm piece 1.57 m away (~20 px) loses its 7 mm star points, while at the
  # close look (~70 px) it does not. Depth: ~5 mm at 1.6 m, the Kinect's quantisation scale there.
  pixel_sigma: 12.0                 # std of additive Gaussian noise on every RGB channel
  blur_sigma: 3.8                   # Gaussian blur of the colour image (px); 0 = none
  depth_sigma: 0.005                # std of additive Gaussian noise on depth (m)
driver:
  # wam_driver node only (all wall-clock periods).
  clock_period: 0.01                # wall s between /clock messages while the robot moves
  state_period: 0.04                # wall s between joint states / TF while the robot moves
  idle_rate: 10.0                   # Hz of /clock, joint states and TF while idle
  scenario: s1_five_pieces          # scenario loaded at start-up
  seed: 0
  service_timeout: 120.0            # wall s a service waits for the simulation thread
  send_timeout: 0.5                 # wall s a subscriber may keep /clock or joint states waiting
                                    # (then it is dropped; it may connect again)
  frame_delay: 0.03                 # wall s the robot stays at rest before its Kinect frame is
                                    # rendered (the next goal usually comes first: no frame needed)
  realtime_factor: 0.0              # most simulated s per wall s while the robot moves: 0 = as fast
                                    # as it can; 1 = real time, for a robot to be watched (demo-rviz)
  sync_window: 0.05                 # simulated s after a stamped goal starts that time flows at
                                    # the wall rate (a second goal with its stamp may still come;
                                    # once both arms have their goals: at full speed); a second
                                    # goal that comes later is refused (it would start part-way)
  # Services (std_srvs/Trigger) a sim/reset calls once the new layout is on the table, as the user
  # who puts another puzzle there tells the robot: perception forgets its tracked blobs. One not
  # advertised is skipped (a rostest of the driver alone); each call waits service_call_timeout.
  on_reset: [perception/reset]
  service_call_timeout: 5.0         # wall s
