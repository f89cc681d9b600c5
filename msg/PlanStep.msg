# One primitive step of an HTN plan.
string op                    # operator name: move_j_one, move_j_both, pick, push, insert, examine, ...
string[] args                # operator arguments as text (blob ids, shape names, pose ids)
string arms                  # "picker", "catcher", "both" or "" (no arm moves)
float64 expected_cost        # expected execution time of this step (simulated s)
trajectory_msgs/JointTrajectory trajectory  # the planned motion; empty when the step moves no arm
