"""What RViz shows of a run, as plain data: markers built from the observations, the belief, the
plans and the puzzle (:mod:`.markers`, :mod:`.scene`). Nothing here imports ROS; the ROS layer
(:mod:`dual_arm_htn.ros.markers`) turns the markers into ``visualization_msgs/MarkerArray``."""
