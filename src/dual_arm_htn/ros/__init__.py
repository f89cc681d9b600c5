"""The ROS adapter layer: thin nodes and clients over the ROS-free libraries."""
