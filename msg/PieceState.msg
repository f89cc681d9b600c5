# Ground truth about one piece, from the simulator (tests and metrics only, never the planner).
string id                    # piece id as in the scenario file
string shape                 # true shape name
string colour                # colour name
geometry_msgs/Pose pose      # pose of the base centre in the world frame (m)
bool inserted                # true once it went into the cavity of its own shape
bool held                    # true while the picker's gripper holds it
