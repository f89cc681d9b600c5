// Forward and inverse kinematics of one WAM arm: a closed-form solver over the redundant J3 (the
// shoulder axes J1-J3 and the wrist axes J5-J7 each meet in a point) with KDL's Levenberg-Marquardt
// solver under random restarts as the numeric fallback.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "dual_arm_htn/robot_model.h"

namespace dual_arm_htn {

/**
 * FNV-1a over bytes, continuing from `h`: the seed of a query's random source is a hash of the
 * query, so that repeated queries get the same answer whatever came before them.
 */
inline std::uint32_t hashBytes(const void* data, std::size_t n, std::uint32_t h = 2166136261u) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 16777619u;
  return h;
}

/** Options of one IK query. */
struct IkOptions {
  double timeout = 0.005;               // s of wall time for the whole query
  double position_tolerance = 1e-5;     // m
  double orientation_tolerance = 1e-5;  // rad
  int q3_samples = 256;                 // grid of the redundant joint J3 for the closed-form solver
  bool numeric_fallback = true;         // KDL restarts when the closed form finds nothing
  // Extra acceptance test (e.g. collision-free); empty: accept every solution within limits.
  std::function<bool(const Vector7&)> accept;
};

/** Outcome of one IK query. */
struct IkResult {
  bool success = false;
  std::string error;
  Vector7 q = Vector7::Zero();
  double solve_time = 0.0;  // wall s
  bool analytic = false;    // found by the closed form (false: the numeric fallback)
};

/**
 * Kinematics of the chain from `base` (a world-fixed link) to `tip` (a link moved by all seven
 * joints of `arm`). Poses are in the world frame. Not thread-safe (KDL solvers hold state); use one
 * object per thread.
 */
class ArmKinematics {
 public:
  /** Throws std::runtime_error if the links do not form such a chain. */
  ArmKinematics(const RobotModel& model, int arm, const std::string& base, const std::string& tip);

  int arm() const { return arm_; }
  const Vector7& lower() const { return lower_; }
  const Vector7& upper() const { return upper_; }
  /** Tip pose in the world frame (through KDL). */
  Eigen::Isometry3d forward(const Vector7& q) const;
  /**
   * All closed-form solutions for a fixed J3 (up to 8, not limit-checked, not wrapped). Returns
   * false when the wrist centre is out of reach for any J3, so no J3 can help.
   */
  bool closedForm(const Eigen::Isometry3d& pose, double q3, std::vector<Vector7>* out) const;
  /** The solution nearest `seed` (empty seed: mid-range). */
  IkResult solve(const Eigen::Isometry3d& pose, const Vector7& seed, const IkOptions& opt);
  /** Whether the closed form is in use (the axes meet as on a WAM). */
  bool hasClosedForm() const { return closed_form_; }
  /** Position and orientation error of q against a pose. */
  void error(const Vector7& q, const Eigen::Isometry3d& pose, double* pos, double* rot) const;
  /** Wraps each joint by 2 pi to the value nearest `seed` within limits; false if impossible. */
  bool wrapToLimits(Vector7* q, const Vector7& seed) const;
  /**
   * The base of the numeric fallback's random restarts. Each query draws them from this base and
   * the query itself (pose and seed), so an answer does not depend on the queries before it.
   */
  void setRandomSeed(unsigned int seed) { random_seed_ = seed; }

 private:
  bool numeric(const Eigen::Isometry3d& pose, const Vector7& seed, const IkOptions& opt,
               double deadline, Vector7* q);
  bool polish(Vector7* q, const Eigen::Isometry3d& pose) const;
  bool accepted(Vector7* q, const Eigen::Isometry3d& pose, const Vector7& seed,
                const IkOptions& opt) const;

  int arm_;
  Vector7 lower_, upper_;
  KDL::Chain chain_;
  Eigen::Isometry3d world_T_base_;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk_;
  std::unique_ptr<KDL::ChainIkSolverPos_LMA> lma_;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac_;
  unsigned int random_seed_ = 12345;
  // Product-of-exponentials model at the zero configuration (world frame).
  bool closed_form_ = false;
  Eigen::Vector3d w_[kArmJoints], r_[kArmJoints];
  Eigen::Isometry3d m_inv_;  // inverse tip pose at q = 0
  Eigen::Vector3d shoulder_, wrist_, wrist_off_;
};

}  // namespace dual_arm_htn
