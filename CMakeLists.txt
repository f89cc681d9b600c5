cmake_minimum_required(VERSION 3.10)
project(dual_arm_htn)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# What the C++ and the message generation use (package.xml declares the same, plus what the Python
# nodes import at run time).
find_package(catkin REQUIRED COMPONENTS
  roscpp message_generation geometry_msgs trajectory_msgs actionlib_msgs kdl_parser)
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
  CheckState.srv ComputeIK.srv Examine.srv HtnPlan.srv Observe.srv
  PerturbSim.srv PlanCartesian.srv PlanMotion.srv ResetSim.srv UpdateScene.srv WorldState.srv
  RestoreTracks.srv)
generate_messages(DEPENDENCIES geometry_msgs trajectory_msgs)

catkin_package(
  INCLUDE_DIRS include
  CATKIN_DEPENDS roscpp message_runtime geometry_msgs trajectory_msgs)

################################################################################
## Build ##
################################################################################
include_directories(include ${catkin_INCLUDE_DIRS} ${orocos_kdl_INCLUDE_DIRS} ${OMPL_INCLUDE_DIRS}
                    ${EIGEN3_INCLUDE_DIR} ${FCL_INCLUDE_DIRS})

# --- loopback_bind: roscpp's XML-RPC server listens on every interface whatever ROS_IP says (ROS 1
# has no authentication); preloaded into the system's roscpp processes, this library keeps them on
# the loopback interface while ROS_IP (or ROS_HOSTNAME) is a loopback address. See its source. ---
add_library(${PROJECT_NAME}_loopback_bind SHARED src/loopback_bind/loopback_bind.cpp)
target_link_libraries(${PROJECT_NAME}_loopback_bind ${CMAKE_DL_LIBS})
target_compile_options(${PROJECT_NAME}_loopback_bind PRIVATE -Wall -Wextra)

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
  find_package(roslaunch REQUIRED)
  if(BUILD_MOTION_PLANNER)
    include(test/gtest/gtest.cmake OPTIONAL)
  endif()
  # Every rostest, so that `catkin_make run_tests` and catkin_test_results see them (make test runs
  # the same files through test/run_tests.py). CONFIGURE_DEPENDS: a new .test file is picked up by
  # the next build without a manual cmake run.
  file(GLOB _rostests CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR} test/rostest/*.test)
  foreach(_rostest ${_rostests})
    add_rostest(${_rostest})
  endforeach()
  # roslaunch-check of the launch files: substitutions, included files and node types resolve.
  roslaunch_add_file_check(launch)
endif()

################################################################################
## Install ##
################################################################################
# Node scripts run with the Python first on PATH (the project's venv), so they are installed as
# plain programs rather than catkin_install_python relays bound to the build interpreter.
# Every program in scripts/ (test/system/test_install_space.py checks that each one is installed).
install(PROGRAMS
  scripts/demo
  scripts/executive
  scripts/generate_scenario
  scripts/generate_urdf
  scripts/htn_planner
  scripts/perception_node
  scripts/rviz_screenshots
  scripts/scenario_kit
  scripts/wam_driver
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
# The files the nodes find through the package's share folder (dual_arm_htn.config.share_dir and
# $(find dual_arm_htn)); the Python subpackages are installed by catkin_python_setup (setup.py), the
# messages, services and actions by generate_messages, package.xml by catkin_package.
install(DIRECTORY launch config urdf DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(TARGETS ${PROJECT_NAME}_loopback_bind LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
