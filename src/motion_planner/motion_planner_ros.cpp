#include "dual_arm_htn/motion_planner_ros.h"

#include <cmath>
#include <stdexcept>

#include "dual_arm_htn/puzzle_shapes.h"

namespace dual_arm_htn {

namespace {

double toDouble(const XmlRpc::XmlRpcValue& v, const std::string& name) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(v);
  throw std::runtime_error("parameter " + name + " must be a number");
}

std::vector<double> toList(const XmlRpc::XmlRpcValue& v, const std::string& name) {
  if (v.getType() != XmlRpc::XmlRpcValue::TypeArray)
    throw std::runtime_error("parameter " + name + " must be a list");
  std::vector<double> out;
  for (int i = 0; i < v.size(); ++i) {
    if (v[i].getType() == XmlRpc::XmlRpcValue::TypeArray) {  // polygon vertices, flattened
      for (double x : toList(v[i], name)) out.push_back(x);
    } else {
      out.push_back(toDouble(v[i], name));
    }
  }
  return out;
}

template <typename T>
T need(const ros::NodeHandle& nh, const std::string& name) {
  T v;
  if (!nh.getParam(name, v))
    throw std::runtime_error("missing or mistyped parameter " + nh.resolveName(name));
  return v;
}

// A list of shares of the way, each in (0, 1).
std::vector<double> shares(const ros::NodeHandle& nh, const std::string& name) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(name, v)) throw std::runtime_error("missing parameter " + nh.resolveName(name));
  const std::vector<double> out = toList(v, nh.resolveName(name));
  for (double f : out)
    if (!(f > 0 && f < 1))
      throw std::runtime_error("parameter " + nh.resolveName(name) + ": each share in (0, 1)");
  return out;
}

double number(const ros::NodeHandle& nh, const std::string& name) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(name, v)) throw std::runtime_error("missing parameter " + nh.resolveName(name));
  return toDouble(v, nh.resolveName(name));
}

double positive(const ros::NodeHandle& nh, const std::string& name) {
  const double x = number(nh, name);
  if (!(x > 0)) throw std::runtime_error("parameter " + nh.resolveName(name) + " must be > 0");
  return x;
}

Eigen::Isometry3d toEigen(const geometry_msgs::Pose& p, bool* ok) {
  Eigen::Quaterniond q(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const double n = q.norm();
  *ok = std::isfinite(n) && n > 1e-6 && std::isfinite(p.position.x) &&
        std::isfinite(p.position.y) && std::isfinite(p.position.z);
  if (!*ok) return t;
  t.linear() = q.normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

void fill(const TrajectoryResult& r, trajectory_msgs::JointTrajectory* msg) {
  msg->joint_names = r.joint_names;
  msg->points.clear();
  const TimedPath& tp = r.trajectory;
  for (size_t i = 0; i < tp.t.size(); ++i) {
    trajectory_msgs::JointTrajectoryPoint pt;
    pt.positions.assign(tp.q[i].data(), tp.q[i].data() + tp.q[i].size());
    pt.velocities.assign(tp.qd[i].data(), tp.qd[i].data() + tp.qd[i].size());
    pt.accelerations.assign(tp.qdd[i].data(), tp.qdd[i].data() + tp.qdd[i].size());
    pt.time_from_start = ros::Duration(tp.t[i]);
    msg->points.push_back(pt);
  }
}

// A request's list of poses; false (and `error` set, naming `field`) when one is not a pose.
bool toEigen(const std::vector<geometry_msgs::Pose>& poses, const char* field,
             std::vector<Eigen::Isometry3d>* out, std::string* error) {
  for (const auto& p : poses) {
    bool ok;
    out->push_back(toEigen(p, &ok));
    if (!ok) {
      *error = std::string(field) + ": position must be finite and the quaternion non-zero";
      return false;
    }
  }
  return true;
}

// The fields PlanMotion and PlanCartesian responses share.
template <class Response>
void fillResponse(const TrajectoryResult& r, Response* res) {
  res->success = r.success;
  res->error = r.error;
  if (r.success) fill(r, &res->trajectory);
  res->duration = r.duration;
  res->planning_time = r.planning_time;
  res->cached = r.cached;
}

}  // namespace

MotionPlannerServices::MotionPlannerServices(ros::NodeHandle nh, ros::NodeHandle pnh) {
  const std::string desc_param =
      pnh.param<std::string>("robot_description_param", "robot_description");
  std::string urdf;
  if (!nh.getParam(desc_param, urdf) || urdf.empty())
    throw std::runtime_error("no URDF in parameter " + nh.resolveName(desc_param));

  PlannerConfig cfg;
  for (int a = 0; a < 2; ++a) {
    const std::string arm = armName(a);
    cfg.base_link[a] = need<std::string>(pnh, "arms/" + arm + "/base_link");
    cfg.tip_link[a] = need<std::string>(pnh, "arms/" + arm + "/tip_link");
    XmlRpc::XmlRpcValue home;
    const std::string hp = "world/arms/" + arm + "/home";
    if (!pnh.getParam(hp, home))
      throw std::runtime_error("missing parameter " + pnh.resolveName(hp));
    const std::vector<double> h = toList(home, pnh.resolveName(hp));
    if (h.size() != static_cast<size_t>(kArmJoints))
      throw std::runtime_error("parameter " + pnh.resolveName(hp) + " needs 7 values");
    for (int j = 0; j < kArmJoints; ++j) cfg.home[a][j] = h[j];
    for (int j = 0; j < kArmJoints; ++j) {
      const std::string jn = arm + "_joint_" + std::to_string(j + 1);
      cfg.max_velocity[a * kArmJoints + j] = positive(pnh, "joint_limits/" + jn + "/max_velocity");
      cfg.max_acceleration[a * kArmJoints + j] =
          positive(pnh, "joint_limits/" + jn + "/max_acceleration");
    }
  }
  cfg.planner = need<std::string>(pnh, "planner/name");
  cfg.default_time_limit = positive(pnh, "planner/time_limit");
  cfg.range = number(pnh, "planner/range");
  if (cfg.range < 0) throw std::runtime_error("parameter planner/range must be >= 0");
  const int seed = need<int>(pnh, "planner/seed");
  if (seed < 0) throw std::runtime_error("parameter planner/seed must be >= 0");
  cfg.seed = static_cast<unsigned>(seed);
  cfg.via_fractions = shares(pnh, "planner/via_fractions");
  cfg.staggered = need<bool>(pnh, "planner/staggered");
  cfg.staggered_via_fractions = shares(pnh, "planner/staggered_via_fractions");
  cfg.clearance = positive(pnh, "collision/clearance");
  XmlRpc::XmlRpcValue pairs;
  if (!pnh.getParam("collision/allowed_pairs", pairs) ||
      pairs.getType() != XmlRpc::XmlRpcValue::TypeArray)
    throw std::runtime_error("missing parameter " + pnh.resolveName("collision/allowed_pairs"));
  cfg.allowed_pairs.clear();
  for (int i = 0; i < pairs.size(); ++i) {
    if (pairs[i].getType() != XmlRpc::XmlRpcValue::TypeArray || pairs[i].size() != 2 ||
        pairs[i][0].getType() != XmlRpc::XmlRpcValue::TypeString ||
        pairs[i][1].getType() != XmlRpc::XmlRpcValue::TypeString)
      throw std::runtime_error("parameter collision/allowed_pairs: each entry is [link_a, link_b]");
    cfg.allowed_pairs.emplace_back(static_cast<std::string>(pairs[i][0]),
                                   static_cast<std::string>(pairs[i][1]));
  }
  cfg.resample_step = positive(pnh, "trajectory/resample_step");
  cfg.blend_deviation = positive(pnh, "trajectory/blend_deviation");
  cfg.cartesian_step = positive(pnh, "cartesian/step");
  cfg.cartesian_rot_step = positive(pnh, "cartesian/rot_step");
  cfg.cartesian_max_joint_step = positive(pnh, "cartesian/max_joint_step");
  cfg.ik_timeout = positive(pnh, "ik/timeout");
  const int cache = need<int>(pnh, "cache_size");
  if (cache < 1) throw std::runtime_error("parameter cache_size must be >= 1");
  cfg.cache_size = static_cast<size_t>(cache);
  loadPuzzle(pnh);

  try {
    planner_ = std::make_unique<MotionPlanner>(urdf, cfg);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("cannot set up the planner: ") + e.what());
  }
  servers_.push_back(
      nh.advertiseService("motion/compute_ik", &MotionPlannerServices::computeIk, this));
  servers_.push_back(nh.advertiseService("motion/plan", &MotionPlannerServices::plan, this));
  servers_.push_back(
      nh.advertiseService("motion/plan_cartesian", &MotionPlannerServices::planCartesian, this));
  servers_.push_back(
      nh.advertiseService("motion/check_state", &MotionPlannerServices::checkState, this));
  servers_.push_back(
      nh.advertiseService("motion/update_scene", &MotionPlannerServices::updateScene, this));
  ROS_INFO("motion_planner ready: %s, %zu allowed link pairs, closed-form IK %s/%s",
           cfg.planner.c_str(), planner_->scene().allowedPairs().size(),
           planner_->kinematics(kPicker).hasClosedForm() ? "on" : "off",
           planner_->kinematics(kCatcher).hasClosedForm() ? "on" : "off");
}

void MotionPlannerServices::loadPuzzle(ros::NodeHandle& pnh) {
  piece_height_ = positive(pnh, "puzzle/height");
  XmlRpc::XmlRpcValue shapes;
  if (!pnh.getParam("puzzle/shapes", shapes) || shapes.getType() != XmlRpc::XmlRpcValue::TypeStruct)
    throw std::runtime_error("missing parameter " + pnh.resolveName("puzzle/shapes"));
  for (auto& [name, spec] : shapes) {
    if (spec.getType() != XmlRpc::XmlRpcValue::TypeStruct || !spec.hasMember("colour"))
      throw std::runtime_error("puzzle shape " + name + " needs a colour");
    std::string kind;
    for (const char* k : {"polygon", "regular", "star", "ellipse", "sector"})
      if (spec.hasMember(k)) kind = k;
    if (kind.empty()) throw std::runtime_error("puzzle shape " + name + " has no footprint");
    double r;
    try {
      r = footprintRadius(footprint(kind, toList(spec[kind], "puzzle/shapes/" + name)));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error("puzzle shape " + name + ": " + e.what());
    }
    shape_radius_[name] = r;
    const std::string colour = static_cast<std::string>(spec["colour"]);
    colour_radius_[colour] = std::max(colour_radius_[colour], r);
  }
}

bool MotionPlannerServices::radiusOf(const std::string& shape, const std::string& colour, double* r,
                                     std::string* error) const {
  if (!shape.empty()) {
    auto it = shape_radius_.find(shape);
    if (it == shape_radius_.end()) {
      *error = "unknown shape '" + shape + "'";
      return false;
    }
    *r = it->second;
    return true;
  }
  auto it = colour_radius_.find(colour);
  if (it == colour_radius_.end()) {
    *error = "unknown colour '" + colour + "' (and no shape)";
    return false;
  }
  *r = it->second;  // unknown shape: the cylinder enclosing every shape of that colour
  return true;
}

bool MotionPlannerServices::computeIk(ComputeIK::Request& req, ComputeIK::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  bool ok;
  const Eigen::Isometry3d pose = toEigen(req.pose, &ok);
  if (!ok) {
    res.error = "pose: position must be finite and the quaternion non-zero";
    return true;
  }
  const IkResult r = planner_->computeIk(req.arm, pose, req.seed, req.timeout, req.avoid_collisions,
                                         req.other_joints);
  res.success = r.success;
  res.error = r.error;
  if (r.success) res.joints.assign(r.q.data(), r.q.data() + kArmJoints);
  res.solve_time = r.solve_time;
  return true;
}

bool MotionPlannerServices::plan(PlanMotion::Request& req, PlanMotion::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  PlanRequest pr;
  pr.arm = req.arm;
  pr.start = req.start;
  pr.goal = req.goal;
  pr.other = req.other_joints;
  pr.time_limit = req.time_limit;
  if (!toEigen(req.goal_poses, "goal_poses", &pr.goal_poses, &res.error)) return true;
  fillResponse(planner_->plan(pr), &res);
  return true;
}

bool MotionPlannerServices::planCartesian(PlanCartesian::Request& req,
                                          PlanCartesian::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  CartesianRequest cr;
  cr.arm = req.arm;
  cr.start = req.start;
  cr.other = req.other_joints;
  cr.max_step = req.max_step;
  cr.check_collisions = req.check_collisions;
  if (!toEigen(req.waypoints, "waypoints", &cr.waypoints, &res.error)) return true;
  const TrajectoryResult r = planner_->planCartesian(cr);
  fillResponse(r, &res);
  res.fraction = r.fraction;
  return true;
}

bool MotionPlannerServices::checkState(CheckState::Request& req, CheckState::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  const StateCheckResult r = planner_->checkState(req.picker_joints, req.catcher_joints);
  res.success = r.success;
  res.error = r.error;
  res.in_collision = r.in_collision;
  res.contacts = r.contacts;
  return true;
}

bool MotionPlannerServices::updateScene(UpdateScene::Request& req, UpdateScene::Response& res) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<PieceObject> pieces;
  for (const auto& o : req.pieces) {
    PieceObject p;
    p.id = o.id;
    if (p.id.empty()) {
      res.error = "a piece has an empty id";
      return true;
    }
    for (const auto& q : pieces)
      if (q.id == p.id) {
        res.error = "piece id '" + p.id + "' appears twice";
        return true;
      }
    if (!radiusOf(o.shape, o.colour, &p.radius, &res.error)) {
      res.error = "piece '" + p.id + "': " + res.error;
      return true;
    }
    p.height = piece_height_;
    bool ok;
    p.pose = toEigen(o.pose, &ok);
    if (!ok) {
      res.error = "piece '" + p.id + "': pose must be finite with a non-zero quaternion";
      return true;
    }
    pieces.push_back(p);
  }
  HeldPiece held;
  if (!req.held.empty()) {
    held.id = req.held;
    if (!radiusOf(req.held_shape, req.held_colour, &held.radius, &res.error)) {
      res.error = "held piece: " + res.error;
      return true;
    }
    held.height = piece_height_;
    bool ok;
    held.pose_in_tool = toEigen(req.held_pose_in_tool, &ok);
    if (!ok) {
      res.error = "held_pose_in_tool must be finite with a non-zero quaternion";
      return true;
    }
  }
  res.scene_version = planner_->updateScene(pieces, req.held.empty() ? nullptr : &held);
  res.success = true;
  return true;
}

}  // namespace dual_arm_htn
