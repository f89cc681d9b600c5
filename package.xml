<?xml version="1.0"?>
<package format="2">
  <name>dual_arm_htn</name>
  <version>0.1.0</version>
  <description>
    Two Barrett WAM arms, a picker and a catcher, solve a shape-sorter puzzle, planned by a
    Hierarchical Task Network whose geometric preconditions (inverse kinematics, collision checks,
    motion plans) are tested while it plans, with noisy perception handled by a probability matrix.
    It drives any cell that speaks control_msgs' FollowJointTrajectory and GripperCommand, publishes
    joint_states and has a Kinect-style camera; a PyBullet-backed simulated cell comes with it.
  </description>
  <maintainer email="dual-arm-htn@example.org">dual_arm_htn developers</maintainer>
  <license>BSD-3-Clause</license>

  <!-- Keys as rosdistro (Noetic) defines them: ROS packages by name, system ones by rosdep key. -->
  <buildtool_depend>catkin</buildtool_depend>

  <!-- The interfaces in msg/, srv/, action/ -->
  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>
  <depend>geometry_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>actionlib_msgs</depend>

  <!-- The C++ motion planner: roscpp, OMPL, orocos-KDL (kdl_parser, urdfdom), FCL, Eigen -->
  <depend>roscpp</depend>
  <depend>kdl_parser</depend>
  <depend>liborocos-kdl-dev</depend>
  <depend>liburdfdom-dev</depend>
  <depend>ompl</depend>
  <depend>libfcl-dev</depend>
  <depend>eigen</depend>

  <!-- The Python nodes and tools, and the nodes system.launch starts -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <!-- RViz only with system.launch rviz:=true: the system runs without it -->
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <!-- make test: pytest (no master), gtest, rostest, roslaunch-check -->
  <test_depend>rostest</test_depend>
  <test_depend>roslib</test_depend>
  <test_depend>tf2_msgs</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pykdl</test_depend>
</package>
