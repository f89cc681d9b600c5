# C++ tests of the motion planner core (no ROS master); binaries test_* in devel/lib/dual_arm_htn.
catkin_add_gtest(test_motion_planner
  test/gtest/test_kinematics.cpp
  test/gtest/test_planning.cpp
  test/gtest/test_trajectory.cpp
  test/gtest/main.cpp)
if(TARGET test_motion_planner)
  target_link_libraries(test_motion_planner ${PROJECT_NAME}_motion)
  target_compile_definitions(test_motion_planner PRIVATE
    DUAL_ARM_URDF="${PROJECT_SOURCE_DIR}/urdf/dual_arm_setup.urdf")
endif()
