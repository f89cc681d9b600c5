<?xml version="1.0"?>
<package format="2">
  <name>dual_arm_htn</name>
  <version>0.1.0</version>
  <description>
    Two Barrett WAM arms, a picker and a catcher, solve a shape-sorter puzzle in simulation, planned by
    a Hierarchical Task Network whose geometric preconditions (inverse kinematics, collision checks,
    motion plans) are tested while it plans, with noisy perception handled by a probability matrix.
  </description>
  <maintainer email="dual-arm-htn@example.org">dual_arm_htn developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <build_depend>liburdfdom-dev</build_depend>
  <build_depend>eigen</build_depend>
  <build_depend>ompl</build_depend>
  <build_depend>fcl</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>rospy</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <depend>control_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>orocos_kdl</depend>
  <depend>kdl_parser</depend>
  <depend>urdf</depend>

  <exec_depend>python3-pykdl</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>liburdfdom-tools</test_depend>
</package>
