# The motion planner: a ROS-free core library (OMPL, orocos-KDL, kdl_parser/urdfdom, FCL) and the
# roscpp node `motion_planner` adapting it to services. Included by the package's CMakeLists.txt.
find_package(urdfdom REQUIRED)

add_library(${PROJECT_NAME}_motion
  src/motion_planner/robot_model.cpp
  src/motion_planner/kinematics.cpp
  src/motion_planner/collision.cpp
  src/motion_planner/trajectory.cpp
  src/motion_planner/puzzle_shapes.cpp
  src/motion_planner/motion_planner.cpp)
target_include_directories(${PROJECT_NAME}_motion PUBLIC include ${urdfdom_INCLUDE_DIRS})
target_link_libraries(${PROJECT_NAME}_motion
  ${kdl_parser_LIBRARIES} ${orocos_kdl_LIBRARIES} ${urdfdom_LIBRARIES} ${OMPL_LIBRARIES}
  ${FCL_LIBRARIES} kdl_parser)
target_compile_options(${PROJECT_NAME}_motion PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(motion_planner
  src/motion_planner/main.cpp
  src/motion_planner/motion_planner_ros.cpp)
target_link_libraries(motion_planner ${PROJECT_NAME}_motion ${catkin_LIBRARIES})
add_dependencies(motion_planner ${catkin_EXPORTED_TARGETS} ${PROJECT_NAME}_generate_messages_cpp)
target_compile_options(motion_planner PRIVATE -Wall -Wextra -Wno-unused-parameter)

install(TARGETS ${PROJECT_NAME}_motion motion_planner
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

# Benchmark binary (make bench-motion runs it through dual_arm_htn.benchmark.motion).
add_executable(bench_motion src/motion_planner/bench_motion.cpp)
target_link_libraries(bench_motion ${PROJECT_NAME}_motion)
