# One segmented blob of the ceiling view.
int32 id                     # blob id, stable for one piece between observations of one run
string colour                # colour name from config/puzzle.yaml
geometry_msgs/Point position # base centre of the piece in the world frame (m)
float64 yaw                  # in-plane orientation of the best matching footprint (rad, about world z)
float64 yaw_std              # standard error of `yaw` (rad), modulo the shape's symmetry: 0 for a
                             # shape of any rotation; 2 pi / symmetry / sqrt(12) (uniform over the
                             # period) when the view says nothing about it. A yaw whose std is a
                             # fair part of the cavity's yaw tolerance should be examined first.
float64 area                 # footprint area in the world (m^2)
float64 isolation            # distance to the nearest other blob's outline (m)
string[] shapes              # the shapes of its colour that are still available
float64[] similarity         # S row over `shapes`, each in [0, 1]
float64[] yaws               # yaw of the best alignment with each of `shapes` (rad, about world z)
float64[] yaw_stds           # standard error of each of `yaws` (rad), as `yaw_std`
bool merged                  # true when the blob cannot be one piece (its face is larger than any
                             # footprint of its colour, or its outline matches none): likely pieces
                             # that touch, seen as one; `position` may lie in the gap between them.
                             # Push it apart or look closer rather than grasp at `position`.
