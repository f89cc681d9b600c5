# Parameters of the executive node (private namespace). strategy/scenario/seed/out come from the
# launch args of launch/system.launch.
timeouts:            # wall seconds
  startup: 90.0      # waiting for the other nodes at start-up
  gripper: 20.0      # picker/gripper and sim/dwell calls
  perception: 30.0   # perception/observe and perception/examine
  trajectory_base: 30.0    # an execute_trajectory goal may take base + factor * duration wall s
  trajectory_factor: 2.0
