// The ROS face of the motion planner: reads and checks the parameters, owns the MotionPlanner and
// answers the motion/* services.
#pragma once

#include <ros/ros.h>

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "dual_arm_htn/CheckState.h"
#include "dual_arm_htn/ComputeIK.h"
#include "dual_arm_htn/PlanCartesian.h"
#include "dual_arm_htn/PlanMotion.h"
#include "dual_arm_htn/UpdateScene.h"
#include "dual_arm_htn/motion_planner.h"

namespace dual_arm_htn {

/**
 * Services (relative to `nh`): motion/compute_ik, motion/plan, motion/plan_cartesian,
 * motion/check_state, motion/update_scene. Parameters are read from `pnh` (see
 * config/motion_planner.yaml); the constructor throws std::runtime_error naming a missing or bad
 * one.
 */
class MotionPlannerServices {
 public:
  MotionPlannerServices(ros::NodeHandle nh, ros::NodeHandle pnh);

 private:
  bool computeIk(ComputeIK::Request& req, ComputeIK::Response& res);
  bool plan(PlanMotion::Request& req, PlanMotion::Response& res);
  bool planCartesian(PlanCartesian::Request& req, PlanCartesian::Response& res);
  bool checkState(CheckState::Request& req, CheckState::Response& res);
  bool updateScene(UpdateScene::Request& req, UpdateScene::Response& res);
  void loadPuzzle(ros::NodeHandle& pnh);
  bool radiusOf(const std::string& shape, const std::string& colour, double* r,
                std::string* error) const;

  std::mutex mutex_;  // the planner is not thread-safe
  std::unique_ptr<MotionPlanner> planner_;
  std::map<std::string, double> shape_radius_, colour_radius_;
  double piece_height_ = 0.03;
  std::vector<ros::ServiceServer> servers_;
};

}  // namespace dual_arm_htn
