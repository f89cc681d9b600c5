// motion_planner node: IK, collision checks and motion planning services for the two WAM arms.
#include <ros/ros.h>

#include "dual_arm_htn/motion_planner_ros.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "motion_planner");
  try {
    dual_arm_htn::MotionPlannerServices node(ros::NodeHandle(), ros::NodeHandle("~"));
    ros::spin();  // one thread: the services run one at a time
  } catch (const std::exception& e) {
    ROS_FATAL("motion_planner: %s", e.what());
    return 1;
  }
  return 0;
}
