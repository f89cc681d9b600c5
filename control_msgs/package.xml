<?xml version="1.0"?>
<package format="2">
  <name>control_msgs</name>
  <version>1.5.2</version>
  <description>
    The message and action definitions of control_msgs 1.5 that dual_arm_htn speaks
    (FollowJointTrajectory, GripperCommand, JointTolerance), field for field, so that they are
    wire-compatible with the ROS controllers' own. Build it only where the system has no
    control_msgs package (Debian 12 has none); where it has one, that one serves.
  </description>
  <maintainer email="dual-arm-htn@example.org">dual_arm_htn developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>actionlib_msgs</depend>
  <depend>std_msgs</depend>
  <depend>trajectory_msgs</depend>
</package>
