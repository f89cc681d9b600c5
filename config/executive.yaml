# Parameters of the executive node (private namespace). strategy/scenario/seed/out come from the
# launch args of launch/system.launch; the shapes in play are the launch namespace's kit parameter.
controllers:         # namespaces of each arm's control_msgs/FollowJointTrajectory action
  picker: picker/arm_controller
  catcher: catcher/arm_controller
gripper:
  action: picker/gripper_controller/gripper_cmd   # the picker's control_msgs/GripperCommand
  open_position: 0.08   # m between the fingers when open (the gripper's open gap)
  max_effort: 40.0      # N the fingers press a held piece with
start_delay: 0.0     # s: a two-arm motion's two goals share the stamp now + this. 0: the robot's
                     # time now; a goal that arrives a few ms after its stamp starts where it
                     # should be by then (joint_trajectory_controller; the simulated driver starts
                     # it with its partner, driver/sync_window), so both arms move in step from
                     # the stamp and no motion waits for it
timeouts:            # wall seconds
  startup: 90.0      # waiting for the other nodes at start-up
  gripper: 20.0      # a gripper command
  perception: 30.0   # perception/observe and perception/examine
  trajectory_base: 30.0    # a trajectory's goals may take base + factor * duration wall s
  trajectory_factor: 2.0
