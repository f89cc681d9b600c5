cmake_minimum_required(VERSION 3.10)
project(dual_arm_htn)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(catkin REQUIRED COMPONENTS
  roscpp rospy message_generation std_msgs geometry_msgs sensor_msgs trajectory_msgs
  actionlib_msgs actionlib kdl_parser urdf)
find_package(orocos_kdl REQUIRED)
find_package(ompl REQUIRED)
find_package(Eigen3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FCL REQUIRED fcl)

catkin_python_setup()

################################################################################
## Interfaces ##
################################################################################
add_message_files(FILES
  Blob.msg LabeledMatrix.msg PieceState.msg PlanStep.msg Progress.msg SceneObject.msg)
add_service_files(FILES
  CheckState.srv ComputeIK.srv Dwell.srv Examine.srv Gripper.srv HtnPlan.srv Observe.srv
  PlanCartesian.srv PlanMotion.srv ResetSim.srv UpdateScene.srv WorldState.srv)
add_action_files(FILES ExecuteTrajectory.action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs sensor_msgs trajectory_msgs actionlib_msgs)

catkin_package(
  INCLUDE_DIRS include
  CATKIN_DEPENDS roscpp rospy message_runtime std_msgs geometry_msgs sensor_msgs trajectory_msgs
                 actionlib_msgs)

################################################################################
## Build ##
################################################################################
include_directories(include ${catkin_INCLUDE_DIRS} ${orocos_kdl_INCLUDE_DIRS} ${OMPL_INCLUDE_DIRS}
                    ${EIGEN3_INCLUDE_DIR} ${FCL_INCLUDE_DIRS})

# --- motion planner (C++): the OMPL/KDL/FCL core as a ROS-free library, and the node ---
option(BUILD_MOTION_PLANNER "build the C++ motion planner (off: interfaces and Python only)" ON)
if(BUILD_MOTION_PLANNER)
  include(src/motion_planner/motion_planner.cmake OPTIONAL)
endif()

################################################################################
## Testing ##
################################################################################
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  if(BUILD_MOTION_PLANNER)
    include(test/gtest/gtest.cmake OPTIONAL)
  endif()
endif()

################################################################################
## Install ##
################################################################################
# Node scripts run with the Python first on PATH (the project's venv), so they are installed as
# plain programs rather than catkin_install_python relays bound to the build interpreter.
install(PROGRAMS
  scripts/wam_driver scripts/perception_node scripts/htn_planner scripts/executive
  scripts/generate_urdf scripts/generate_scenario
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY launch config urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
